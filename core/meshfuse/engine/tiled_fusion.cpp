#include "meshfuse/engine/tiled_fusion.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/geometry/box_grid.h"

namespace meshfuse {

double haloWidth(const FusionOptions& o, double typical_edge) {
  // Decisions for faces near the core must be certain; faces whose neighbourhood the halo's
  // edge cuts are not (see decisionsTrusted); in between, room for the partners and quality
  // rings of typical faces and a few steps of a chain of redundant partners.
  const double step = o.min_gap + 2 * typical_edge;
  const double rings = 2.0 * std::max(o.quality_rings, 0) * typical_edge;
  return std::max(o.min_gap + o.max_gap + 2 * typical_edge, rings + 5 * step);
}

namespace {

struct FaceRef {
  uint32_t scan, face;
};

// The point that decides a triangle's tile: its centroid, summed in the order of the vertices'
// global ids, so every tile computes the same bits for the same triangle.
Vec3 ownerPoint(std::array<std::pair<uint64_t, Vec3>, 3> v) {
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return (v[0].second + v[1].second + v[2].second) / 3.0;
}
Vec3 ownerPoint(const ScanMesh& s, uint32_t scan, const Triangle& t) {
  return ownerPoint({std::pair{globalVertexId(scan, t[0]), s.positions[t[0]]},
                     std::pair{globalVertexId(scan, t[1]), s.positions[t[1]]},
                     std::pair{globalVertexId(scan, t[2]), s.positions[t[2]]}});
}
Aabb faceBox(const ScanMesh& s, const Triangle& t) {
  Aabb b;
  for (uint32_t v : t) b.extend(s.positions[v]);
  return b;
}
bool contains(const Aabb& outer, const Aabb& inner) {
  return outer.lo.x <= inner.lo.x && outer.lo.y <= inner.lo.y && outer.lo.z <= inner.lo.z &&
         inner.hi.x <= outer.hi.x && inner.hi.y <= outer.hi.y && inner.hi.z <= outer.hi.z;
}

// The scans restricted to `faces` (sorted by scan, then face), each keeping the referenced
// vertices in their original order; `vertex_of[k][v]` is sub-scan k's vertex v in its scan,
// `scan_of[k]` the scan.
struct SubScans {
  std::vector<ScanMesh> scans;
  std::vector<uint32_t> scan_of;
  std::vector<std::vector<uint32_t>> vertex_of;
};

SubScans restrict(const std::vector<ScanMesh>& scans, const std::vector<FaceRef>& faces) {
  SubScans out;
  std::vector<uint32_t> local;  // original vertex -> sub-scan vertex, for the current scan
  for (size_t i = 0; i < faces.size();) {
    const uint32_t s = faces[i].scan;
    size_t j = i;
    while (j < faces.size() && faces[j].scan == s) ++j;
    const ScanMesh& src = scans[s];
    std::vector<uint32_t> used;
    for (size_t k = i; k < j; ++k)
      for (uint32_t v : src.triangles[faces[k].face]) used.push_back(v);
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    local.assign(src.vertexCount(), kNoIndex);
    for (uint32_t n = 0; n < used.size(); ++n) local[used[n]] = n;

    ScanMesh sub;
    sub.file = src.file;
    sub.position_type = src.position_type;
    sub.sensor = src.sensor;
    sub.positions.reserve(used.size());
    for (uint32_t v : used) sub.positions.push_back(src.positions[v]);
    for (const AttributeColumn& a : src.attributes) {
      AttributeColumn c{a.name, a.type, {}};
      const size_t w = scalarSize(a.type);
      c.bytes.resize(used.size() * w);
      for (size_t n = 0; n < used.size(); ++n)
        std::copy_n(a.at(used[n]), w, c.bytes.data() + n * w);
      sub.attributes.push_back(std::move(c));
    }
    for (size_t k = i; k < j; ++k) {
      const Triangle& t = src.triangles[faces[k].face];
      sub.triangles.push_back({local[t[0]], local[t[1]], local[t[2]]});
    }
    out.scans.push_back(std::move(sub));
    out.scan_of.push_back(s);
    out.vertex_of.push_back(std::move(used));
    i = j;
  }
  return out;
}

struct TileJob {
  TileCoord coord;
  std::vector<FaceRef> owned;  // input faces whose owner point the tile holds
  double reach = 0;            // how far the owned faces' boxes reach beyond the tile
};

struct TileOutcome {
  Status status;
  std::vector<FusedFace> faces;
  uint64_t runs = 0, loaded = 0, created = 0;
  bool widened = false;
};

// What a tile needs of the whole input beyond the faces themselves.
struct InputIndex {
  const std::vector<ScanMesh>* scans = nullptr;
  std::vector<std::vector<uint32_t>> degree;      // per scan vertex: faces using it
  std::vector<std::vector<uint32_t>> first_face;  // per scan vertex: the first face using it
  std::map<uint64_t, size_t> by_code;             // Morton code -> job
  std::vector<TileJob> jobs;                      // in Morton order
  double max_reach = 0;
};

class TileFuser {
 public:
  TileFuser(const InputIndex& in, const TileLattice& lattice, const FusionOptions& options,
            const TiledOptions& tiled, double halo)
      : in_(in), lattice_(lattice), options_(options), tiled_(tiled), halo_(halo) {}

