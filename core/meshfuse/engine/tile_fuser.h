// What the in-memory and the stored tiled engines share (DESIGN "Tiling rules"): the scan
// table, bucketing a scan's triangles into tile inputs, and fusing one tile from the inputs of
// the tiles around it. The two engines differ only in where tile inputs live (a map in memory,
// or the RocksDB tile store) and where results go.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "meshfuse/common/parallel_for.h"
#include "meshfuse/common/status.h"
#include "meshfuse/engine/tiled_fusion.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/mesh/scan_mesh.h"
#include "meshfuse/scan/range_grid_triangulation.h"
#include "meshfuse/store/tile_store.h"
#include "meshfuse/tiling/tiling.h"

namespace meshfuse::engine {

// One (repaired) input scan without its data: what a tile needs to rebuild a piece of it, and
// what the output header (the ScanColumns part) and the report need.
struct ScanInfo : ScanColumns {
  uint32_t vertices = 0;
  uint64_t triangles = 0;         // after input repair
  uint64_t repaired_dropped = 0;  // faces input repair dropped
  Sensor sensor;
};
ScanInfo scanInfo(const ScanMesh& repaired, uint64_t repaired_dropped);

// The scan table as JSON (doubles round-trip exactly).
std::string encodeScanTable(const std::vector<ScanInfo>& scans);
Result<std::vector<ScanInfo>> decodeScanTable(std::string_view text);

// Drops what fuseScans drops before fusing (repairScan); returns how many faces went, with
// those dropped at read as degenerate (the count the report gives).
uint64_t repairForFusion(ScanMesh& scan, double max_input_edge = 0);

// Tile size, halo and lattice origin for these scans (a sample of the job, each of whose
// triangles stands for `weight` of the job's): TiledOptions' values, or the defaults: the halo
// from the median edge (haloWidth), the tile size the largest halo x 2^k for which a typical
// triangle's tile holds at most about target_triangles (on the lattice at the origin), and the
// origin, per axis one of k x size / 16 (k = 0..15), the one with the fewest sampled centroids
// within a halo of a tile's side (ties: the smallest k). A tile loads the triangles within a
// halo of its core, so a triangle that near a side is loaded by the tile next to it too; a
// building's floor, walls and ceiling at round coordinates (a floor at z = 0) lie on the sides
// of tiles anchored at the origin and would all be loaded twice.
struct Tiling {
  double size = 0, halo = 0;
  Vec3 origin;
};
Tiling chooseTiling(const std::vector<ScanMesh>& scans, const FusionOptions& options,
                    const TiledOptions& tiled, double weight = 1);

// Buckets a repaired scan's triangles by owner tile: one TileInput per tile (several for a tile
// with more than max_chunk_faces), emitted in Morton order, faces in scan order, vertices by
// id. Fails on a triangle beyond the lattice's coordinate limit. `parallel` makes the inputs
// in pieces, maybe in parallel; they are emitted in the same order, on the calling thread.
Status bucketScan(const ScanMesh& scan, uint32_t scan_id, const TileLattice& lattice,
                  const std::function<Status(uint64_t morton, TileInput&& input)>& emit,
                  uint32_t max_chunk_faces = 1u << 20, const ParallelFor& parallel = {});

// The same for a piece of a scan triangulated band by band (triangulateRangeGridStream): its
// faces under their numbers in the scan, its vertices with the degrees and first faces the
// whole scan gives them; a piece's chunks are numbered piece x 2^16 + k. Bucketing every piece
// of a scan gives the tiles the faces and vertex records bucketScan gives them for the whole.
Status bucketPiece(const ScanPiece& piece, uint32_t scan_id, const TileLattice& lattice,
                   const std::function<Status(uint64_t morton, TileInput&& input)>& emit,
                   uint32_t max_chunk_faces = 1u << 20, const ParallelFor& parallel = {});

// A tile input made ready for fusing, as small as it goes (a cache holds many): the input's
// scan, reach and vertices, and instead of its face records each face's number in its scan
// and its corners as indices into `vertices`.
struct LoadedChunk {
  uint32_t scan = 0;
  double reach = 0;  // TileInput::reach
  std::vector<TileVertexRecord> vertices;
  std::vector<uint8_t> vertex_attributes;  // attribute_stride bytes per vertex
  uint32_t attribute_stride = 0;
  std::vector<uint32_t> face;
  std::vector<std::array<uint32_t, 3>> corners;
  size_t bytes() const;  // about what it holds in memory
};
// Fails on a face of another scan than the chunk's, or whose corner the chunk does not hold.
Result<LoadedChunk> prepareChunk(TileInput&& input);
// A tile's inputs (all chunks), shared so a cache can hand the same ones to several workers.
using TileChunks = std::shared_ptr<const std::vector<LoadedChunk>>;
using TileLoader = std::function<Result<TileChunks>(uint64_t morton)>;

struct TileContext {
  TileLattice lattice{1};
  FusionOptions options;
  TiledOptions tiled;
  double halo = 0;
  std::vector<ScanInfo> scans;  // by scan id
  TileLoader load;
  // Sets the tiles holding inputs (Morton codes, ascending) and how far each one's faces reach
  // beyond its cube (the largest reach of its inputs; one per tile), which decides the tiles a
  // run loads without loading the others: a triangle metres long raises its own tile's reach
  // only. Call once `lattice` is set.
  void setTiles(std::vector<uint64_t> morton, std::vector<double> reach);
  const std::vector<uint64_t>& tiles() const { return tiles_; }
  bool hasTile(uint64_t morton) const;
  // The tile's index in tiles(), or tiles().size() if it holds no inputs.
  size_t tileIndex(uint64_t morton) const;
  double tileReach(size_t index) const { return reach_[index]; }
  double maxReach() const { return max_reach_; }  // the largest tileReach (0 without tiles)
  // Tiles reaching at most nearReach() are found by searching the lattice around a run's
  // region; the few reaching farther (far(), indices ascending, at most 1024) are checked one
  // by one.
  double nearReach() const { return near_reach_; }
  const std::vector<uint32_t>& far() const { return far_; }

