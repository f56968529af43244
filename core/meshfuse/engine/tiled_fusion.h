// The tiled engine (DESIGN "Data flow", "Tiling rules"): triangles are bucketed into cubic
// tiles by centroid; each tile is fused on its core plus a halo of neighbouring triangles, and
// keeps only the triangles it owns (input or created, by centroid). Tiles run in parallel.
//
// Reduce decisions are exactly those of the in-core fusion. A tile checks that none of the
// decisions it keeps (for the faces it owns and their vertex neighbours) could lean on a face
// whose own neighbourhood the halo cut off: such faces are "tainted", and taint passes along
// the decisions that depend on them (see decisionsTrusted in the .cpp). If a kept decision is
// tainted, the tile is fused again with twice the halo.
//
// Merge runs on core + halo too. A tile also refuses its merge, and is fused again with twice
// the halo, if a triangle it owns was made by a seed placement or walk that came near the edge
// of the loaded faces (within merge's reach of it: MergeBounds in fusion/merge_borders.h), i.e.
// a walk that may have needed more than the halo. Not checked: a walk the tile does not see at
// all reaching into it from outside, and clash tests between one walk's triangles and
// another's (README, "Tiles").
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "meshfuse/common/parallel_for.h"
#include "meshfuse/common/status.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/fusion/fusion_problem.h"
#include "meshfuse/mesh/scan_mesh.h"
#include "meshfuse/tiling/tiling.h"