  TileOutcome fuse(const TileJob& job) const {
    TileOutcome out;
    double halo = halo_;
    for (int attempt = 0;; ++attempt) {
      bool trusted = false;
      out.status = fuseOnce(job, halo, out, trusted);
      ++out.runs;
      if (!out.status.isOk() || trusted) return out;
      if (attempt >= tiled_.max_halo_doublings) {
        out.status = Status::internal(
            "tile " + std::to_string(job.coord.x) + "," + std::to_string(job.coord.y) + "," +
            std::to_string(job.coord.z) + ": a reduce decision depends on faces farther than " +
            std::to_string(halo) + " m; allow more halo doublings or give a wider --halo");
        return out;
      }
      out.widened = true;
      halo *= 2;
    }
  }

 private:
  Status fuseOnce(const TileJob& job, double halo, TileOutcome& out, bool& trusted) const {
    const std::vector<ScanMesh>& scans = *in_.scans;
    const Aabb core = lattice_.box(job.coord);
    const Aabb region = core.inflated(halo);
    // Every face whose box meets the region: tiles whose faces could reach it.
    const auto reach = static_cast<int32_t>(std::ceil((halo + in_.max_reach) / lattice_.size()));
    std::vector<FaceRef> faces;
    for (int32_t dx = -reach; dx <= reach; ++dx)
      for (int32_t dy = -reach; dy <= reach; ++dy)
        for (int32_t dz = -reach; dz <= reach; ++dz) {
          const TileCoord n{job.coord.x + dx, job.coord.y + dy, job.coord.z + dz};
          const auto it = in_.by_code.find(mortonCode(n));
          if (it == in_.by_code.end()) continue;
          const TileJob& other = in_.jobs[it->second];
          if (!lattice_.box(n).inflated(other.reach).overlaps(region)) continue;
          for (const FaceRef& r : other.owned)
            if (faceBox(scans[r.scan], scans[r.scan].triangles[r.face]).overlaps(region))
              faces.push_back(r);
        }
    std::sort(faces.begin(), faces.end(), [](const FaceRef& a, const FaceRef& b) {
      return a.scan != b.scan ? a.scan < b.scan : a.face < b.face;
    });
    out.loaded = std::max<uint64_t>(out.loaded, faces.size());
    out.faces.clear();
    out.created = 0;
    SubScans sub = restrict(scans, faces);
    if (sub.scans.size() < 2) {
      // One scan only: nothing to reduce or merge; every owned face stays.
      for (const FaceRef& r : job.owned) {
        const Triangle& t = scans[r.scan].triangles[r.face];
        out.faces.push_back({{globalVertexId(r.scan, t[0]), globalVertexId(r.scan, t[1]),
                              globalVertexId(r.scan, t[2])},
                             static_cast<int32_t>(r.scan)});
      }
      trusted = true;
      return Status::ok();
    }
    FuseReport report;
    auto run = runFusion(sub.scans, options_, report);
    if (!run.isOk()) return run.status();
    const FusionProblem& p = run->problem;
    auto gid = [&](uint32_t v) {
      const uint32_t k = p.vertex_scan[v];
      return globalVertexId(sub.scan_of[k], sub.vertex_of[k][v - run->offsets[k]]);
    };
    auto owned = [&](const Triangle& t) {
      return lattice_.tileOf(ownerPoint({std::pair{gid(t[0]), p.positions[t[0]]},
                                         std::pair{gid(t[1]), p.positions[t[1]]},
                                         std::pair{gid(t[2]), p.positions[t[2]]}})) == job.coord;
    };
    // A created triangle whose owner point lies in a tile without input faces (a tile inside
    // a gap) goes to the tile owning the first input face of its vertex of smallest id.
    auto ownedCreated = [&](const Triangle& t) {
      const TileCoord tile = lattice_.tileOf(ownerPoint({std::pair{gid(t[0]), p.positions[t[0]]},
                                                         std::pair{gid(t[1]), p.positions[t[1]]},
                                                         std::pair{gid(t[2]), p.positions[t[2]]}}));
      if (in_.by_code.count(mortonCode(tile))) return tile == job.coord;
      const uint64_t first = std::min({gid(t[0]), gid(t[1]), gid(t[2])});
      const uint32_t s = scanOf(first);
      const Triangle& f = scans[s].triangles[in_.first_face[s][vertexOf(first)]];
      return lattice_.tileOf(ownerPoint(scans[s], s, f)) == job.coord;
    };
    // Vertices all of whose faces are loaded.
    std::vector<uint8_t> vertex_complete(p.vertexCount(), 0);
    {
      std::vector<uint32_t> loaded_degree(p.vertexCount(), 0);
      for (const Triangle& t : p.faces)
        for (uint32_t v : t) ++loaded_degree[v];
      for (uint32_t v = 0; v < p.vertexCount(); ++v) {
        const uint32_t k = p.vertex_scan[v];
        const uint32_t full = in_.degree[sub.scan_of[k]][sub.vertex_of[k][v - run->offsets[k]]];
        vertex_complete[v] = loaded_degree[v] == full;
      }
    }
    std::vector<uint8_t> checked(p.faceCount(), 0);
    {
      std::vector<uint8_t> near_owned(p.vertexCount(), 0);
      for (uint32_t f = 0; f < p.faceCount(); ++f)
        if (owned(p.faces[f]))
          for (uint32_t v : p.faces[f]) near_owned[v] = 1;
      for (uint32_t f = 0; f < p.faceCount(); ++f)
        for (uint32_t v : p.faces[f]) checked[f] |= near_owned[v];
    }
    trusted = decisionsTrusted(*run, region, vertex_complete, checked);
    if (!trusted) return Status::ok();

    for (uint32_t f = 0; f < p.faceCount(); ++f) {
      if (run->reduce.fate[f] != FaceFate::kKept) continue;
      const Triangle& t = p.faces[f];
      if (!owned(t)) continue;
      out.faces.push_back(
          {{gid(t[0]), gid(t[1]), gid(t[2])}, static_cast<int32_t>(sub.scan_of[p.face_scan[f]])});
    }
    for (const Triangle& t : run->merge.created) {
      if (!ownedCreated(t)) continue;
      out.faces.push_back({{gid(t[0]), gid(t[1]), gid(t[2])}, -1});
      ++out.created;
    }
    return Status::ok();
  }

