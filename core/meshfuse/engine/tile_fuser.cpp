#include "meshfuse/engine/tile_fuser.h"

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>

#include "meshfuse/common/gallop.h"
#include "meshfuse/common/radix_sort.h"
#include "meshfuse/common/seconds.h"
#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/geometry/cell_mask.h"

namespace meshfuse::engine {

ScanInfo scanInfo(const ScanMesh& s, uint64_t repaired_dropped) {
  ScanInfo info;
  static_cast<ScanColumns&>(info) = scanColumns(s);
  info.vertices = s.vertexCount();
  info.triangles = s.triangles.size();
  info.repaired_dropped = repaired_dropped;
  info.sensor = s.sensor;
  return info;
}

std::string encodeScanTable(const std::vector<ScanInfo>& scans) {
  nlohmann::ordered_json j = nlohmann::json::array();
  for (const ScanInfo& s : scans) {
    nlohmann::ordered_json attributes = nlohmann::json::array();
    for (const auto& [name, type] : s.attributes)
      attributes.push_back({{"name", name}, {"type", std::string(plyTypeName(type))}});
    j.push_back({{"file", s.file},
                 {"vertices", s.vertices},
                 {"triangles", s.triangles},
                 {"repaired_dropped", s.repaired_dropped},
                 {"position_type",
                  {std::string(plyTypeName(s.position_type[0])),
                   std::string(plyTypeName(s.position_type[1])),
                   std::string(plyTypeName(s.position_type[2]))}},
                 {"sensor",
                  {{"kind", static_cast<int>(s.sensor.kind)},
                   {"position", {s.sensor.position.x, s.sensor.position.y, s.sensor.position.z}},
                   {"toward",
                    {s.sensor.toward_sensor.x, s.sensor.toward_sensor.y,
                     s.sensor.toward_sensor.z}}}},
                 {"attributes", attributes}});
  }
  return j.dump();
}

Result<std::vector<ScanInfo>> decodeScanTable(std::string_view text) {
  std::vector<ScanInfo> out;
  try {
    const auto j = nlohmann::json::parse(text);
    auto type = [](const nlohmann::json& v) {
      auto t = parsePlyType(v.get<std::string>());
      if (!t) throw std::runtime_error("unknown scalar type " + v.get<std::string>());
      return *t;
    };
    auto vec = [](const nlohmann::json& v) {
      return Vec3{v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>()};
    };
    for (const auto& s : j) {
      ScanInfo info;
      info.file = s.at("file").get<std::string>();
      info.vertices = s.at("vertices").get<uint32_t>();
      info.triangles = s.at("triangles").get<uint64_t>();
      info.repaired_dropped = s.at("repaired_dropped").get<uint64_t>();
      for (int a = 0; a < 3; ++a) info.position_type[a] = type(s.at("position_type").at(a));
      const auto& sensor = s.at("sensor");
      const int kind = sensor.at("kind").get<int>();
      if (kind < 0 || kind > 2) throw std::runtime_error("unknown sensor kind");
      info.sensor.kind = static_cast<SensorKind>(kind);
      info.sensor.position = vec(sensor.at("position"));
      info.sensor.toward_sensor = vec(sensor.at("toward"));
      for (const auto& a : s.at("attributes"))
        info.attributes.emplace_back(a.at("name").get<std::string>(), type(a.at("type")));
      out.push_back(std::move(info));
    }
  } catch (const std::exception& e) {
    return Status::invalid(std::string("scan table: ") + e.what());
  }
  return out;
}

uint64_t repairForFusion(ScanMesh& scan, double max_input_edge) {
  return repairScan(scan, max_input_edge) + scan.dropped_degenerate_faces;
}

namespace {

// The lattice origin for tiles of `size` (see chooseTiling).
Vec3 chooseOrigin(const std::vector<Vec3>& centroids, double size, double halo) {
  constexpr int kSteps = 16;
  Vec3 origin;
  for (int a = 0; a < 3; ++a) {
    uint64_t best_count = 0;
    for (int k = 0; k < kSteps; ++k) {
      const double o = size * k / kSteps;
      uint64_t count = 0;
      for (const Vec3& c : centroids) {
        const double t = (c[a] - o) / size;
        const double from_side = (t - std::floor(t)) * size;  // [0, size)
        count += std::min(from_side, size - from_side) < halo;
      }
      if (k == 0 || count < best_count) {
        best_count = count;
        origin[a] = o;
      }
    }
  }
  return origin;
}

}  // namespace

Tiling chooseTiling(const std::vector<ScanMesh>& scans, const FusionOptions& options,
                    const TiledOptions& tiled, double weight) {
  std::vector<double> edges;  // a sample, for the typical edge
  std::vector<Vec3> centroids;  // a sample, for the tile size
  uint64_t triangles = 0;
  for (const ScanMesh& s : scans) triangles += s.triangles.size();
  const size_t stride = std::max<uint64_t>(1, triangles / 65536);
  for (const ScanMesh& s : scans)
    for (size_t f = 0; f < s.triangles.size(); f += stride) {
      const Triangle& t = s.triangles[f];
      const Vec3 &a = s.positions[t[0]], &b = s.positions[t[1]], &c = s.positions[t[2]];
      edges.push_back(distance(a, b));
      centroids.push_back((a + b + c) / 3.0);
    }
  double typical_edge = 0;
  if (!edges.empty()) {
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
    typical_edge = edges[edges.size() / 2];
  }
  const double halo = tiled.halo > 0 ? tiled.halo : haloWidth(options, typical_edge);
  auto withOrigin = [&](double size) {
    return Tiling{size, halo, tiled.origin ? *tiled.origin : chooseOrigin(centroids, size, halo)};
  };
  if (tiled.tile_size > 0) return withOrigin(tiled.tile_size);
  // The largest size (the halo times a power of two) whose tiles hold about target_triangles
  // as a typical triangle sees it: sum of squared counts over the sum of counts, estimated
  // from the sample (each sample face standing for stride x weight faces).
  const double per_sample = static_cast<double>(stride) * weight;
  double size = std::max(halo, 1e-9);
  size_t tiles_now = 0;  // tiles of `size` (0: not counted yet)
  for (int k = 0; k < 40 && !centroids.empty(); ++k) {
    const double next = size * 2;
    const TileLattice lattice(next);
    std::vector<uint64_t> codes;
    codes.reserve(centroids.size());
    for (const Vec3& c : centroids)
      if (lattice.inRange(c)) codes.push_back(mortonCode(lattice.tileOf(c)));
    std::sort(codes.begin(), codes.end());
    double sum = 0, sum_sq = 0;
    size_t tiles = 0;
    for (size_t i = 0; i < codes.size(); ++tiles) {
      size_t j = i;
      while (j < codes.size() && codes[j] == codes[i]) ++j;
      const double n = static_cast<double>(j - i) * per_sample;
      sum += n;
      sum_sq += n * n;
      i = j;
    }
    if (sum == 0 || sum_sq / sum > static_cast<double>(tiled.target_triangles)) break;
    // Larger tiles no longer gather more (one tile, or the few around the origin the data
    // straddles): stay at the smaller size.
    if (tiles == tiles_now) break;
    size = next;
    tiles_now = tiles;
  }
  return withOrigin(size);
}

namespace {

// The point that decides a triangle's tile: its centroid, summed in the order of the vertices'
// global ids, so every tile computes the same bits for the same triangle.
Vec3 ownerPoint(std::array<std::pair<uint64_t, Vec3>, 3> v) {
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return (v[0].second + v[1].second + v[2].second) / 3.0;
}

Vec3 position(const TileVertexRecord& v) { return {v.x, v.y, v.z}; }

}  // namespace

namespace {

// bucketScan and bucketPiece: a whole scan, or a piece of one (numbers of its own, mapped).
Status bucketFaces(const ScanMesh& s, const ScanPiece* piece, uint32_t scan_id,
                   const TileLattice& lattice,
                   const std::function<Status(uint64_t, TileInput&&)>& emit,
                   uint32_t max_chunk_faces, const ParallelFor& parallel) {
  const uint32_t nf = static_cast<uint32_t>(s.triangles.size());
  auto gidOf = [&](uint32_t v) { return globalVertexId(scan_id, piece ? piece->vertex[v] : v); };
  auto ownerOf = [&](const Triangle& t) {
    return ownerPoint({std::pair{gidOf(t[0]), s.positions[t[0]]},
                       std::pair{gidOf(t[1]), s.positions[t[1]]},
                       std::pair{gidOf(t[2]), s.positions[t[2]]}});
  };
  // A piece's chunks are numbered after the piece, so that a tile's chunks of a scan come in
  // the scan's face order as a whole scan's do.
  constexpr uint32_t kChunksPerPiece = 1u << 16;
  if (piece && piece->index >= kChunksPerPiece)
    return Status::invalid(s.file + ": more than " + std::to_string(kChunksPerPiece) +
                           " bands in one scan");
  // Memory: at most 12 bytes a face and 8 a vertex besides the scan (a file of 10 M triangles
  // is held whole while it is bucketed). A face's owner tile is kept as an index into the
  // scan's tiles (Morton codes, ascending): the codes where the tile changes from one face to
  // the next give the list (faces come in scan order, so neighbours mostly share a tile).
  std::vector<uint64_t> code(nf);  // per face: its owner tile's Morton code
  const size_t face_pieces = piecesFor(parallel, nf, 1 << 16);
  std::vector<std::vector<uint64_t>> changes(face_pieces);
  std::vector<uint8_t> beyond(face_pieces, 0);
  forPieces(parallel, face_pieces, [&](size_t k) {
    const auto [b, e] = pieceRange(nf, face_pieces, k);
    for (auto f = static_cast<uint32_t>(b); f < e; ++f) {
      const Vec3 c = ownerOf(s.triangles[f]);
      if (!lattice.inRange(c)) {
        beyond[k] = 1;
        return;
      }
      code[f] = mortonCode(lattice.tileOf(c));
      if (changes[k].empty() || changes[k].back() != code[f]) changes[k].push_back(code[f]);
    }
    std::sort(changes[k].begin(), changes[k].end());
    changes[k].erase(std::unique(changes[k].begin(), changes[k].end()), changes[k].end());
  });
  if (std::find(beyond.begin(), beyond.end(), 1) != beyond.end())
    return Status::invalid(
        s.file + ": coordinates beyond " + std::to_string(lattice.size() * kTileCoordLimit) +
        " m from the origin for tiles of " + std::to_string(lattice.size()) + " m");
  std::vector<uint64_t> tiles;  // the scan's tiles, ascending
  for (auto& c : changes) {
    tiles.insert(tiles.end(), c.begin(), c.end());
    std::vector<uint64_t>().swap(c);
  }
  std::sort(tiles.begin(), tiles.end());
  tiles.erase(std::unique(tiles.begin(), tiles.end()), tiles.end());
  std::vector<uint32_t> tile_of(nf);  // per face: index into tiles
  forPieces(parallel, face_pieces, [&](size_t k) {
    const auto [b, e] = pieceRange(nf, face_pieces, k);
    uint64_t last = 0;
    uint32_t last_index = kNoIndex;
    for (auto f = static_cast<uint32_t>(b); f < e; ++f) {
      if (last_index == kNoIndex || code[f] != last) {
        last = code[f];
        last_index = static_cast<uint32_t>(std::lower_bound(tiles.begin(), tiles.end(), last) -
                                           tiles.begin());
      }
      tile_of[f] = last_index;
    }
  });
  std::vector<uint64_t>().swap(code);
  // A whole scan's vertices: their degrees and, per vertex, its first face, then that face's
  // tile (an index into tiles). A piece has them from the whole scan.
  std::vector<uint32_t> degree, first_tile;
  if (!piece) {
    degree.assign(s.vertexCount(), 0);
    first_tile.assign(s.vertexCount(), kNoIndex);
    for (uint32_t f = 0; f < nf; ++f)
      for (uint32_t v : s.triangles[f]) {
        ++degree[v];
        first_tile[v] = std::min(first_tile[v], f);
      }
    for (uint32_t& t : first_tile)
      if (t != kNoIndex) t = tile_of[t];
  }
  auto homeOf = [&](uint32_t v) -> uint64_t {
    if (!piece) return first_tile[v] == kNoIndex ? 0 : tiles[first_tile[v]];
    const Triangle& t = piece->first_face_of[v];
    return t[0] == kNoIndex ? 0 : mortonCode(lattice.tileOf(ownerOf(t)));
  };
  // The faces by tile, then face: a counting sort (stable) on the tile index.
  std::vector<uint64_t> tile_begin(tiles.size() + 1, 0);
  for (const uint32_t t : tile_of) ++tile_begin[t + 1];
  for (size_t t = 0; t < tiles.size(); ++t) tile_begin[t + 1] += tile_begin[t];
  std::vector<uint32_t> order(nf);  // face numbers
  {
    std::vector<uint64_t> next(tile_begin.begin(), tile_begin.end() - 1);
    for (uint32_t f = 0; f < nf; ++f) order[next[tile_of[f]]++] = f;
  }
  std::vector<uint32_t>().swap(tile_of);

  // The inputs to emit: faces [begin, end) of `order`, all of one tile.
  struct Part {
    uint64_t morton;
    uint32_t chunk;
    size_t begin, end;
  };
  std::vector<Part> parts;
  for (size_t t = 0; t < tiles.size(); ++t) {
    size_t i = tile_begin[t];
    const size_t end = tile_begin[t + 1];
    for (uint32_t chunk = 0; i < end; ++chunk) {
      const size_t stop = std::min<size_t>(end, i + max_chunk_faces);
      if (piece && chunk >= kChunksPerPiece)
        return Status::invalid(s.file + ": too many faces of one tile in a band");
      parts.push_back({tiles[t], piece ? piece->index * kChunksPerPiece + chunk : chunk, i, stop});
      i = stop;
    }
  }
  const auto stride = static_cast<uint32_t>(attributeStride(scanColumns(s)));
  auto make = [&](const Part& part, std::vector<uint32_t>& used, std::vector<uint32_t>& scratch) {
    const Aabb tile = lattice.box(tileOfMorton(part.morton));
    TileInput in;
    in.scan = scan_id;
    in.chunk = part.chunk;
    in.attribute_stride = stride;
    used.clear();
    in.faces.reserve(part.end - part.begin);
    for (size_t k = part.begin; k < part.end; ++k) {
      const uint32_t f = order[k];
      const Triangle& t = s.triangles[f];
      in.faces.push_back({scan_id,
                          static_cast<uint32_t>(piece ? piece->first_face + f : f),
                          {gidOf(t[0]), gidOf(t[1]), gidOf(t[2])}});
      for (uint32_t v : t) {
        used.push_back(v);
        const Vec3& p = s.positions[v];
        for (int a = 0; a < 3; ++a)
          in.reach = std::max({in.reach, tile.lo[a] - p[a], p[a] - tile.hi[a]});
      }
    }
    // By id (prepareChunk searches them so): a piece's window numbers are not in id order.
    radixSort(used, scratch, [&](uint32_t v) { return uint64_t{piece ? piece->vertex[v] : v}; });
    used.erase(std::unique(used.begin(), used.end()), used.end());
    in.vertices.reserve(used.size());
    in.vertex_attributes.reserve(used.size() * stride);
    for (uint32_t v : used) {
      const Vec3& p = s.positions[v];
      in.vertices.push_back({gidOf(v), p.x, p.y, p.z, s.sourceIndex(v),
                             piece ? piece->degree[v] : degree[v], homeOf(v)});
      for (const AttributeColumn& a : s.attributes)
        in.vertex_attributes.insert(in.vertex_attributes.end(), a.at(v),
                                    a.at(v) + scalarSize(a.type));
    }
    return in;
  };
  // In windows of about a chunk's faces (memory: the window's inputs), emitted in order;
  // without parallelism one input at a time.
  std::vector<TileInput> made;
  for (size_t w = 0; w < parts.size();) {
    size_t w_end = w, faces = 0;
    while (w_end < parts.size() && (w_end == w || (parallel && faces < max_chunk_faces)))
      faces += parts[w_end].end - parts[w_end].begin, ++w_end;
    made.assign(w_end - w, TileInput{});
    forPieces(parallel, w_end - w, [&](size_t k) {
      std::vector<uint32_t> used, scratch;
      made[k] = make(parts[w + k], used, scratch);
    });
    for (size_t k = 0; k < made.size(); ++k)
      MESHFUSE_RETURN_IF_ERROR(emit(parts[w + k].morton, std::move(made[k])));
    w = w_end;
  }
  return Status::ok();
}

}  // namespace

Status bucketScan(const ScanMesh& s, uint32_t scan_id, const TileLattice& lattice,
                  const std::function<Status(uint64_t, TileInput&&)>& emit,
                  uint32_t max_chunk_faces, const ParallelFor& parallel) {
  return bucketFaces(s, nullptr, scan_id, lattice, emit, max_chunk_faces, parallel);
}

Status bucketPiece(const ScanPiece& piece, uint32_t scan_id, const TileLattice& lattice,
                   const std::function<Status(uint64_t, TileInput&&)>& emit,
                   uint32_t max_chunk_faces, const ParallelFor& parallel) {
  return bucketFaces(piece.mesh, &piece, scan_id, lattice, emit, max_chunk_faces, parallel);
}

size_t LoadedChunk::bytes() const {
  return face.size() * (sizeof(face[0]) + sizeof(corners[0])) +
         vertices.size() * sizeof(TileVertexRecord) + vertex_attributes.size();
}

Result<LoadedChunk> prepareChunk(TileInput&& input) {
  LoadedChunk c;
  c.scan = input.scan;
  c.reach = input.reach;
  c.vertices = std::move(input.vertices);
  c.vertex_attributes = std::move(input.vertex_attributes);
  c.attribute_stride = input.attribute_stride;
  const std::vector<TileFaceRecord> faces = std::move(input.faces);
  const auto& vs = c.vertices;
  c.face.resize(faces.size());
  c.corners.resize(faces.size());
  // Faces come by index, so each corner is near the same corner of the face before: searched
  // from there (gallopLowerBound), not over all the vertices.
  size_t hint[3] = {0, 0, 0};
  auto gidLess = [](const TileVertexRecord& v, uint64_t g) { return v.gid < g; };
  for (size_t f = 0; f < faces.size(); ++f) {
    const TileFaceRecord& face = faces[f];
    if (face.scan != c.scan)
      return Status::invalid("tile input of scan " + std::to_string(c.scan) + ": face " +
                             std::to_string(face.face) + " is of scan " +
                             std::to_string(face.scan));
    for (int k = 0; k < 3; ++k) {
      const size_t i = gallopLowerBound(vs.data(), vs.size(), hint[k], face.v[k], gidLess);
      if (i == vs.size() || vs[i].gid != face.v[k])
        return Status::invalid("tile input of scan " + std::to_string(face.scan) + ": face " +
                               std::to_string(face.face) + " uses a vertex it does not hold");
      hint[k] = i;
      c.corners[f][k] = static_cast<uint32_t>(i);
    }
    c.face[f] = face.face;
  }
  return c;
}

void TileContext::setTiles(std::vector<uint64_t> morton, std::vector<double> reach) {
  tiles_ = std::move(morton);
  reach_ = std::move(reach);
  assert(reach_.size() == tiles_.size());
  // At most kFar tiles are checked one by one; the search around a run's region goes at least
  // a tile farther (a tile's reach is mostly a fraction of its size).
  constexpr size_t kFar = 1024;
  near_reach_ = lattice.size();
  if (reach_.size() > kFar) {
    std::vector<double> sorted = reach_;
    std::nth_element(sorted.begin(), sorted.begin() + kFar, sorted.end(), std::greater<>());
    near_reach_ = std::max(near_reach_, sorted[kFar]);
  }
  far_.clear();
  max_reach_ = 0;
  for (size_t i = 0; i < reach_.size(); ++i) {
    if (reach_[i] > near_reach_) far_.push_back(static_cast<uint32_t>(i));
    max_reach_ = std::max(max_reach_, reach_[i]);
  }
}

bool TileContext::hasTile(uint64_t morton) const {
  return std::binary_search(tiles_.begin(), tiles_.end(), morton);
}

size_t TileContext::tileIndex(uint64_t morton) const {
  const auto it = std::lower_bound(tiles_.begin(), tiles_.end(), morton);
  return it != tiles_.end() && *it == morton ? static_cast<size_t>(it - tiles_.begin())
                                             : tiles_.size();
}

namespace {

// A loaded vertex: its record and attribute bytes in a tile input.
struct VertexRef {
  const TileVertexRecord* rec = nullptr;
  const uint8_t* attributes = nullptr;
};

// The loaded inputs around a tile.
class Neighbourhood {
 public:
  // Inputs of every tile whose faces may reach `region`: the core of `center` grown by
  // reach[side] on each side (MergeBounds' side bits). A tile is loaded only if its reach
  // (TileContext::tileReach) takes its faces into the region.
  Status load(const TileContext& c, const TileCoord& center, const std::array<double, 6>& reach,
              const Aabb& region, std::vector<TileChunks>& hold) {
    chunks_.clear();
    auto take = [&](const TileCoord& n, size_t index) -> Status {
      const Aabb box = c.lattice.box(n);
      if (!box.inflated(c.tileReach(index)).overlaps(region)) return Status::ok();
      const uint64_t m = c.tiles()[index];
      auto loaded = c.load(m);
      if (!loaded.isOk()) return loaded.status();
      bool any = false;
      for (const LoadedChunk& in : **loaded) {
        if (!box.inflated(in.reach).overlaps(region)) continue;
        chunks_.push_back({&in, m});
        any = true;
      }
      if (any) hold.push_back(std::move(*loaded));
      return Status::ok();
    };
    // The tiles reaching at most nearReach(): in the block of tiles within that of the region.
    std::array<int32_t, 6> r;
    for (int side = 0; side < 6; ++side)
      r[side] = static_cast<int32_t>(std::ceil((reach[side] + c.nearReach()) / c.lattice.size()));
    for (int32_t dx = -r[0]; dx <= r[3]; ++dx)
      for (int32_t dy = -r[1]; dy <= r[4]; ++dy)
        for (int32_t dz = -r[2]; dz <= r[5]; ++dz) {
          const TileCoord n{center.x + dx, center.y + dy, center.z + dz};
          auto outside = [](int32_t a) { return a < -kTileCoordLimit || a >= kTileCoordLimit; };
          if (outside(n.x) || outside(n.y) || outside(n.z)) continue;
          const size_t index = c.tileIndex(mortonCode(n));
          if (index == c.tiles().size() || c.tileReach(index) > c.nearReach()) continue;
          MESHFUSE_RETURN_IF_ERROR(take(n, index));
        }
    for (uint32_t index : c.far())
      MESHFUSE_RETURN_IF_ERROR(take(tileOfMorton(c.tiles()[index]), index));
    return Status::ok();
  }
  // A loaded chunk and its tile (which owns every face of it: bucketScan put them there).
  struct Chunk {
    const LoadedChunk* chunk;
    uint64_t tile;
  };
  const std::vector<Chunk>& chunks() const { return chunks_; }