namespace meshfuse {

struct TiledOptions {
  double tile_size = 0;  // metres; 0: about target_triangles input triangles per tile
  uint64_t target_triangles = 1000000;
  double halo = 0;  // metres; 0: haloWidth()
  // Where the tile lattice is anchored; unset: chosen from the data (engine::chooseTiling), so
  // that few triangles lie within a halo of a tile's side.
  std::optional<Vec3> origin;
  int threads = 1;
  int max_halo_doublings = 6;
  // Out of core with threads > 1: the next input file is loaded while one is bucketed if this
  // one has at most this many triangles (the next is taken to be about as large). A file takes
  // some 140 bytes a triangle while it is ingested: with two 10 M-triangle files at once the
  // 100 M hall's ingest went from 1.4 to 2.2 GB. 0: never.
  uint64_t load_ahead_triangles = uint64_t{4} << 20;
  // Out of core: after a file is ingested or a tile fused, if the process's resident set is
  // above this many bytes, the allocator gives its free pages back (common/allocator.h). Below
  // the 2 GiB that a run is to stay under, with room for a tile's working set. 0: never.
  uint64_t release_memory_above = uint64_t{3} << 29;  // 1.5 GiB
  // Out of core: a PTX input file of at least this many bytes is triangulated band by band
  // from a spill file in the store (StoredInputs::ptx), not loaded whole.
  uint64_t stream_ptx_bytes = uint64_t{256} << 20;
  // Out of core: a mesh input file (a PLY with faces) of at least this many bytes is spilled
  // and bucketed window by window (StoredInputs::mesh), not loaded whole: 12 bytes a vertex
  // instead of some 80 bytes a triangle.
  uint64_t stream_mesh_bytes = uint64_t{256} << 20;
  // With threads > 1: the tiles fusing at once hold at most this many loaded triangles (core +
  // halo) between them; a tile over it runs by itself (engine::LoadGate). A tile's working set
  // grows with what it loads, some 270 bytes a triangle, and tiles near a scanner load up to
  // 15x the mean (the 80 M hall: 2.3 M), so with many threads several of them at once would
  // set a run's peak. The default, about 1.6 GB of working sets, lets two of the densest tiles
  // seen run together. 0: no bound.
  uint64_t loaded_in_flight = 6000000;
};

// Why tiles were fused again with a wider halo: one count per extra run.
struct WideningCounts {
  uint64_t reduce = 0;      // a decision of reduce kept may lean on faces the halo cut off
  uint64_t merge_edge = 0;  // a created triangle kept came of a seed or walk near the edge
  uint64_t blind_gap = 0;   // a gap into the core, from beyond the loaded faces, unstitched
  uint64_t total() const { return reduce + merge_edge + blind_gap; }
  WideningCounts& operator+=(const WideningCounts& o) {
    reduce += o.reduce;
    merge_edge += o.merge_edge;
    blind_gap += o.blind_gap;
    return *this;
  }
};

// One tile's runs, for the report of the tiles that loaded the most: where memory peaks and
// why (a tile widened far, for a walk or a chain it had to see, loads the most).
struct TileRunSummary {
  TileCoord tile;
  uint32_t runs = 0;
  double halo = 0;            // its last run's widest side (halos widen per side)
  uint64_t loaded = 0;        // most triangles one of its runs loaded
  uint64_t owned_inputs = 0;  // input triangles it owns
  WideningCounts widened_by;
  // Its last run's halo per side: -x, -y, -z, +x, +y, +z (MergeBounds' side bits), each the
  // halo doubled once per run that found it needed more there.
  std::array<double, 6> halo_sides{};
};

// Thread-seconds of the tile runs by step, summed over every run (those a widening dropped
// too) and every worker: reading and decoding tile inputs (`load`: the tile cache's misses,
// and the owned faces' reach), picking the faces a run loads and building its scans
// (`gather`), waiting for room among the runs in flight (`wait`, TiledOptions::
// loaded_in_flight), fusion's `prepare` (the half-edge checks, frames and grid), `reduce`
// (the qualities with it), the certainty check of reduce's decisions (`check`), `merge`, and
// taking the owned result with its vertices (`emit`). `store`: writing tile results (out of
// core; one thread at a time).
struct TilePhaseSeconds {
  double load = 0, gather = 0, wait = 0, prepare = 0, reduce = 0, check = 0, merge = 0, emit = 0,
         store = 0;
  TilePhaseSeconds& operator+=(const TilePhaseSeconds& o) {
    load += o.load;
    gather += o.gather;
    wait += o.wait;
    prepare += o.prepare;
    reduce += o.reduce;
    check += o.check;
    merge += o.merge;
    emit += o.emit;
    store += o.store;
    return *this;
  }
  double total() const {
    return load + gather + wait + prepare + reduce + check + merge + emit + store;
  }
};

struct TiledReport {
  double tile_size = 0, halo = 0;
  // How far the farthest-reaching tile's input faces reach beyond its cube (metres; less than
  // the longest input edge). Far above the halo, tiles around such faces load far
  // (FusionOptions::max_input_edge drops long faces).
  double max_reach = 0;
  // fuseTiled: per input, the faces dropped before fusing (as FuseReport's repaired_dropped).
  std::vector<uint64_t> repaired_dropped;
  Vec3 tile_origin;
  uint64_t tiles = 0;       // tiles holding triangles
  uint64_t tile_runs = 0;   // fusions run (a widened tile runs again)
  uint64_t widened = 0;     // tiles fused again with a wider halo
  WideningCounts widened_by;  // the extra runs by reason (out of core: of the tiles fused here)
  uint64_t max_loaded = 0;  // most triangles one tile run loaded (core + halo)
  uint64_t loaded = 0;      // triangles loaded, summed over all tile runs (this call's)
  // Of those, by runs whose result was dropped (a widened tile's runs before its last).
  uint64_t loaded_discarded = 0;
  uint64_t created = 0;     // created triangles kept
  // The most loaded triangles of tile runs fusing at once (on one thread: max_loaded), and how
  // many runs waited for others to finish first (TiledOptions::loaded_in_flight).
  uint64_t loaded_in_flight = 0;
  uint64_t waited = 0;
  TilePhaseSeconds seconds;  // of this call's tile runs
  // The kLargestTiles tiles whose runs loaded the most, most first (ties: Morton order); out
  // of core: of the tiles fused here.
  static constexpr size_t kLargestTiles = 5;
  std::vector<TileRunSummary> largest;
  void noteLargest(const TileRunSummary& t);
};

// The default halo, from the typical (median) edge: room for minGap + maxGap, the partners and
// quality rings of typical faces and a few steps of a chain of redundant partners. A tile
// loads every face whose box meets its core grown by the halo (long faces from farther away
// too), and widens the halo where that was not enough.
double haloWidth(const FusionOptions& options, double typical_edge);

// Progress of a tiled run, for a progress bar or a service's job state.
struct TiledProgress {
  const char* phase = "";  // "ingest" (done/total: inputs), "tiles", "write" (done/total: tiles)
  uint64_t done = 0, total = 0;
  uint64_t resumed = 0;        // tiles: found done in the store, not fused again
  uint64_t triangles_in = 0;   // input triangles the tiles done so far own
  uint64_t triangles_out = 0;  // triangles they keep or create
  uint64_t bytes = 0;          // ingest: input bytes stored; write: output bytes written
  // tiles (from its first call, made before any tile runs): the halo, and how far the
  // farthest-reaching tile's faces reach beyond its cube (TiledReport::max_reach).
  double halo = 0, max_reach = 0;
};
// Called from one thread at a time; return false to cancel the run (it stops at the next tile
// and fails with kCancelled; a stored run keeps what it finished).
using TileProgress = std::function<bool(const TiledProgress&)>;

// Refuses bad fusion or tiling options (one message naming the option).
Status checkTiledOptions(const FusionOptions& options, const TiledOptions& tiled);

// Fuses in tiles, in memory. The scans are repaired first as fuseScans repairs them (zero-area
// and non-manifold faces dropped), so the two see the same inputs; face and vertex ids in the
// result are those of the repaired scans, as fuseScans gives them.
Result<std::vector<FusedFace>> fuseTiled(std::vector<ScanMesh>& scans, const FusionOptions& options,
                                         const TiledOptions& tiled, TiledReport& report,
                                         const TileProgress& progress = {});

// Pieces of work run on `threads` TBB threads, in an arena of their own (empty for one thread).
ParallelFor tbbParallelFor(int threads);

}  // namespace meshfuse