  // See tiled_fusion.h: no decision kept from this run (faces `checked`: owned, or sharing a
  // vertex with an owned face) may lean on what the halo cut off. A face is uncertain from
  // the start if a face within minGap of it may be missing (its box grown by minGap leaves the
  // region) or if its quality may be (a vertex within its quality rings lost faces); with
  // uncertain quality its place in the priority order is uncertain too. Then, in priority
  // order, a face reduce kept is tainted if a tainted redundant partner could rank above it
  // (its deletion was needed); a face reduce deleted is tainted if every kept redundant
  // partner above it is tainted (one certain one suffices). A face the bow-tie repair dropped
  // was kept by reduce and counts as kept here.
  bool decisionsTrusted(const FusionRun& run, const Aabb& region,
                        const std::vector<uint8_t>& vertex_complete,
                        const std::vector<uint8_t>& checked) const {
    const FusionProblem& p = run.problem;
    const FaceFrames& frames = run.frames;
    const std::vector<uint32_t>& order = run.reduce.order;
    const std::vector<FaceFate>& fate = run.reduce.fate;
    const uint32_t n = p.faceCount();
    // quality_ok[f]: every vertex within quality_rings - 1 rings of f is complete.
    std::vector<uint8_t> quality_ok(n, 1);
    if (options_.quality_rings > 0) {
      for (uint32_t f = 0; f < n; ++f)
        for (uint32_t v : p.faces[f]) quality_ok[f] &= vertex_complete[v];
      std::vector<uint8_t> vertex_ok(p.vertexCount());
      for (int k = 1; k < options_.quality_rings; ++k) {
        std::fill(vertex_ok.begin(), vertex_ok.end(), 1);
        for (uint32_t f = 0; f < n; ++f)
          for (uint32_t v : p.faces[f]) vertex_ok[v] &= quality_ok[f];
        for (uint32_t f = 0; f < n; ++f)
          for (uint32_t v : p.faces[f]) quality_ok[f] &= vertex_ok[v];
      }
    }
    std::vector<uint32_t> rank(n, kNoIndex);
    for (uint32_t i = 0; i < order.size(); ++i) rank[order[i]] = i;
    // A checked face that is no candidate has no other scan's face within reach of its box;
    // certain only if none can be missing.
    for (uint32_t f = 0; f < n; ++f)
      if (checked[f] && rank[f] == kNoIndex &&
          !contains(region, frames.box(p, f).inflated(options_.min_gap)))
        return false;
    std::vector<uint8_t> tainted(n, 0), uncertain_rank(n, 0);
    const double cell = faceGridCell(options_.min_gap, frames);
    Aabb bounds;
    for (uint32_t f : order) bounds.extend(frames.box(p, f));
    BoxGrid taint_grid;
    taint_grid.reset(bounds.inflated(options_.min_gap), cell);
    auto taint = [&](uint32_t f) {
      tainted[f] = 1;
      taint_grid.insert(f, frames.box(p, f), p.face_scan[f]);
    };
    for (uint32_t f : order) {
      uncertain_rank[f] = !quality_ok[f];
      if (!quality_ok[f] || !contains(region, frames.box(p, f).inflated(options_.min_gap)))
        taint(f);
    }
    const RedundancyTest test(p, frames, options_);
    // Redundant, with the pair in priority order as reduce tests it.
    auto redundant = [&](uint32_t a, uint32_t b) {
      return rank[a] < rank[b] ? test.redundant(a, b) : test.redundant(b, a);
    };
    BoxGrid all;  // every candidate face, built when first needed
    bool all_built = false;
    for (uint32_t rf = 0; rf < order.size(); ++rf) {
      const uint32_t f = order[rf];
      if (tainted[f]) continue;
      const bool kept = fate[f] != FaceFate::kRedundant;
      const Aabb query = frames.box(p, f).inflated(options_.min_gap);
      bool t = false;
      taint_grid.forEachOverlapping(query, [&](BoxGrid::Hit h) {
        const uint32_t g = h.id;
        if (t || h.tag == p.face_scan[f]) return;
        if (kept) {
          t = (rank[g] < rf || uncertain_rank[g]) && redundant(f, g);
        } else {
          t = rank[g] < rf && fate[g] != FaceFate::kRedundant && redundant(f, g);
        }
      });
      if (t && !kept) {
        // A tainted kept partner above f: f is still certain if a certain one is too.
        if (!all_built) {
          std::vector<uint32_t> tags(order.size());
          for (uint32_t i = 0; i < order.size(); ++i) tags[i] = p.face_scan[order[i]];
          all.buildWith(
              static_cast<uint32_t>(order.size()),
              [&](uint32_t i) { return frames.box(p, order[i]); }, tags, cell, order);
          all_built = true;
        }
        all.forEachOverlapping(query, [&](BoxGrid::Hit h) {
          const uint32_t g = h.id;
          if (!t || h.tag == p.face_scan[f]) return;
          if (rank[g] < rf && !tainted[g] && fate[g] != FaceFate::kRedundant && redundant(f, g))
            t = false;
        });
      }
      if (t) taint(f);
    }
    for (uint32_t f : order)
      if (tainted[f] && checked[f]) return false;
    return true;
  }

