#include "meshfuse/mesh/fan_repair.h"

#include <algorithm>
#include <numeric>

namespace meshfuse {
namespace {

struct Incidence {
  std::vector<uint32_t> offset, faces;
};

// The alive faces of each vertex with `of[v]` set, by face index (none for the others: a
// range grid's repair examines only the vertices next to its gaps, a small part of them).
void buildIncidence(uint32_t vertex_count, std::span<const Triangle> faces,
                    std::span<const uint8_t> alive, std::span<const uint8_t> of, Incidence& inc) {
  inc.offset.assign(vertex_count + 1, 0);
  for (size_t f = 0; f < faces.size(); ++f)
    if (alive[f])
      for (uint32_t v : faces[f]) inc.offset[v + 1] += of[v] != 0;
  std::partial_sum(inc.offset.begin(), inc.offset.end(), inc.offset.begin());
  inc.faces.resize(inc.offset.back());
  inc.faces.shrink_to_fit();
  for (size_t f = 0; f < faces.size(); ++f)
    if (alive[f])
      for (uint32_t v : faces[f])
        if (of[v]) inc.faces[inc.offset[v]++] = static_cast<uint32_t>(f);
  // offset[v] now holds where v's faces end: shift back by one vertex.
  for (uint32_t v = vertex_count; v > 0; --v) inc.offset[v] = inc.offset[v - 1];
  inc.offset[0] = 0;
}

}  // namespace

VertexFans fansAround(uint32_t v, std::span<const Triangle> faces,
                      std::span<const uint32_t> incident) {
  VertexFans out;
  std::vector<uint32_t> scratch;
  fansAround(v, faces, incident, out, scratch);
  return out;
}

void fansAround(uint32_t v, std::span<const Triangle> faces, std::span<const uint32_t> incident,
                VertexFans& out, std::vector<uint32_t>& scratch) {
  out.faces.assign(incident.begin(), incident.end());
  out.fan_count = 0;
  const size_t n = out.faces.size();
  // scratch: the union-find parents, then each root's fan label.
  scratch.assign(2 * n, kNoIndex);
  uint32_t* parent = scratch.data();
  uint32_t* label = parent + n;
  std::iota(parent, parent + n, 0u);
  auto find = [&](uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  // Two faces around v are in one fan if they share an edge (v, w).
  auto others = [&](uint32_t f, uint32_t& w0, uint32_t& w1) {
    const Triangle& t = faces[f];
    const int k = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
    w0 = t[(k + 1) % 3];
    w1 = t[(k + 2) % 3];
  };
  for (size_t i = 0; i < n; ++i) {
    uint32_t a0, a1;
    others(out.faces[i], a0, a1);
    for (size_t j = i + 1; j < n; ++j) {
      uint32_t b0, b1;
      others(out.faces[j], b0, b1);
      if (a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1)
        parent[find(static_cast<uint32_t>(i))] = find(static_cast<uint32_t>(j));
    }
  }
  out.fan.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t r = find(static_cast<uint32_t>(i));
    if (label[r] == kNoIndex) label[r] = out.fan_count++;
    out.fan[i] = label[r];
  }
}

uint64_t dropBowTieFans(uint32_t vertex_count, std::span<const Triangle> faces,
                        std::span<uint8_t> alive, std::span<const uint32_t> rank,
                        std::span<const uint8_t> only_at, const ParallelFor& parallel,
                        std::span<const uint8_t> frozen) {
  uint64_t dropped = 0;
  std::vector<uint8_t> examine(vertex_count, 1);
  if (!only_at.empty()) std::copy(only_at.begin(), only_at.end(), examine.begin());
  // Each round: the faces alive at its start, for the vertices it examines.
  Incidence inc;
  const size_t pieces = piecesFor(parallel, vertex_count, 1 << 16);
  struct Piece {
    std::vector<uint32_t> to_drop, incident, scratch;
    VertexFans fans;
  };
  std::vector<Piece> part(pieces);
  while (true) {
    buildIncidence(vertex_count, faces, alive, examine, inc);
    forPieces(parallel, pieces, [&](size_t k) {
      Piece& p = part[k];
      p.to_drop.clear();
      const auto [v0, v1] = pieceRange(vertex_count, pieces, k);
      for (auto v = static_cast<uint32_t>(v0); v < v1; ++v) {
        if (!examine[v]) continue;
        const uint32_t b = inc.offset[v], e = inc.offset[v + 1];
        if (e - b < 2) continue;
        p.incident.clear();
        for (uint32_t i = b; i < e; ++i)
          if (alive[inc.faces[i]]) p.incident.push_back(inc.faces[i]);
        if (p.incident.size() < 2) continue;
        fansAround(v, faces, p.incident, p.fans, p.scratch);
        const VertexFans& fans = p.fans;
        if (fans.fan_count < 2) continue;
        std::vector<uint32_t> size(fans.fan_count, 0), best_rank(fans.fan_count, kNoIndex);
        std::vector<uint8_t> has_frozen(fans.fan_count, 0);
        for (size_t i = 0; i < fans.faces.size(); ++i) {
          ++size[fans.fan[i]];
          best_rank[fans.fan[i]] = std::min(best_rank[fans.fan[i]], rank[fans.faces[i]]);
          if (!frozen.empty() && frozen[fans.faces[i]]) has_frozen[fans.fan[i]] = 1;
        }
        uint32_t keep = 0;
        for (uint32_t f = 1; f < fans.fan_count; ++f)
          if (has_frozen[f] > has_frozen[keep] ||
              (has_frozen[f] == has_frozen[keep] &&
               (size[f] > size[keep] || (size[f] == size[keep] && best_rank[f] < best_rank[keep]))))
            keep = f;
        for (size_t i = 0; i < fans.faces.size(); ++i)
          if (fans.fan[i] != keep && (frozen.empty() || !frozen[fans.faces[i]]))
            p.to_drop.push_back(fans.faces[i]);
      }
    });
    bool any = false;
    for (const Piece& p : part) any = any || !p.to_drop.empty();
    if (!any) break;
    // Dropping a face changes the fans of its own three vertices only.
    std::fill(examine.begin(), examine.end(), 0);
    for (const Piece& p : part)
      for (uint32_t f : p.to_drop) {
        if (!alive[f]) continue;
        alive[f] = 0;
        ++dropped;
        for (uint32_t v : faces[f]) examine[v] = 1;
      }
  }
  return dropped;
}

std::vector<std::vector<FaceId>> fansAt(const HalfedgeMesh& mesh, VertexId v) {
  std::vector<std::vector<FaceId>> fans;
  const HalfedgeId start = mesh.outgoing(v);
  if (!start.valid()) return fans;
  // Start right after a border halfedge (outgoing(v) is one whenever v has a gap).
  HalfedgeId h = start;
  bool open = true;
  do {
    if (mesh.isBorder(h)) {
      open = true;
    } else {
      if (open) fans.emplace_back();
      open = false;
      fans.back().push_back(mesh.face(h));
    }
    h = mesh.nextOutgoing(h);
  } while (h != start);
  return fans;
}

}  // namespace meshfuse