 private:
  std::vector<Chunk> chunks_;
};

// A loaded face: its number in its scan, and its corners as records of one loaded chunk (whose
// tile owns the face).
struct LoadedFace {
  uint32_t scan, face;
  uint32_t chunk;                  // index into the neighbourhood's chunks
  std::array<uint32_t, 3> corner;  // indices into that chunk's vertices
};

using HoodChunks = std::vector<Neighbourhood::Chunk>;

VertexRef refOf(const HoodChunks& chunks, uint32_t chunk, uint32_t i) {
  const LoadedChunk& in = *chunks[chunk].chunk;
  return VertexRef{&in.vertices[i], in.vertex_attributes.data() + i * in.attribute_stride};
}

// Sub-scans of the loaded faces (sorted by scan, then face), vertices by id.
struct SubScans {
  std::vector<ScanMesh> scans;
  std::vector<uint32_t> scan_of;
  std::vector<std::vector<VertexRef>> vertex_of;  // per sub-scan vertex
};

SubScans restrict(const TileContext& c, const std::vector<LoadedFace>& faces,
                  const HoodChunks& chunks) {
  SubScans out;
  // Per record of every chunk, its sub-scan vertex. A chunk holds one scan's records, so the
  // sub-scans' records never meet; a vertex several chunks hold has a record in each.
  std::vector<size_t> base(chunks.size() + 1, 0);
  for (size_t k = 0; k < chunks.size(); ++k)
    base[k + 1] = base[k] + chunks[k].chunk->vertices.size();
  constexpr uint32_t kSeen = kNoIndex - 1;
  std::vector<uint32_t> slot(base.back(), kNoIndex);
  // The records the faces use, once each, then sorted by vertex: ids in the sub-scan's order.
  struct Record {
    uint32_t vertex, chunk, index;
  };
  std::vector<Record> records, scratch;
  for (size_t i = 0; i < faces.size();) {
    const uint32_t s = faces[i].scan;
    size_t j = i;
    while (j < faces.size() && faces[j].scan == s) ++j;
    records.clear();
    for (size_t f = i; f < j; ++f)
      for (uint32_t v : faces[f].corner) {
        uint32_t& at = slot[base[faces[f].chunk] + v];
        if (at != kNoIndex) continue;
        at = kSeen;
        records.push_back(
            {vertexOf(chunks[faces[f].chunk].chunk->vertices[v].gid), faces[f].chunk, v});
      }
    radixSort(records, scratch, [](const Record& r) { return uint64_t{r.vertex}; });
    std::vector<VertexRef> used;
    for (size_t k = 0; k < records.size(); ++k) {
      const Record& r = records[k];
      if (k == 0 || r.vertex != records[k - 1].vertex)
        used.push_back(refOf(chunks, r.chunk, r.index));
      slot[base[r.chunk] + r.index] = static_cast<uint32_t>(used.size() - 1);
    }
    const ScanInfo& info = c.scans[s];
    ScanMesh sub;
    sub.file = info.file;
    sub.position_type = info.position_type;
    sub.sensor = info.sensor;
    sub.positions.reserve(used.size());
    for (const VertexRef& v : used) sub.positions.push_back(position(*v.rec));
    size_t offset = 0;
    for (const auto& [name, type] : info.attributes) {
      AttributeColumn col{name, type, {}};
      const size_t w = scalarSize(type);
      col.bytes.resize(used.size() * w);
      for (size_t n = 0; n < used.size(); ++n)
        std::copy_n(used[n].attributes + offset, w, col.bytes.data() + n * w);
      offset += w;
      sub.attributes.push_back(std::move(col));
    }
    sub.triangles.resize(j - i);
    for (size_t f = i; f < j; ++f)
      for (int k = 0; k < 3; ++k)
        sub.triangles[f - i][k] = slot[base[faces[f].chunk] + faces[f].corner[k]];
    out.scans.push_back(std::move(sub));
    out.scan_of.push_back(s);
    out.vertex_of.push_back(std::move(used));
    i = j;
  }
  return out;
}

class TileFuser {
 public:
  TileFuser(const TileContext& c, LoadGate* gate) : c_(c), gate_(gate) {}

