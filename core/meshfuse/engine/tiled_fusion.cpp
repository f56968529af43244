#include "meshfuse/engine/tiled_fusion.h"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <map>
#include <memory>

#include "meshfuse/engine/tile_fuser.h"
#include "meshfuse/fusion/fuse_scans.h"

namespace meshfuse {

double haloWidth(const FusionOptions& o, double typical_edge) {
  // Decisions for faces near the core must be certain; faces whose neighbourhood the halo's
  // edge cuts are not (see decisionsTrusted); in between, room for the partners and quality
  // rings of typical faces and a few steps of a chain of redundant partners.
  const double step = o.min_gap + 2 * typical_edge;
  const double rings = 2.0 * std::max(o.quality_rings, 0) * typical_edge;
  return std::max(o.min_gap + o.max_gap + 2 * typical_edge, rings + 5 * step);
}

Status checkTiledOptions(const FusionOptions& options, const TiledOptions& tiled) {
  if (!(options.min_gap >= 0) || !(options.max_gap > 0))
    return Status::invalid("--min-gap must be >= 0 and --max-gap > 0");
  if (!(tiled.tile_size >= 0) || !(tiled.halo >= 0) || tiled.threads < 1 ||
      tiled.target_triangles < 1)
    return Status::invalid("--tile-size and --halo must be >= 0 and --threads >= 1");
  return Status::ok();
}

Result<std::vector<FusedFace>> fuseTiled(std::vector<ScanMesh>& scans, const FusionOptions& options,
                                         const TiledOptions& tiled, TiledReport& report,
                                         const TileProgress& progress) {
  if (scans.size() < 2) return Status::invalid("need at least two scans");
  MESHFUSE_RETURN_IF_ERROR(checkTiledOptions(options, tiled));
  // The inputs as fuseScans sees them.
  engine::TileContext c;
  for (ScanMesh& s : scans) {
    const uint64_t dropped = engine::repairForFusion(s, options.max_input_edge);
    if (s.triangles.empty()) return noTrianglesLeft(s.file, dropped);
    report.repaired_dropped.push_back(dropped);
    c.scans.push_back(engine::scanInfo(s, dropped));
  }
  const engine::Tiling tiling = engine::chooseTiling(scans, options, tiled);
  const double halo = tiling.halo;
  report.tile_size = tiling.size;
  report.halo = halo;
  report.tile_origin = tiling.origin;
  c.lattice = TileLattice(tiling.size, tiling.origin);
  c.options = options;
  c.tiled = tiled;
  c.halo = halo;

  std::map<uint64_t, std::vector<engine::LoadedChunk>> inputs;
  for (uint32_t s = 0; s < scans.size(); ++s)
    MESHFUSE_RETURN_IF_ERROR(
        engine::bucketScan(scans[s], s, c.lattice, [&](uint64_t m, TileInput&& in) {
          auto chunk = engine::prepareChunk(std::move(in));
          if (!chunk.isOk()) return chunk.status();
          inputs[m].push_back(std::move(*chunk));
          return Status::ok();
        }));
  {
    std::vector<uint64_t> tiles;
    std::vector<double> reach;
    for (const auto& [m, chunks] : inputs) {
      tiles.push_back(m);
      reach.push_back(0);
      for (const engine::LoadedChunk& in : chunks) reach.back() = std::max(reach.back(), in.reach);
    }
    c.setTiles(std::move(tiles), std::move(reach));
    report.max_reach = c.maxReach();
  }
  c.load = [&](uint64_t m) -> Result<engine::TileChunks> {
    // A view of the map's entry (the map outlives every tile run).
    return engine::TileChunks(engine::TileChunks(), &inputs.at(m));
  };
  report.tiles = c.tiles().size();

  std::map<uint64_t, std::vector<FusedFace>> kept;
  TiledProgress state;
  state.phase = "tiles";
  state.total = c.tiles().size();
  state.halo = halo;
  state.max_reach = report.max_reach;
  if (progress && !progress(state)) return Status::cancelled("cancelled");
  bool cancelled = false;
  MESHFUSE_RETURN_IF_ERROR(engine::runTiles(
      c, c.tiles(), tiled.threads, false,
      [&](uint64_t m, engine::TileOutcome& o) {
        report.tile_runs += o.runs;
        report.widened += o.runs > 1;
        engine::addTileRuns(report, m, o);
        report.created += o.created;
        ++state.done;
        state.triangles_in += o.owned_inputs;
        state.triangles_out += o.faces.size();
        kept[m] = std::move(o.faces);
        if (progress && !progress(state)) cancelled = true;
        return !cancelled;
      },
      &report));
  if (cancelled) return Status::cancelled("cancelled");
  std::vector<FusedFace> out;
  for (auto& [m, faces] : kept) out.insert(out.end(), faces.begin(), faces.end());
  return out;
}

void TiledReport::noteLargest(const TileRunSummary& t) {
  auto before = [](const TileRunSummary& a, const TileRunSummary& b) {
    if (a.loaded != b.loaded) return a.loaded > b.loaded;
    return mortonCode(a.tile) < mortonCode(b.tile);
  };
  largest.insert(std::upper_bound(largest.begin(), largest.end(), t, before), t);
  if (largest.size() > kLargestTiles) largest.pop_back();
}

ParallelFor tbbParallelFor(int threads) {
  if (threads <= 1) return {};
  auto arena = std::make_shared<tbb::task_arena>(threads);
  return [arena](size_t pieces, const std::function<void(size_t)>& piece) {
    arena->execute([&] { tbb::parallel_for(size_t{0}, pieces, [&](size_t k) { piece(k); }); });
  };
}

}  // namespace meshfuse