  const InputIndex& in_;
  const TileLattice& lattice_;
  const FusionOptions& options_;
  const TiledOptions& tiled_;
  double halo_;
};

}  // namespace

Result<std::vector<FusedFace>> fuseTiled(std::vector<ScanMesh>& scans, const FusionOptions& options,
                                         const TiledOptions& tiled, TiledReport& report,
                                         const TileProgress& progress) {
  if (scans.size() < 2) return Status::invalid("need at least two scans");
  if (!(options.min_gap >= 0) || !(options.max_gap > 0))
    return Status::invalid("--min-gap must be >= 0 and --max-gap > 0");
  if (!(tiled.tile_size >= 0) || !(tiled.halo >= 0) || tiled.threads < 1)
    return Status::invalid("--tile-size and --halo must be >= 0 and --threads >= 1");
  // The inputs as fuseScans sees them.
  InputIndex in;
  in.scans = &scans;
  double area = 0;
  uint64_t triangles = 0;
  std::vector<double> edges;  // a sample, for the typical edge
  for (ScanMesh& s : scans) {
    dropZeroAreaFaces(s);
    repairInputMesh(s);
    if (s.triangles.empty()) return Status::invalid(s.file + ": no triangles");
    std::vector<uint32_t>& degree = in.degree.emplace_back(s.vertexCount(), 0);
    std::vector<uint32_t>& first = in.first_face.emplace_back(s.vertexCount(), kNoIndex);
    const size_t stride = std::max<size_t>(1, s.triangles.size() / 4096);
    for (size_t f = 0; f < s.triangles.size(); ++f) {
      const Triangle& t = s.triangles[f];
      for (uint32_t v : t) {
        ++degree[v];
        first[v] = std::min(first[v], static_cast<uint32_t>(f));
      }
      const Vec3 &a = s.positions[t[0]], &b = s.positions[t[1]], &c = s.positions[t[2]];
      area += 0.5 * norm(cross(b - a, c - a));
      if (f % stride == 0) edges.push_back(distance(a, b));
    }
    triangles += s.triangles.size();
  }
  std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
  const double typical_edge = edges[edges.size() / 2];
  const double halo = tiled.halo > 0 ? tiled.halo : haloWidth(options, typical_edge);
  double size = tiled.tile_size;
  if (size <= 0) {
    // A flat surface of the mean triangle area: about target_triangles per tile.
    size = std::sqrt(static_cast<double>(tiled.target_triangles) * area /
                     static_cast<double>(triangles));
    size = std::max(size, halo);
  }
  report.tile_size = size;
  report.halo = halo;
  const TileLattice lattice(size);

  for (uint32_t s = 0; s < scans.size(); ++s)
    for (uint32_t f = 0; f < scans[s].triangles.size(); ++f) {
      const Triangle& t = scans[s].triangles[f];
      const Vec3 c = ownerPoint(scans[s], s, t);
      if (!lattice.inRange(c))
        return Status::invalid(scans[s].file + ": coordinates beyond " +
                               std::to_string(size * kTileCoordLimit) +
                               " m from the origin for tiles of " + std::to_string(size) + " m");
      const TileCoord tc = lattice.tileOf(c);
      auto [it, added] = in.by_code.try_emplace(mortonCode(tc), in.jobs.size());
      if (added) in.jobs.push_back({tc, {}, 0});
      TileJob& job = in.jobs[it->second];
      job.owned.push_back({s, f});
      const Aabb tile = lattice.box(tc), b = faceBox(scans[s], t);
      for (int a = 0; a < 3; ++a)
        job.reach = std::max({job.reach, tile.lo[a] - b.lo[a], b.hi[a] - tile.hi[a]});
    }
  // Tiles in Morton order.
  {
    std::vector<TileJob> sorted;
    sorted.reserve(in.jobs.size());
    for (auto& [code, index] : in.by_code) {
      sorted.push_back(std::move(in.jobs[index]));
      index = sorted.size() - 1;
      in.max_reach = std::max(in.max_reach, sorted.back().reach);
    }
    in.jobs.swap(sorted);
  }
  report.tiles = in.jobs.size();

  const TileFuser fuser(in, lattice, options, tiled, halo);
  std::vector<TileOutcome> outcomes(in.jobs.size());
  std::atomic<uint64_t> done{0};
  std::mutex progress_mutex;
  tbb::task_arena arena(tiled.threads);
  arena.execute([&] {
    tbb::parallel_for(size_t{0}, in.jobs.size(), [&](size_t i) {
      outcomes[i] = fuser.fuse(in.jobs[i]);
      const uint64_t k = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(k, in.jobs.size());
      }
    });
  });
  std::vector<FusedFace> out;
  for (TileOutcome& o : outcomes) {
    if (!o.status.isOk()) return o.status;
    report.tile_runs += o.runs;
    report.widened += o.widened;
    report.max_loaded = std::max(report.max_loaded, o.loaded);
    report.created += o.created;
    out.insert(out.end(), o.faces.begin(), o.faces.end());
  }
  return out;
}

}  // namespace meshfuse