  TileOutcome fuse(uint64_t morton, bool want_vertices) const {
    TileOutcome out;
    const TileCoord coord = tileOfMorton(morton);
    // The halo per side of the core (MergeBounds' side bits), each doubled when a run finds
    // that it may have needed more on that side: a merge walk leaves (or an unstitched gap
    // comes in) on one or two sides, a chain of reduce decisions leaves where its uncertain
    // faces do, and widening only those loads far less than the cube.
    std::array<double, 6> halo;
    halo.fill(c_.halo);
    std::array<int, 6> doublings{};
    for (;;) {
      Distrust why = Distrust::kNone;
      uint8_t sides = 0;
      out.hold.clear();
      // What fuseOnce does not time itself is taking the owned result (emit).
      const TilePhaseSeconds before = out.seconds;
      const auto started = std::chrono::steady_clock::now();
      out.status = fuseOnce(coord, halo, out, why, sides);
      out.seconds.emit += secondsSince(started) - (out.seconds.total() - before.total());
      ++out.runs;
      out.halo = *std::max_element(halo.begin(), halo.end());
      out.halo_sides = halo;
      if (!out.status.isOk()) return out;
      if (why == Distrust::kNone) break;
      if (sides == 0) sides = MergeBounds::kAllSides;
      for (int side = 0; side < 6; ++side) {
        if (!(sides >> side & 1) || doublings[side] < c_.tiled.max_halo_doublings) continue;
        const char* what = why == Distrust::kReduce      ? "a reduce decision depends on faces"
                           : why == Distrust::kMergeEdge ? "a merge walk runs"
                                                         : "an unstitched border gap comes from";
        out.status = Status::internal(
            "tile " + std::to_string(coord.x) + "," + std::to_string(coord.y) + "," +
            std::to_string(coord.z) + ": " + what + " farther than the halo of " +
            std::to_string(halo[side]) + " m; allow more halo doublings or give a wider --halo");
        return out;
      }
      ++(why == Distrust::kReduce      ? out.widened_by.reduce
         : why == Distrust::kMergeEdge ? out.widened_by.merge_edge
                                       : out.widened_by.blind_gap);
      for (int side = 0; side < 6; ++side)
        if (sides >> side & 1) {
          halo[side] *= 2;
          ++doublings[side];
        }
    }
    if (want_vertices) {
      const auto started = std::chrono::steady_clock::now();
      collectVertices(out);
      out.seconds.emit += secondsSince(started);
    }
    return out;
  }

