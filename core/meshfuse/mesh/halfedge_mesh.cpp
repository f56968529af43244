#include "meshfuse/mesh/halfedge_mesh.h"

#include <cassert>
#include <utility>

namespace meshfuse {

const char* addFaceErrorName(AddFaceError e) {
  switch (e) {
    case AddFaceError::kNone:
      return "ok";
    case AddFaceError::kDegenerate:
      return "repeated vertex";
    case AddFaceError::kComplexVertex:
      return "vertex already surrounded by faces";
    case AddFaceError::kComplexEdge:
      return "edge already has a face on this side";
    case AddFaceError::kRelinkFailed:
      return "no free gap for the patch";
    case AddFaceError::kDuplicate:
      return "duplicate of an existing face";
  }
  return "?";
}

HalfedgeId HalfedgeMesh::newEdge(VertexId from, VertexId to) {
  const uint32_t h = static_cast<uint32_t>(he_head_.size());
  he_head_.push_back(to.index);
  he_head_.push_back(from.index);
  he_next_.insert(he_next_.end(), 2, kNoIndex);
  he_prev_.insert(he_prev_.end(), 2, kNoIndex);
  he_face_.insert(he_face_.end(), 2, kNoIndex);
  return HalfedgeId(h);
}

HalfedgeId HalfedgeMesh::findHalfedge(VertexId u, VertexId v) const {
  const HalfedgeId start = outgoing(u);
  if (!start.valid()) return {};
  HalfedgeId h = start;
  do {
    if (head(h) == v) return h;
    h = nextOutgoing(h);
  } while (h != start);
  return {};
}

int HalfedgeMesh::borderGapCount(VertexId v) const {
  const HalfedgeId start = outgoing(v);
  if (!start.valid()) return 0;
  int gaps = 0;
  HalfedgeId h = start;
  do {
    if (isBorder(h)) ++gaps;
    h = nextOutgoing(h);
  } while (h != start);
  return gaps;
}

void HalfedgeMesh::adjustOutgoing(VertexId v) {
  const HalfedgeId start = outgoing(v);
  if (!start.valid()) return;
  HalfedgeId h = start;
  do {
    if (isBorder(h)) {
      vertex_out_[v.index] = h.index;
      return;
    }
    h = nextOutgoing(h);
  } while (h != start);
}

AddFaceError HalfedgeMesh::checkFace(VertexId a, VertexId b, VertexId c) const {
  FaceProbe probe;
  return probeFace(a, b, c, probe);
}

AddFaceError HalfedgeMesh::probeFace(VertexId a, VertexId b, VertexId c, FaceProbe& probe) const {
  const VertexId v[3] = {a, b, c};
  if (a == b || b == c || a == c) return AddFaceError::kDegenerate;
  HalfedgeId* he = probe.he;
  bool* is_new = probe.is_new;
  for (int i = 0; i < 3; ++i) {
    if (!isBorderVertex(v[i])) return AddFaceError::kComplexVertex;
    he[i] = findHalfedge(v[i], v[(i + 1) % 3]);
    is_new[i] = !he[i].valid();
    if (!is_new[i] && !isBorder(he[i])) return AddFaceError::kComplexEdge;
  }
  if (!is_new[0] && !is_new[1] && !is_new[2]) {
    const FaceId f = face(twin(he[0]));
    if (f.valid() && face(twin(he[1])) == f && face(twin(he[2])) == f)
      return AddFaceError::kDuplicate;
  }
  for (int i = 0; i < 3; ++i) {
    const int ii = (i + 1) % 3;
    if (is_new[i] || is_new[ii]) continue;
    const HalfedgeId inner_prev = he[i], inner_next = he[ii];
    if (next(inner_prev) == inner_next) continue;
    // A patch must move into another free gap around v[ii]; find one as addFace does. Turning
    // from inner_next's edge into its fan, the first border halfedge is the far end of that
    // fan. If that is inner_prev, the face closes the fan while other fans still meet at v[ii]
    // (they do: the gaps are not adjacent): a closed fan next to others has no representation.
    // OpenMesh skips inner_prev here and, with three or more fans, relinks anyway, splitting
    // the vertex's circulation.
    HalfedgeId boundary_prev = twin(inner_next);
    do {
      boundary_prev = twin(next(boundary_prev));
    } while (!isBorder(boundary_prev));
    if (boundary_prev == inner_prev || next(boundary_prev) == inner_next)
      return AddFaceError::kRelinkFailed;
  }
  return AddFaceError::kNone;
}

HalfedgeMesh::AddResult HalfedgeMesh::addFace(VertexId a, VertexId b, VertexId c) {
  FaceProbe probe;
  const AddFaceError err = probeFace(a, b, c, probe);
  if (err != AddFaceError::kNone) return {FaceId(), err};

  const VertexId v[3] = {a, b, c};
  HalfedgeId* he = probe.he;
  const bool* is_new = probe.is_new;
  bool needs_adjust[3] = {false, false, false};
  std::pair<HalfedgeId, HalfedgeId> next_cache[18];
  int cached = 0;

  // Re-link patches where two existing border halfedges must become consecutive.
  for (int i = 0; i < 3; ++i) {
    const int ii = (i + 1) % 3;
    if (is_new[i] || is_new[ii]) continue;
    const HalfedgeId inner_prev = he[i], inner_next = he[ii];
    if (next(inner_prev) == inner_next) continue;
    const HalfedgeId outer_prev = twin(inner_next);
    HalfedgeId boundary_prev = outer_prev;
    do {
      boundary_prev = twin(next(boundary_prev));
    } while (!isBorder(boundary_prev) || boundary_prev == inner_prev);
    const HalfedgeId boundary_next = next(boundary_prev);
    const HalfedgeId patch_start = next(inner_prev);
    const HalfedgeId patch_end = prev(inner_next);
    next_cache[cached++] = {boundary_prev, patch_start};
    next_cache[cached++] = {patch_end, boundary_next};
    next_cache[cached++] = {inner_prev, inner_next};
  }

  for (int i = 0; i < 3; ++i)
    if (is_new[i]) he[i] = newEdge(v[i], v[(i + 1) % 3]);

  const FaceId f(static_cast<uint32_t>(face_he_.size()));
  face_he_.push_back(he[2].index);

  for (int i = 0; i < 3; ++i) {
    const int ii = (i + 1) % 3;
    const VertexId vh = v[ii];
    const HalfedgeId inner_prev = he[i], inner_next = he[ii];
    const int id = (is_new[i] ? 1 : 0) | (is_new[ii] ? 2 : 0);
    if (id) {
      const HalfedgeId outer_prev = twin(inner_next);
      const HalfedgeId outer_next = twin(inner_prev);
      switch (id) {
        case 1: {  // prev is new, next is old
          const HalfedgeId boundary_prev = prev(inner_next);
          next_cache[cached++] = {boundary_prev, outer_next};
          vertex_out_[vh.index] = outer_next.index;
          break;
        }
        case 2: {  // next is new, prev is old
          const HalfedgeId boundary_next = next(inner_prev);
          next_cache[cached++] = {outer_prev, boundary_next};
          vertex_out_[vh.index] = boundary_next.index;
          break;
        }
        case 3: {  // both new
          if (!outgoing(vh).valid()) {
            vertex_out_[vh.index] = outer_next.index;
            next_cache[cached++] = {outer_prev, outer_next};
          } else {
            const HalfedgeId boundary_next = outgoing(vh);
            const HalfedgeId boundary_prev = prev(boundary_next);
            next_cache[cached++] = {boundary_prev, outer_next};
            next_cache[cached++] = {outer_prev, boundary_next};
          }
          break;
        }
      }
      next_cache[cached++] = {inner_prev, inner_next};
    } else {
      needs_adjust[ii] = outgoing(vh) == inner_next;
    }
    he_face_[he[i].index] = f.index;
  }
  for (int i = 0; i < cached; ++i) setNext(next_cache[i].first, next_cache[i].second);
  // A new edge adds a border halfedge (its twin); an old one, border until now, gets the face.
  for (int i = 0; i < 3; ++i) {
    if (is_new[i])
      ++border_halfedges_;
    else
      --border_halfedges_;
  }
  for (int i = 0; i < 3; ++i)
    if (needs_adjust[i]) adjustOutgoing(v[i]);
  return {f, AddFaceError::kNone};
}

void HalfedgeMesh::removeFace(FaceId f) {
  assert(!isDeleted(f));
  const HalfedgeId h0 = faceHalfedge(f);
  const HalfedgeId hs[3] = {h0, next(h0), next(next(h0))};
  VertexId vs[3];
  HalfedgeId unlinked[3];
  int n_unlinked = 0;
  for (int i = 0; i < 3; ++i) {
    he_face_[hs[i].index] = kNoIndex;
    if (isBorder(twin(hs[i]))) unlinked[n_unlinked++] = hs[i];
    vs[i] = head(hs[i]);
  }
  face_he_[f.index] = kNoIndex;
  // A halfedge whose twin has a face becomes border; an unlinked edge takes its border twin.
  border_halfedges_ = border_halfedges_ + 3 - 2 * static_cast<uint64_t>(n_unlinked);
  for (int i = 0; i < n_unlinked; ++i) {
    const HalfedgeId a = unlinked[i], b = twin(a);
    const VertexId va = head(a), vb = head(b);
    const HalfedgeId next_a = next(a), prev_a = prev(a), next_b = next(b), prev_b = prev(b);
    setNext(prev_a, next_b);
    setNext(prev_b, next_a);
    if (outgoing(va) == b) vertex_out_[va.index] = next_a == b ? kNoIndex : next_a.index;
    if (outgoing(vb) == a) vertex_out_[vb.index] = next_b == a ? kNoIndex : next_b.index;
    for (HalfedgeId h : {a, b}) he_next_[h.index] = he_prev_[h.index] = kNoIndex;
  }
  for (VertexId v : vs) adjustOutgoing(v);
}

Status HalfedgeMesh::validate() const {
  auto fail = [](const std::string& m) { return Status::internal("half-edge mesh: " + m); };
  const uint32_t nh = halfedgeCount();
  if (nh % 2) return fail("odd halfedge count");
  for (uint32_t i = 0; i < nh; ++i) {
    const HalfedgeId h(i);
    if (isDeleted(h)) {
      if (!isDeleted(twin(h))) return fail("half a deleted edge at " + std::to_string(i));
      continue;
    }
    if (he_next_[i] >= nh || he_prev_[i] >= nh)
      return fail("halfedge " + std::to_string(i) + " unlinked");
    if (isDeleted(next(h)) || isDeleted(prev(h)))
      return fail("halfedge " + std::to_string(i) + " linked to a deleted one");
    if (prev(next(h)) != h) return fail("prev(next(h)) != h at " + std::to_string(i));
    if (tail(next(h)) != head(h))
      return fail("next(h) does not start at head(h) at " + std::to_string(i));
    if (face(next(h)) != face(h)) return fail("face changes along a loop at " + std::to_string(i));
    if (head(h) == tail(h)) return fail("loop edge at " + std::to_string(i));
    if (isBorder(h) && isBorder(twin(h))) return fail("edge with no face at " + std::to_string(i));
  }
  for (uint32_t f = 0; f < faceCount(); ++f) {
    if (isDeleted(FaceId(f))) continue;
    const HalfedgeId h = faceHalfedge(FaceId(f));
    if (face(h) != FaceId(f)) return fail("face " + std::to_string(f) + " halfedge mismatch");
    if (isDeleted(h)) return fail("face " + std::to_string(f) + " uses a deleted halfedge");
    if (next(next(next(h))) != h) return fail("face " + std::to_string(f) + " is not a triangle");
  }
  // Every halfedge is reached by circulating its tail vertex, exactly once; the vertex points at
  // a border halfedge whenever it has one.
  std::vector<uint8_t> seen(nh, 0);
  for (uint32_t vi = 0; vi < vertexCount(); ++vi) {
    const VertexId v(vi);
    const HalfedgeId start = outgoing(v);
    if (!start.valid()) continue;
    if (tail(start) != v)
      return fail("vertex " + std::to_string(vi) + " outgoing halfedge does not start at it");
    bool any_border = false;
    HalfedgeId h = start;
    do {
      if (tail(h) != v) return fail("circulation leaves vertex " + std::to_string(vi));
      if (seen[h.index])
        return fail("circulation of vertex " + std::to_string(vi) + " does not close");
      seen[h.index] = 1;
      any_border |= isBorder(h);
      h = nextOutgoing(h);
    } while (h != start);
    if (any_border && !isBorder(start))
      return fail("vertex " + std::to_string(vi) +
                  " on the border does not point at a border halfedge");
  }
  for (uint32_t i = 0; i < nh; ++i)
    if (!seen[i] && !isDeleted(HalfedgeId(i)))
      return fail("halfedge " + std::to_string(i) + " not reachable from its vertex");
  // Faces point only at live faces' halfedges; no two edges join the same pair of vertices.
  for (uint32_t i = 0; i < nh; ++i) {
    const FaceId f = face(HalfedgeId(i));
    if (f.valid() && (f.index >= faceCount() || isDeleted(f)))
      return fail("halfedge " + std::to_string(i) + " points at a deleted face");
  }
  for (uint32_t i = 0; i < nh; i += 2) {
    const HalfedgeId h(i);
    if (isDeleted(h)) continue;
    if (findHalfedge(tail(h), head(h)) != h)
      return fail("duplicate edge at halfedge " + std::to_string(i));
  }
  uint64_t border = 0;
  for (uint32_t i = 0; i < nh; ++i) border += !isDeleted(HalfedgeId(i)) && isBorder(HalfedgeId(i));
  if (border != border_halfedges_)
    return fail("border halfedge count " + std::to_string(border_halfedges_) + ", counted " +
                std::to_string(border));
  return Status::ok();
}

}  // namespace meshfuse
