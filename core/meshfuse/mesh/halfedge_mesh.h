// Half-edge topology on flat arrays (geometry-central style): halfedges in pairs, twin(h) = h ^ 1;
// next / prev / head / face per halfedge; one outgoing halfedge per vertex, a border one
// whenever the vertex is on the border, so border loops give the previous and next border
// vertex in O(1) (paper II-B, "P" and "N").
//
// addFace follows OpenMesh's PolyConnectivity::add_face: a face may join a vertex that already
// has a border gap (creating a second gap temporarily, as a merge seed does), and joining two
// gaps that are not adjacent around a vertex relinks the patch in between. Faces that would
// make an edge non-manifold, an interior vertex complex, or the orientation inconsistent are
// refused with a reason; nothing is changed then. Unlike OpenMesh, a face that would close one
// fan around a vertex where other fans still meet is refused (kRelinkFailed) for any number
// of fans, not only two.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "meshfuse/common/huge_pages.h"
#include "meshfuse/common/status.h"
#include "meshfuse/mesh/scan_mesh.h"

namespace meshfuse {

// A typed 32-bit index without a mesh pointer (CGAL Surface_mesh style).
template <typename Tag>
struct Id {
  uint32_t index = kNoIndex;
  constexpr Id() = default;
  constexpr explicit Id(uint32_t i) : index(i) {}
  constexpr bool valid() const { return index != kNoIndex; }
  constexpr auto operator<=>(const Id&) const = default;
};
using VertexId = Id<struct VertexTag>;
using HalfedgeId = Id<struct HalfedgeTag>;
using FaceId = Id<struct FaceTag>;

enum class AddFaceError : uint8_t {
  kNone,
  kDegenerate,     // repeated vertex
  kComplexVertex,  // a vertex is interior (fully surrounded); another face there is non-manifold
  kComplexEdge,    // the directed edge already has a face: non-manifold edge or flipped face
  kRelinkFailed,   // no free gap to move a patch into (OpenMesh's "patch re-linking failed")
  kDuplicate,      // the same three vertices already form a face (wound the other way)
};
const char* addFaceErrorName(AddFaceError e);

class HalfedgeMesh {
 public:
  explicit HalfedgeMesh(uint32_t vertex_count = 0) : vertex_out_(vertex_count, kNoIndex) {}

  void reserveFaces(size_t n) { reserve(n, n * 4); }
  void reserve(size_t faces, size_t halfedges) {
    reserveHuge(face_he_, faces);
    reserveHuge(he_head_, halfedges);
    reserveHuge(he_next_, halfedges);
    reserveHuge(he_prev_, halfedges);
    reserveHuge(he_face_, halfedges);
  }
  // Empty again with `vertex_count` isolated vertices; the memory is kept for the next use.
  void reset(uint32_t vertex_count) {
    he_head_.clear();
    he_next_.clear();
    he_prev_.clear();
    he_face_.clear();
    face_he_.clear();
    vertex_out_.assign(vertex_count, kNoIndex);
    border_halfedges_ = 0;
  }

  struct AddResult {
    FaceId face;
    AddFaceError error = AddFaceError::kNone;
  };
  AddResult addFace(VertexId a, VertexId b, VertexId c);
  // A face id that is deleted from the start (isDeleted), so that the ids of the faces added
  // after it match an outside numbering that has faces the mesh leaves out.
  FaceId addDeletedFace() {
    face_he_.push_back(kNoIndex);
    return FaceId(static_cast<uint32_t>(face_he_.size() - 1));
  }
  // Removes a face (OpenMesh's delete_face): its halfedges become border, edges left without
  // any face are unlinked, vertices left without edges become isolated. The face id and the
  // removed halfedges stay as tombstones (ids of other elements do not change).
  void removeFace(FaceId f);
  bool isDeleted(FaceId f) const { return face_he_[f.index] == kNoIndex; }
  bool isDeleted(HalfedgeId h) const { return he_next_[h.index] == kNoIndex; }
  // What addFace(a, b, c) would answer, without changing anything.
  AddFaceError checkFace(VertexId a, VertexId b, VertexId c) const;

  uint32_t vertexCount() const { return static_cast<uint32_t>(vertex_out_.size()); }
  // Face and halfedge ids run up to these counts; some may be deleted (isDeleted).
  uint32_t faceCount() const { return static_cast<uint32_t>(face_he_.size()); }
  uint32_t halfedgeCount() const { return static_cast<uint32_t>(he_head_.size()); }

  static HalfedgeId twin(HalfedgeId h) { return HalfedgeId(h.index ^ 1u); }
  HalfedgeId next(HalfedgeId h) const { return HalfedgeId(he_next_[h.index]); }
  HalfedgeId prev(HalfedgeId h) const { return HalfedgeId(he_prev_[h.index]); }
  VertexId head(HalfedgeId h) const { return VertexId(he_head_[h.index]); }
  VertexId tail(HalfedgeId h) const { return VertexId(he_head_[h.index ^ 1u]); }
  FaceId face(HalfedgeId h) const { return FaceId(he_face_[h.index]); }
  bool isBorder(HalfedgeId h) const { return he_face_[h.index] == kNoIndex; }

  // An outgoing halfedge of v; a border one if v is on the border; invalid if v is isolated.
  HalfedgeId outgoing(VertexId v) const { return HalfedgeId(vertex_out_[v.index]); }
  bool isIsolated(VertexId v) const { return vertex_out_[v.index] == kNoIndex; }
  // Isolated, or with at least one outgoing border halfedge: a face can still be added here.
  bool isBorderVertex(VertexId v) const {
    const uint32_t h = vertex_out_[v.index];
    return h == kNoIndex || he_face_[h] == kNoIndex;
  }
  // Number of outgoing border halfedges: 0 interior, 1 a manifold border vertex, >1 a vertex
  // where separate fans meet (non-manifold, a "bow-tie").
  int borderGapCount(VertexId v) const;

  // The halfedge u -> v, or invalid.
  HalfedgeId findHalfedge(VertexId u, VertexId v) const;
  // Rotates around tail(h): the next outgoing halfedge clockwise.
  HalfedgeId nextOutgoing(HalfedgeId h) const { return next(twin(h)); }

  HalfedgeId faceHalfedge(FaceId f) const { return HalfedgeId(face_he_[f.index]); }
  std::array<VertexId, 3> faceVertices(FaceId f) const {
    const HalfedgeId h = faceHalfedge(f);
    return {tail(h), head(h), head(next(h))};
  }

  // Border halfedges not deleted (kept up to date by addFace and removeFace).
  uint64_t borderHalfedgeCount() const { return border_halfedges_; }
  // Checks every connectivity invariant; the message names the first broken one.
  Status validate() const;

 private:
  // What checkFace found: the face's three halfedges where they exist.
  struct FaceProbe {
    HalfedgeId he[3];
    bool is_new[3];
  };
  AddFaceError probeFace(VertexId a, VertexId b, VertexId c, FaceProbe& probe) const;
  HalfedgeId newEdge(VertexId from, VertexId to);
  void setNext(HalfedgeId a, HalfedgeId b) {
    he_next_[a.index] = b.index;
    he_prev_[b.index] = a.index;
  }
  void adjustOutgoing(VertexId v);

  std::vector<uint32_t> he_head_, he_next_, he_prev_, he_face_;
  std::vector<uint32_t> vertex_out_;
  std::vector<uint32_t> face_he_;
  uint64_t border_halfedges_ = 0;
};

}  // namespace meshfuse