 private:
  // The vertices the kept faces use (their corners as fuseOnce saw them), by id.
  void collectVertices(TileOutcome& out) const {
    // Radix sorts: first by the record's address (no memory read for a key), which leaves one
    // entry per record, then those by id (a vertex several chunks hold has several records).
    std::vector<VertexRef> scratch;
    radixSort(corners_, scratch,
              [](const VertexRef& r) { return reinterpret_cast<uintptr_t>(r.rec); });
    corners_.erase(
        std::unique(corners_.begin(), corners_.end(),
                    [](const VertexRef& a, const VertexRef& b) { return a.rec == b.rec; }),
        corners_.end());
    radixSort(corners_, scratch, [](const VertexRef& r) { return r.rec->gid; });
    corners_.erase(std::unique(corners_.begin(), corners_.end(),
                               [](const VertexRef& a, const VertexRef& b) {
                                 return a.rec->gid == b.rec->gid;
                               }),
                   corners_.end());
    out.vertices.reserve(corners_.size());
    for (const VertexRef& ref : corners_) {
      const size_t stride = attributeStride(c_.scans[scanOf(ref.rec->gid)]);
      out.vertices.push_back({ref.rec->gid, ref.rec->x, ref.rec->y, ref.rec->z, ref.rec->source,
                              std::string_view(reinterpret_cast<const char*>(ref.attributes),
                                               stride)});
    }
  }