 private:
  std::vector<uint64_t> tiles_;
  std::vector<double> reach_;
  double near_reach_ = 0, max_reach_ = 0;
  std::vector<uint32_t> far_;
};

struct TileOutcome {
  Status status;
  std::vector<FusedFace> faces;       // owned, kept and created
  std::vector<StoredVertex> vertices;  // the vertices `faces` use, by gid (views into `hold`)
  std::vector<TileChunks> hold;
  uint32_t runs = 0;
  double halo = 0;  // the last run's widest side
  std::array<double, 6> halo_sides{};  // the last run's halo per side (MergeBounds' side bits)
  uint64_t loaded = 0, loaded_sum = 0, created = 0, owned_inputs = 0;
  uint64_t loaded_last = 0;   // by the last run (the one whose result is kept)
  WideningCounts widened_by;  // why each run after the first was needed
  TilePhaseSeconds seconds;   // of all its runs (store: 0, the caller writes)
};

// Admits tile runs to fusion (the part of a run whose memory grows with what it loaded) while
// the triangles loaded by the runs admitted stay within a budget; a run that alone exceeds it
// is admitted when no other is. First come, first served, so a large run is not passed over
// for ever. With budget 0 every run is admitted at once.
class LoadGate {
 public:
  explicit LoadGate(uint64_t budget) : budget_(budget) {}
  LoadGate(const LoadGate&) = delete;
  LoadGate& operator=(const LoadGate&) = delete;
  // Held by an admitted run; leaving its scope lets the next ones in.
  class Pass {
   public:
    Pass() = default;
    Pass(Pass&& o) noexcept : gate_(std::exchange(o.gate_, nullptr)), triangles_(o.triangles_) {}
    Pass& operator=(Pass&&) = delete;
    ~Pass();

   private:
    friend class LoadGate;
    Pass(LoadGate* gate, uint64_t triangles) : gate_(gate), triangles_(triangles) {}
    LoadGate* gate_ = nullptr;
    uint64_t triangles_ = 0;
  };
  // Blocks until a run that loaded `triangles` may go on.
  Pass admit(uint64_t triangles);
  // The most triangles admitted runs held at once, and how many runs had to wait.
  uint64_t peak() const;
  uint64_t waits() const;

 private:
  void release(uint64_t triangles);
  const uint64_t budget_;
  mutable std::mutex mutex_;
  std::condition_variable turn_;
  uint64_t in_use_ = 0, running_ = 0, peak_ = 0, waits_ = 0;
  uint64_t next_ticket_ = 0, serving_ = 0;
};

// What a fused tile adds to the report, in memory or out of core: its loads, the reasons for its
// extra runs, and its place among the tiles that loaded the most (TiledReport::largest).
void addTileRuns(TiledReport& report, uint64_t morton, const TileOutcome& o);

// Fuses one tile: loads the inputs of the tiles around it, fuses core + halo, checks that the
// decisions it keeps are those of the in-core fusion (widening the halo if not) and keeps what
// it owns. want_vertices: fill TileOutcome::vertices.
// gate: admits the run's fusion once loaded (none: at once).
TileOutcome fuseTile(const TileContext& context, uint64_t morton, bool want_vertices,
                     LoadGate* gate = nullptr);

// Runs fuseTile over `todo` (Morton codes) on `threads` workers with at most 2 x threads tiles
// in flight, in order of the list, their fusions admitted by a LoadGate of
// context.tiled.loaded_in_flight triangles; `done` is called once per tile, from one thread at a
// time, in completion order; a false return (or a failed outcome) stops issuing tiles.
// report (if given) gets the gate's peak and waits.
Status runTiles(const TileContext& context, const std::vector<uint64_t>& todo, int threads,
                bool want_vertices, const std::function<bool(uint64_t, TileOutcome&)>& done,
                TiledReport* report = nullptr);

}  // namespace meshfuse::engine
