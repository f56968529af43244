#include "meshfuse/mesh/star_check.h"

#include <algorithm>

namespace meshfuse {

namespace {

struct Wedge {
  uint32_t p, n;  // the face's corner before and after the vertex, in winding order
};

// Open chains of one vertex's wedges (sorted by p): 0 or 1, or -1 if they do not form one fan.
// has_pred: scratch.
int64_t openChains(const Wedge* w, size_t count, std::vector<uint8_t>& has_pred) {
  if (count == 0) return 0;
  for (size_t i = 1; i < count; ++i)
    if (w[i].p == w[i - 1].p) return -1;  // an incoming edge twice
  // The next wedge of each (its p is this one's n), by binary search over p.
  auto successor = [&](const Wedge& x) -> std::ptrdiff_t {
    const Wedge* it = std::lower_bound(w, w + count, x.n,
                                       [](const Wedge& y, uint32_t n) { return y.p < n; });
    return it != w + count && it->p == x.n ? it - w : -1;
  };
  has_pred.assign(count, 0);
  size_t links = 0;
  for (size_t i = 0; i < count; ++i) {
    const std::ptrdiff_t s = successor(w[i]);
    if (s < 0) continue;
    if (has_pred[static_cast<size_t>(s)]) return -1;  // an outgoing edge twice
    has_pred[static_cast<size_t>(s)] = 1;
    ++links;
  }
  const size_t open = count - links;
  if (open > 1) return -1;  // several fans
  // Follow the chain from its first wedge (or from any wedge of a closed one): one fan only if
  // it passes every wedge.
  std::ptrdiff_t start = 0;
  if (open == 1)
    while (has_pred[static_cast<size_t>(start)]) ++start;
  size_t length = 0;
  std::ptrdiff_t at = start;
  do {
    ++length;
    at = successor(w[at]);
  } while (at >= 0 && at != start && length <= count);
  if (length != count) return -1;        // another chain, closed, besides this one
  if (open == 0 && count < 3) return -1;  // a face and its flipped twin
  return static_cast<int64_t>(open);
}

// Wedges whose n is no wedge's p: the vertex's outgoing edges with no face on their other
// side (w sorted by p).
uint64_t borderOut(const Wedge* w, size_t count) {
  uint64_t border = 0;
  for (size_t i = 0; i < count; ++i) {
    const Wedge* it =
        std::lower_bound(w, w + count, w[i].n, [](const Wedge& y, uint32_t n) { return y.p < n; });
    border += it == w + count || it->p != w[i].n;
  }
  return border;
}

// Calls star(v, wedges, count) for every vertex with faces, its wedges sorted by p, until it
// returns false; false if it did. Vertex range by vertex range, as manifoldBorderEdges says.
template <typename Star>
bool forEachStar(uint32_t vertex_count, const FaceBlocks& faces, size_t chunk_corners,
                 const uint32_t* degree, Star&& star) {
  std::vector<Wedge> wedges;
  std::vector<uint32_t> at;  // per vertex of the range: where its next wedge goes
  chunk_corners = std::max<size_t>(chunk_corners, 1);
  for (uint32_t v0 = 0; v0 < vertex_count;) {
    // The range: as many vertices as fit in chunk_corners (at least one).
    uint32_t v1 = v0;
    size_t corners = 0;
    while (v1 < vertex_count && (v1 == v0 || corners + degree[v1] <= chunk_corners))
      corners += degree[v1++];
    at.assign(v1 - v0 + 1, 0);
    for (uint32_t v = v0; v < v1; ++v) at[v - v0 + 1] = at[v - v0] + degree[v];
    wedges.resize(corners);
    faces([&](const Triangle* block, size_t count) {
      for (size_t f = 0; f < count; ++f) {
        const Triangle& t = block[f];
        for (int k = 0; k < 3; ++k)
          if (t[k] >= v0 && t[k] < v1) wedges[at[t[k] - v0]++] = {t[(k + 2) % 3], t[(k + 1) % 3]};
      }
    });
    // (at[v - v0] is now where v + 1's wedges begin.)
    size_t begin = 0;
    for (uint32_t v = v0; v < v1; ++v) {
      const size_t end = at[v - v0];
      Wedge* b = wedges.data() + begin;
      std::sort(b, wedges.data() + end, [](const Wedge& x, const Wedge& y) { return x.p < y.p; });
      if (end > begin && !star(v, b, end - begin)) return false;
      begin = end;
    }
    v0 = v1;
  }
  return true;
}

// Each vertex's face count; false if a face repeats a vertex.
bool countDegrees(uint32_t vertex_count, const FaceBlocks& faces, std::vector<uint32_t>& counted) {
  counted.assign(vertex_count, 0);
  bool repeats = false;
  faces([&](const Triangle* block, size_t count) {
    for (size_t f = 0; f < count; ++f) {
      const Triangle& t = block[f];
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) repeats = true;
      for (uint32_t v : t) ++counted[v];
    }
  });
  return !repeats;
}

FaceBlocks wholeList(const std::vector<Triangle>& faces) {
  return [&faces](const std::function<void(const Triangle*, size_t)>& visit) {
    visit(faces.data(), faces.size());
  };
}

}  // namespace

std::optional<uint64_t> manifoldBorderEdges(uint32_t vertex_count, const FaceBlocks& faces,
                                            size_t chunk_corners, const uint32_t* degrees) {
  std::vector<uint32_t> counted;
  if (!degrees) {
    if (!countDegrees(vertex_count, faces, counted)) return std::nullopt;
    degrees = counted.data();
  }
  uint64_t border = 0;
  std::vector<uint8_t> scratch;
  const bool pass = forEachStar(vertex_count, faces, chunk_corners, degrees,
                                [&](uint32_t, const Wedge* w, size_t count) {
                                  const int64_t open = openChains(w, count, scratch);
                                  if (open < 0) return false;
                                  border += static_cast<uint64_t>(open);
                                  return true;
                                });
  if (!pass) return std::nullopt;
  return border;
}

StarVerdicts checkStars(uint32_t vertex_count, const FaceBlocks& faces, size_t chunk_corners,
                        const uint32_t* degrees) {
  std::vector<uint32_t> counted;
  if (!degrees) {
    countDegrees(vertex_count, faces, counted);
    degrees = counted.data();
  }
  StarVerdicts out;
  out.failed.assign(vertex_count, 0);
  std::vector<uint8_t> scratch;
  forEachStar(vertex_count, faces, chunk_corners, degrees,
              [&](uint32_t v, const Wedge* w, size_t count) {
                bool repeats = false;  // a face with v twice gives a wedge naming v
                for (size_t i = 0; i < count; ++i) repeats |= w[i].p == v || w[i].n == v;
                if (repeats || openChains(w, count, scratch) < 0) {
                  out.failed[v] = 1;
                  ++out.failed_count;
                }
                out.border_halfedges += borderOut(w, count);
                return true;
              });
  return out;
}

StarVerdicts checkStars(uint32_t vertex_count, const std::vector<Triangle>& faces,
                        size_t chunk_corners) {
  return checkStars(vertex_count, wholeList(faces), chunk_corners, nullptr);
}

std::optional<uint64_t> manifoldBorderEdges(uint32_t vertex_count,
                                            const std::vector<Triangle>& faces,
                                            size_t chunk_corners) {
  return manifoldBorderEdges(vertex_count, wholeList(faces), chunk_corners);
}

}  // namespace meshfuse