  // Why a run's result may differ from the in-core one (kNone: it does not).
  enum class Distrust { kNone, kReduce, kMergeEdge, kBlindGap };

  // sides: the sides of the loaded region the decision in doubt leaned past (MergeBounds' side
  // bits): for kReduce those distrustedSides gives, for kMergeEdge and kBlindGap those the walk
  // or gap reached past.
  Status fuseOnce(const TileCoord& coord, const std::array<double, 6>& halo, TileOutcome& out,
                  Distrust& why, uint8_t& sides) const {
    why = Distrust::kNone;
    sides = 0;
    // Each step's time goes to out.seconds as it ends (what is not timed here is emit's).
    auto last = std::chrono::steady_clock::now();
    auto lap = [&](double& into) { into += lapSeconds(last); };
    bool trusted = false;  // reduce's decisions (set by the check runFusion calls)
    uint8_t reduce_sides = 0;  // if not: the sides to widen (distrustedSides)
    const uint64_t morton = mortonCode(coord);
    const Aabb core = c_.lattice.box(coord);
    // The halo counts from the owned faces' boxes, which reach beyond the core: on each side,
    // as far as they go on that side (a long triangle widens the region its way only).
    std::array<double, 6> reach{};
    {
      auto own = c_.load(morton);
      if (!own.isOk()) return own.status();
      for (const LoadedChunk& in : **own) {
        if (in.reach == 0) continue;  // every face within the core
        for (const auto& corners : in.corners)
          for (uint32_t i : corners) {
            const Vec3 q = position(in.vertices[i]);
            for (int a = 0; a < 3; ++a) {
              reach[a] = std::max(reach[a], core.lo[a] - q[a]);
              reach[3 + a] = std::max(reach[3 + a], q[a] - core.hi[a]);
            }
          }
      }
    }
    for (int side = 0; side < 6; ++side) reach[side] += halo[side];
    const Aabb region{core.lo - Vec3{reach[0], reach[1], reach[2]},
                      core.hi + Vec3{reach[3], reach[4], reach[5]}};
    MESHFUSE_RETURN_IF_ERROR(hood_.load(c_, coord, reach, region, out.hold));
    lap(out.seconds.load);
    // The chunks' faces whose boxes meet the region: marked first, so that the list (the
    // largest thing a tile allocates before fusing) is allocated once.
    const HoodChunks& chunks = hood_.chunks();
    auto owns = [&](const LoadedFace& f) { return chunks[f.chunk].tile == morton; };
    std::vector<uint8_t> meets;
    size_t meeting = 0;
    for (const Neighbourhood::Chunk& chunk : chunks) {
      const LoadedChunk& in = *chunk.chunk;
      for (const auto& c : in.corners) {
        Aabb box;
        for (uint32_t i : c) box.extend(position(in.vertices[i]));
        meets.push_back(box.overlaps(region));
        meeting += meets.back();
      }
    }
    std::vector<LoadedFace> faces;
    faces.reserve(meeting);
    out.owned_inputs = 0;
    corners_.clear();
    size_t next_face = 0;
    for (uint32_t k = 0; k < chunks.size(); ++k) {
      const LoadedChunk& in = *chunks[k].chunk;
      const bool owned = chunks[k].tile == morton;
      for (size_t f = 0; f < in.face.size(); ++f) {
        if (!meets[next_face++]) continue;
        faces.push_back({in.scan, in.face[f], k, in.corners[f]});
        out.owned_inputs += owned;
      }
    }
    meets = {};
    {
      std::vector<LoadedFace> scratch;  // freed at once: the fusion needs the room
      radixSort(faces, scratch,
                [](const LoadedFace& f) { return uint64_t{f.scan} << 32 | f.face; });
    }
    out.loaded = std::max<uint64_t>(out.loaded, faces.size());
    out.loaded_sum += faces.size();
    out.loaded_last = faces.size();
    // What follows grows with the faces loaded: wait for room among the runs in flight.
    lap(out.seconds.gather);
    const LoadGate::Pass admitted = gate_ ? gate_->admit(faces.size()) : LoadGate::Pass();
    lap(out.seconds.wait);
    out.faces.clear();
    out.created = 0;
    auto gidOf = [](const VertexRef& v) { return v.rec->gid; };
    auto ownedBy = [&](const std::array<std::pair<uint64_t, Vec3>, 3>& v) {
      return mortonCode(c_.lattice.tileOf(ownerPoint(v)));
    };
    SubScans sub = restrict(c_, faces, chunks);
    if (sub.scans.size() < 2) {
      // One scan only: nothing to reduce or merge; every owned face stays.
      for (size_t i = 0; i < faces.size(); ++i)
        if (owns(faces[i])) {
          const LoadedFace& f = faces[i];
          const std::array<VertexRef, 3> v = {refOf(chunks, f.chunk, f.corner[0]),
                                              refOf(chunks, f.chunk, f.corner[1]),
                                              refOf(chunks, f.chunk, f.corner[2])};
          out.faces.push_back(
              {{gidOf(v[0]), gidOf(v[1]), gidOf(v[2])}, static_cast<int32_t>(f.scan)});
          corners_.insert(corners_.end(), v.begin(), v.end());
        }
      trusted = true;
      return Status::ok();
    }
    // From here on only whether a loaded face is owned: the list goes before the fusion.
    const size_t loaded = faces.size();
    std::vector<uint8_t> loaded_owned(loaded);
    for (size_t i = 0; i < loaded; ++i) loaded_owned[i] = owns(faces[i]);
    faces = {};
    // A run's vertex v as loaded, and the tile owning a triangle of the run.
    auto vertexIn = [&](const FusionRun& r, uint32_t v) -> const VertexRef& {
      const uint32_t k = r.problem.vertex_scan[v];
      return sub.vertex_of[k][v - r.offsets[k]];
    };
    auto tileIn = [&](const FusionRun& r, const Triangle& t) {
      const auto corner = [&](uint32_t v) {
        return std::pair{vertexIn(r, v).rec->gid, r.problem.positions[v]};
      };
      return ownedBy({corner(t[0]), corner(t[1]), corner(t[2])});
    };
    // Reduce's decisions are checked between reduce and merge: a tile to be fused again with
    // more halo skips its merge. Merge is told where the loaded faces end (MergeBounds).
    std::vector<uint8_t> owned;
    MergeBounds bounds;
    std::vector<uint8_t> doubt_sides;  // per face of the run (distrustedSides)
    BoxGrid doubt_grid;
    FuseReport report;
    double check_s = 0;
    auto checkReduce = [&](const FusionRun& r, const BoxGrid& kept,
                           const MergeBounds*& merge_bounds) {
      const auto started = std::chrono::steady_clock::now();
      const FusionProblem& p = r.problem;
      auto ref = [&](uint32_t v) -> const VertexRef& { return vertexIn(r, v); };
      // Per vertex, 0 if all its faces are loaded, else the sides of the region where those
      // missing lie: a face is loaded if its box meets the region, so a vertex with faces
      // missing lies beyond the region, on the sides its position leaves it by. Every side if
      // that shows none (on the region's face, or faces the fusion's repair dropped).
      std::vector<uint8_t> vertex_missing(p.vertexCount(), 0);
      {
        std::vector<uint32_t> loaded_degree(p.vertexCount(), 0);
        for (const Triangle& t : p.faces)
          for (uint32_t v : t) ++loaded_degree[v];
        for (uint32_t v = 0; v < p.vertexCount(); ++v) {
          if (loaded_degree[v] == ref(v).rec->degree) continue;
          const uint8_t beyond = sidesLeft(region, Aabb{p.positions[v], p.positions[v]});
          vertex_missing[v] = beyond ? beyond : MergeBounds::kAllSides;
        }
      }
      owned.assign(p.faceCount(), 0);
      std::vector<uint8_t> checked(p.faceCount(), 0);
      {
        std::vector<uint8_t> near_owned(p.vertexCount(), 0);
        // The problem's faces are the loaded ones in order unless the fusion dropped or
        // reordered some (it repairs what the half-edge mesh refuses).
        const bool as_loaded = p.faceCount() == loaded && report.scans_repaired == 0;
        for (uint32_t f = 0; f < p.faceCount(); ++f) {
          owned[f] = as_loaded ? loaded_owned[f] : tileIn(r, p.faces[f]) == morton;
          if (owned[f])
            for (uint32_t v : p.faces[f]) near_owned[v] = 1;
        }
        for (uint32_t f = 0; f < p.faceCount(); ++f)
          for (uint32_t v : p.faces[f]) checked[f] |= near_owned[v];
      }
      reduce_sides = distrustedSides(r, kept, region, vertex_missing, checked, doubt_sides);
      trusted = reduce_sides == 0;
      if (trusted) {
        bounds.region = region;
        bounds.reach = mergeReach(p, c_.options);
        bounds.core = core;
        // The faces whose decisions this run cannot vouch for (those not checked above, in
        // the halo): merge must not lean on them either.
        std::vector<uint32_t> ids;
        for (uint32_t f = 0; f < p.faceCount(); ++f)
          if (doubt_sides[f]) ids.push_back(f);
        bounds.doubt = nullptr;
        if (!ids.empty()) {
          const std::vector<uint32_t> tags(ids.size(), 0);
          doubt_grid.buildWith(
              static_cast<uint32_t>(ids.size()),
              [&](uint32_t i) { return r.frames.box(p, ids[i]); }, tags,
              faceGridCell(c_.options.min_gap, r.frames), ids);
          bounds.doubt = &doubt_grid;
          bounds.doubt_sides = &doubt_sides;
        }
        merge_bounds = &bounds;
      }
      check_s = secondsSince(started);
      return trusted;
    };
    lap(out.seconds.gather);
    auto run = runFusion(sub.scans, c_.options, report, nullptr, checkReduce);
    {
      // The fusion's own parts; the rest of its time (building the problem, the per-input
      // counts) is prepare's.
      double fusion_s = 0;
      lap(fusion_s);
      out.seconds.check += check_s;
      out.seconds.reduce += report.seconds_reduce;
      out.seconds.merge += report.seconds_merge;
      out.seconds.prepare += fusion_s - check_s - report.seconds_reduce - report.seconds_merge;
    }
    if (!run.isOk()) return run.status();
    if (!trusted) {
      why = Distrust::kReduce;
      sides = reduce_sides;
      return Status::ok();
    }
    const FusionProblem& p = run->problem;
    auto ref = [&](uint32_t v) -> const VertexRef& { return vertexIn(*run, v); };
    auto gid = [&](uint32_t v) { return ref(v).rec->gid; };
    auto tileOfTriangle = [&](const Triangle& t) { return tileIn(*run, t); };
    // A created triangle that may compete with one the core owns: one on the same edge (a, b)
    // has a new edge of at most maxGap from a or b to its third corner c (a seed's two new
    // edges, a stitch's one; not counted: a stitch whose new edge is (a, b) itself, its c
    // joined to both by border edges), so its owner point (a + b + c) / 3 lies in the box of
    // (a + b + a or b) / 3 grown by maxGap / 3. (A triangle merge made in doubt, owned by a
    // neighbour, may have taken the edge of a triangle the whole job makes here.)
    const double third_gap = c_.options.max_gap / 3 * (1 + 1e-9) + 1e-12;
    auto competesInCore = [&](const Triangle& t) {
      for (int i = 0; i < 3; ++i) {
        const Vec3 &a = p.positions[t[i]], &b = p.positions[t[(i + 1) % 3]];
        Aabb owner{(a + b + a) / 3.0, (a + b + a) / 3.0};
        owner.extend((a + b + b) / 3.0);
        if (owner.inflated(third_gap).overlaps(core)) return true;
      }
      return false;
    };
    // A created triangle whose owner point lies in a tile without input faces (a tile inside
    // a gap) goes to the tile owning the first input face of its vertex of smallest id.
    auto ownedCreated = [&](const Triangle& t) {
      const uint64_t tile = tileOfTriangle(t);
      if (c_.hasTile(tile)) return tile == morton;
      uint32_t first = t[0];
      for (uint32_t v : t)
        if (gid(v) < gid(first)) first = v;
      return ref(first).rec->first_tile == morton;
    };

    // A created triangle this tile owns whose seed placement or walk came near the edge of the
    // loaded faces or leaned on a face in doubt (MergeBounds): the walk may have needed more
    // than the halo holds. One leaning on doubt may also have taken the edge of a triangle
    // the core owns (competesInCore).
    for (size_t i = 0; i < run->merge.created.size(); ++i) {
      const Triangle& t = run->merge.created[i];
      const uint8_t edge = run->merge.near_edge[i], doubt = run->merge.near_doubt[i];
      if (((edge | doubt) && ownedCreated(t)) || (doubt && competesInCore(t))) {
        why = Distrust::kMergeEdge;
        sides |= edge | doubt;
      }
    }
    // A seed this run did not place for a reason in doubt, near the core: the whole job may
    // place it, and its triangles be this tile's or share an edge with this tile's.
    if (run->merge.unplaced_doubt) {
      why = Distrust::kMergeEdge;
      sides |= run->merge.unplaced_doubt;
    }
    if (why != Distrust::kNone) return Status::ok();
    // A gap left unstitched here that runs from beyond the loaded faces into the core: a walk
    // from a seed this tile does not see may stitch it (MergeResult::blind_gap).
    if (run->merge.blind_gap) {
      why = Distrust::kBlindGap;
      sides = run->merge.blind_gap;
      return Status::ok();
    }

    for (uint32_t f = 0; f < p.faceCount(); ++f) {
      if (run->reduce.fate[f] != FaceFate::kKept || !owned[f]) continue;
      const Triangle t = run->frames.input(p, f);
      out.faces.push_back(
          {{gid(t[0]), gid(t[1]), gid(t[2])}, static_cast<int32_t>(sub.scan_of[p.face_scan[f]])});
      for (uint32_t v : t) corners_.push_back(ref(v));
    }
    for (const Triangle& t : run->merge.created) {
      if (!ownedCreated(t)) continue;
      out.faces.push_back({{gid(t[0]), gid(t[1]), gid(t[2])}, -1});
      for (uint32_t v : t) corners_.push_back(ref(v));
      ++out.created;
    }
    return Status::ok();
  }

  // No decision kept from this run (faces `checked`: owned, or sharing a vertex with an owned
  // face) may lean on what the halo cut off. A face is uncertain from the start if a face
  // within minGap of it may be missing (its box grown by minGap leaves the region) or if its
  // quality may be (a vertex within its quality rings lost faces); with uncertain quality its
  // place in the priority order is uncertain too. Then, in priority order, a face reduce kept
  // is tainted if a tainted redundant partner could rank above it (its deletion was needed); a
  // face reduce deleted is tainted if every kept redundant partner above it is tainted (one
  // certain one suffices, found in `kept`, the grid of the faces kept that merge queries). A
  // face the bow-tie repair dropped was kept by reduce and counts as kept here, but it is not
  // in `kept`, so it keeps no deleted face certain (which only errs on the side of doubt).
  // Returns 0 if every decision kept is certain, else the sides of the region to widen: those
  // that a tainting face reached past (its box grown by minGap), passed on from face to face
  // with the taint; for a face of uncertain quality, the sides beyond which lie its ring
  // vertices with faces missing (vertex_missing). Widening those sides (doubling them, one run
  // after another) ends the taint at its root, or another side shows up. doubt gets, per face,
  // the sides its own decision is uncertain from (0: certain), for merge (MergeBounds::doubt).
  uint8_t distrustedSides(const FusionRun& run, const BoxGrid& kept, const Aabb& region,
                          const std::vector<uint8_t>& vertex_missing,
                          const std::vector<uint8_t>& checked, std::vector<uint8_t>& doubt) const {
    const FusionOptions& options = c_.options;
    const FusionProblem& p = run.problem;
    const FaceFrames& frames = run.frames;
    const std::vector<uint32_t>& order = run.reduce.order;
    const std::vector<FaceFate>& fate = run.reduce.fate;
    const uint32_t n = p.faceCount();
    // quality_sides[f]: the sides where faces lie that f's quality needs and the run lacks
    // (those of vertex_missing within quality_rings - 1 rings of f); 0: its quality is certain.
    std::vector<uint8_t> quality_sides(n, 0);
    if (options.quality_rings > 0) {
      for (uint32_t f = 0; f < n; ++f)
        for (uint32_t v : p.faces[f]) quality_sides[f] |= vertex_missing[v];
      std::vector<uint8_t> vertex_sides(p.vertexCount());
      for (int k = 1; k < options.quality_rings; ++k) {
        std::fill(vertex_sides.begin(), vertex_sides.end(), 0);
        for (uint32_t f = 0; f < n; ++f)
          for (uint32_t v : p.faces[f]) vertex_sides[v] |= quality_sides[f];
        for (uint32_t f = 0; f < n; ++f)
          for (uint32_t v : p.faces[f]) quality_sides[f] |= vertex_sides[v];
      }
    }
    std::vector<uint32_t> rank(n, kNoIndex);
    for (uint32_t i = 0; i < order.size(); ++i) rank[order[i]] = i;
    // A checked face that is no candidate has no other scan's face within reach of its box;
    // certain only if none can be missing.
    uint8_t sides = 0;
    doubt.assign(n, 0);
    for (uint32_t f = 0; f < n; ++f)
      if (rank[f] == kNoIndex) {
        doubt[f] = sidesLeft(region, frames.box(p, f).inflated(options.min_gap));
        if (checked[f]) sides |= doubt[f];
      }
    if (sides) return sides;
    // tainted[f]: the sides f's taint came from (0: certain).
    std::vector<uint8_t> tainted(n, 0), uncertain_rank(n, 0);
    const double cell = faceGridCell(options.min_gap, frames);
    // The faces tainted from the start (near the region's edge, or of uncertain quality) are
    // built into the grid in one go (quantised entries, scanned four at a time); those tainted
    // on the way are inserted (float boxes in per-cell blocks, slower to scan). (Loops that
    // need no particular order go by face index: in priority order every face's frame and
    // corners would be a cache miss.)
    BoxGrid taint_grid;
    std::vector<uint32_t> initial, initial_tags;
    Aabb bounds;  // of the candidates
    for (uint32_t f = 0; f < n; ++f) {
      if (rank[f] == kNoIndex) continue;
      const Aabb box = frames.box(p, f);
      bounds.extend(box);
      uncertain_rank[f] = quality_sides[f] != 0;
      const uint8_t left = sidesLeft(region, box.inflated(options.min_gap)) | quality_sides[f];
      if (left) {
        tainted[f] = left;
        initial.push_back(f);
        initial_tags.push_back(p.face_scan[f]);
      }
    }
    if (initial.empty()) {
      taint_grid.reset(bounds.inflated(options.min_gap), cell);
    } else {
      taint_grid.buildWith(
          static_cast<uint32_t>(initial.size()),
          [&](uint32_t i) { return frames.box(p, initial[i]); }, initial_tags, cell, initial);
    }
    // Where the tainted faces are: most queries meet none, and skip the grid.
    CellMask tainted_cells;
    tainted_cells.reset(bounds.inflated(options.min_gap), cell);
    for (uint32_t f : initial) tainted_cells.mark(frames.box(p, f));
    auto taint = [&](uint32_t f, uint8_t from) {
      tainted[f] = from;
      const Aabb box = frames.box(p, f);
      taint_grid.insert(f, box, p.face_scan[f]);
      tainted_cells.mark(box);
    };
    const RedundancyTest test(p, frames, options);
    // Redundant, with the pair in priority order as reduce tests it.
    auto redundant = [&](uint32_t a, uint32_t b) {
      return rank[a] < rank[b] ? test.redundant(a, b) : test.redundant(b, a);
    };
    for (uint32_t rf = 0; rf < order.size(); ++rf) {
      frames.prefetchAhead(p, order, rf);  // priority order: as in reduce
      const uint32_t f = order[rf];
      if (tainted[f]) continue;
      const bool is_kept = fate[f] != FaceFate::kRedundant;
      const Aabb query = frames.box(p, f).inflated(options.min_gap);
      const uint32_t scan = p.face_scan[f];
      // The sides of the tainted partner found (one suffices: once its taint is gone, f is
      // certain or another partner's sides show).
      uint8_t from = 0;
      bool t =
          tainted_cells.any(query) && taint_grid.anyOverlapping(query, scan, [&](BoxGrid::Hit h) {
            const uint32_t g = h.id;
            const bool taints =
                is_kept ? (rank[g] < rf || uncertain_rank[g]) && redundant(f, g)
                        : rank[g] < rf && fate[g] != FaceFate::kRedundant && redundant(f, g);
            if (taints) from = tainted[g];
            return taints;
          });
      if (t && !is_kept) {
        // A tainted kept partner above f: f is still certain if a certain one is too. (A face
        // of `kept` that is no candidate has no rank, so it is never above f.)
        t = !kept.anyOverlapping(query, scan, [&](BoxGrid::Hit h) {
          const uint32_t g = h.id;
          return rank[g] < rf && !tainted[g] && redundant(f, g);
        });
      }
      assert(!t || from != 0);
      if (t) taint(f, from);
    }
    for (uint32_t f : order) {
      if (checked[f]) sides |= tainted[f];
      doubt[f] = tainted[f];
    }
    return sides;
  }

  const TileContext& c_;
  LoadGate* const gate_;
  mutable Neighbourhood hood_;
  mutable std::vector<VertexRef> corners_;  // corners of the faces kept, with repeats
};

}  // namespace

void addTileRuns(TiledReport& report, uint64_t morton, const TileOutcome& o) {
  report.max_loaded = std::max(report.max_loaded, o.loaded);
  report.loaded += o.loaded_sum;
  report.loaded_discarded += o.loaded_sum - o.loaded_last;
  report.widened_by += o.widened_by;
  report.seconds += o.seconds;
  report.noteLargest(
      {tileOfMorton(morton), o.runs, o.halo, o.loaded, o.owned_inputs, o.widened_by, o.halo_sides});
}

LoadGate::Pass::~Pass() {
  if (gate_) gate_->release(triangles_);
}

LoadGate::Pass LoadGate::admit(uint64_t triangles) {
  std::unique_lock<std::mutex> lock(mutex_);
  const uint64_t ticket = next_ticket_++;
  auto fits = [&] {
    return ticket == serving_ && (running_ == 0 || budget_ == 0 || in_use_ + triangles <= budget_);
  };
  if (!fits()) {
    ++waits_;
    turn_.wait(lock, fits);
  }
  ++serving_;
  in_use_ += triangles;
  ++running_;
  peak_ = std::max(peak_, in_use_);
  lock.unlock();
  turn_.notify_all();  // the next in line may fit too
  return Pass(this, triangles);
}

void LoadGate::release(uint64_t triangles) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    in_use_ -= triangles;
    --running_;
  }
  turn_.notify_all();
}

uint64_t LoadGate::peak() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return peak_;
}

uint64_t LoadGate::waits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return waits_;
}

TileOutcome fuseTile(const TileContext& context, uint64_t morton, bool want_vertices,
                     LoadGate* gate) {
  return TileFuser(context, gate).fuse(morton, want_vertices);
}

Status runTiles(const TileContext& context, const std::vector<uint64_t>& todo, int threads,
                bool want_vertices, const std::function<bool(uint64_t, TileOutcome&)>& done,
                TiledReport* report) {
  LoadGate gate(threads > 1 ? context.tiled.loaded_in_flight : 0);
  Status failure;
  std::atomic<bool> stop{false};
  size_t next = 0;
  struct Item {
    uint64_t morton = 0;
    TileOutcome outcome;
  };
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_pipeline(
        static_cast<size_t>(2 * threads),
        tbb::make_filter<void, uint64_t>(tbb::filter_mode::serial_in_order,
                                         [&](tbb::flow_control& fc) -> uint64_t {
                                           if (stop || next == todo.size()) {
                                             fc.stop();
                                             return 0;
                                           }
                                           return todo[next++];
                                         }) &
            tbb::make_filter<uint64_t, std::shared_ptr<Item>>(
                tbb::filter_mode::parallel,
                [&](uint64_t m) {
                  auto item = std::make_shared<Item>();
                  item->morton = m;
                  if (!stop) item->outcome = fuseTile(context, m, want_vertices, &gate);
                  return item;
                }) &
            tbb::make_filter<std::shared_ptr<Item>, void>(
                tbb::filter_mode::serial_out_of_order, [&](const std::shared_ptr<Item>& item) {
                  if (stop) return;
                  if (!item->outcome.status.isOk()) {
                    failure = item->outcome.status;
                    stop = true;
                    return;
                  }
                  if (!done(item->morton, item->outcome)) stop = true;
                }));
  });
  if (report) {
    report->loaded_in_flight = std::max(report->loaded_in_flight, gate.peak());
    report->waited += gate.waits();
  }
  return failure;
}

}  // namespace meshfuse::engine
