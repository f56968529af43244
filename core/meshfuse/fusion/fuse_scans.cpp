#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/common/huge_pages.h"
#include "meshfuse/common/seconds.h"

#include <algorithm>
#include <chrono>

#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/merge_borders.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/geometry/triangle_geometry.h"
#include "meshfuse/mesh/halfedge_mesh.h"
#include "meshfuse/mesh/star_check.h"

namespace meshfuse {

namespace {

// Adds faces in the given order (vertices below vertex_count); the mask of accepted ones.
std::vector<uint8_t> acceptManifold(uint32_t vertex_count, const std::vector<Triangle>& faces,
                                    const std::vector<uint32_t>& order) {
  HalfedgeMesh mesh(vertex_count);
  mesh.reserveFaces(order.size());
  std::vector<uint8_t> ok(faces.size(), 0);
  for (uint32_t f : order) {
    const Triangle& t = faces[f];
    ok[f] = mesh.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2])).face.valid();
  }
  return ok;
}

}  // namespace

uint64_t dropZeroAreaFaces(ScanMesh& scan) {
  const auto& P = scan.positions;
  size_t kept = 0;
  for (const Triangle& t : scan.triangles)
    if (!zeroArea(P[t[0]], P[t[1]], P[t[2]])) scan.triangles[kept++] = t;
  const uint64_t dropped = scan.triangles.size() - kept;
  scan.triangles.resize(kept);
  return dropped;
}

uint64_t dropLongInputFaces(ScanMesh& scan, double max_edge) {
  if (scan.grid_manifold || !(max_edge > 0)) return 0;
  const auto& P = scan.positions;
  size_t kept = 0;
  for (const Triangle& t : scan.triangles)
    if (!edgeLongerThan(P[t[0]], P[t[1]], P[t[2]], max_edge)) scan.triangles[kept++] = t;
  const uint64_t dropped = scan.triangles.size() - kept;
  scan.triangles.resize(kept);
  return dropped;
}

uint64_t repairScan(ScanMesh& scan, double max_input_edge) {
  const uint64_t long_faces = dropLongInputFaces(scan, max_input_edge);
  return long_faces +
         (scan.grid_manifold ? dropZeroAreaFaces(scan) : repairInputMesh(scan).dropped);
}

Status noTrianglesLeft(const std::string& file, uint64_t dropped) {
  if (dropped == 0) return Status::invalid(file + ": no triangles");
  return Status::invalid(file + ": no triangles left: all " + std::to_string(dropped) +
                         " dropped before fusing (zero area, not manifold, or an edge longer "
                         "than the input edge cap)");
}

ContestedFaces acceptContested(const std::vector<Triangle>& contested,
                               const std::function<Vec3(uint32_t)>& position) {
  // The faces' own vertices, numbered 0.. in the order of their ids.
  std::vector<uint32_t> ids;
  ids.reserve(contested.size() * 3);
  for (const Triangle& t : contested) ids.insert(ids.end(), t.begin(), t.end());
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  auto local = [&](uint32_t v) {
    return static_cast<uint32_t>(std::lower_bound(ids.begin(), ids.end(), v) - ids.begin());
  };
  std::vector<Triangle> faces(contested.size());
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) faces[f][k] = local(contested[f][k]);
  const auto n = static_cast<uint32_t>(ids.size());
  std::vector<uint32_t> order(faces.size());
  for (uint32_t f = 0; f < order.size(); ++f) order[f] = f;
  ContestedFaces out;
  std::vector<uint8_t> ok = acceptManifold(n, faces, order);
  if (std::find(ok.begin(), ok.end(), 0) == ok.end()) return out;  // all, in file order
  // Refused in file order: the canonical order decides (the corners' positions, each face
  // from its lexicographically least corner), so which faces go does not depend on the file.
  out.reordered = true;
  std::vector<Vec3> P(n);
  for (uint32_t v = 0; v < n; ++v) P[v] = position(ids[v]);
  std::vector<Triangle> canon(faces.size());
  for (uint32_t f = 0; f < canon.size(); ++f) canon[f] = canonicalRotation(faces[f], P);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    for (int i = 0; i < 3; ++i) {
      if (lexLess(P[canon[a][i]], P[canon[b][i]])) return true;
      if (lexLess(P[canon[b][i]], P[canon[a][i]])) return false;
    }
    return a < b;
  });
  ok = acceptManifold(n, faces, order);
  for (uint32_t f : order)
    if (ok[f]) out.taken.push_back(contested[f]);
  return out;
}

InputRepair repairInputMesh(ScanMesh& scan) {
  // Zero-area faces go first; duplicates and non-manifold faces are refused by a half-edge
  // mesh below, built of the faces at a vertex whose star fails only (see checkStars; a
  // half-edge mesh of all the faces would take ten times the memory of the check).
  InputRepair result;
  result.dropped = dropZeroAreaFaces(scan);
  const StarVerdicts stars = checkStars(scan.vertexCount(), scan.triangles);
  result.border_edges = stars.border_halfedges;
  if (stars.failed_count == 0) return result;
  std::vector<Triangle> contested;
  for (const Triangle& t : scan.triangles)
    if (stars.atFailed(t)) contested.push_back(t);
  const ContestedFaces taken =
      acceptContested(contested, [&](uint32_t v) { return scan.positions[v]; });
  if (!taken.reordered) return result;
  size_t kept = 0;
  for (const Triangle& t : scan.triangles)
    if (!stars.atFailed(t)) scan.triangles[kept++] = t;
  scan.triangles.resize(kept);
  scan.triangles.insert(scan.triangles.end(), taken.taken.begin(), taken.taken.end());
  result.dropped += contested.size() - taken.taken.size();
  result.border_edges = checkStars(scan.vertexCount(), scan.triangles).border_halfedges;
  return result;
}

ScanChecks checkScans(const std::vector<ScanMesh>& scans, const FusionProblem& problem,
                      const FaceFrames& frames, const FusionOptions& options, HalfedgeMesh* whole) {
  ScanChecks out;
  const bool rings = options.quality_rings > 0;
  // The ring-averaged qualities of `faces` (problem faces first_face.. in order, with the
  // vertex ids of `mesh`).
  auto ringQualities = [&](const HalfedgeMesh& mesh, const std::vector<Triangle>& faces,
                           uint32_t first_face) {
    std::vector<int64_t> q(faces.size());
    for (uint32_t f = 0; f < faces.size(); ++f)
      q[f] = std::llround(rawFaceQuality(problem, frames, first_face + f, options.quality) *
                          kQualityScale);
    return ringAveraged(mesh, faces, std::move(q), options.quality_rings);
  };
  if (whole) {
    // All scans in one mesh (face ids = face indices), kept for reduce.
    whole->reset(problem.vertexCount());
    whole->reserveFaces(problem.faceCount());
    std::vector<uint8_t> refusing(scans.size(), 0);
    for (uint32_t f = 0; f < problem.faceCount(); ++f) {
      const Triangle& t = problem.faces[f];
      if (!whole->addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2])).face.valid())
        refusing[problem.face_scan[f]] = 1;
    }
    for (uint32_t s = 0; s < scans.size(); ++s)
      if (refusing[s]) out.refusing.push_back(s);
    if (!out.refusing.empty()) return out;
    out.border_halfedges = whole->borderHalfedgeCount();
    if (rings) {
      const auto t = std::chrono::steady_clock::now();
      out.ring_quality = ringQualities(*whole, problem.faces, 0);
      out.seconds_quality = secondsSince(t);
    }
    return out;
  }
  if (rings) reserveHuge(out.ring_quality, problem.faceCount());
  HalfedgeMesh mesh;
  uint32_t first_face = 0;  // the scan's first problem face
  for (size_t s = 0; s < scans.size(); ++s) {
    const std::vector<Triangle>& faces = scans[s].triangles;
    mesh.reset(scans[s].vertexCount());
    mesh.reserveFaces(faces.size());
    bool refused = false;
    for (const Triangle& t : faces)
      refused |= !mesh.addFace(VertexId(t[0]), VertexId(t[1]), VertexId(t[2])).face.valid();
    if (refused) {
      out.refusing.push_back(static_cast<uint32_t>(s));
    } else {
      out.border_halfedges += mesh.borderHalfedgeCount();
      if (rings) {
        const auto t = std::chrono::steady_clock::now();
        const std::vector<int64_t> q = ringQualities(mesh, faces, first_face);
        out.ring_quality.insert(out.ring_quality.end(), q.begin(), q.end());
        out.seconds_quality += secondsSince(t);
      }
    }
    first_face += static_cast<uint32_t>(faces.size());
  }
  if (!out.refusing.empty()) out.ring_quality.clear();
  return out;
}

void buildKeptFaceGrid(BoxGrid& grid, const FusionProblem& problem, const FaceFrames& frames,
                       const std::vector<FaceFate>& fate, double cell) {
  std::vector<uint32_t> kept_ids, kept_scans;
  for (uint32_t f = 0; f < problem.faceCount(); ++f)
    if (fate[f] == FaceFate::kKept) {
      kept_ids.push_back(f);
      kept_scans.push_back(problem.face_scan[f]);
    }
  grid.buildWith(
      static_cast<uint32_t>(kept_ids.size()),
      [&](uint32_t i) { return frames.box(problem, kept_ids[i]); }, kept_scans, cell, kept_ids);
}

FusionProblem buildProblem(const std::vector<ScanMesh>& scans, std::vector<uint32_t>& offsets) {
  FusionProblem p;
  offsets.assign(scans.size() + 1, 0);
  size_t nv = 0, nf = 0;
  bool any_intensity = false;
  for (size_t s = 0; s < scans.size(); ++s) {
    offsets[s] = static_cast<uint32_t>(nv);
    nv += scans[s].vertexCount();
    nf += scans[s].triangles.size();
    any_intensity |= scans[s].attribute("intensity") != nullptr;
  }
  offsets[scans.size()] = static_cast<uint32_t>(nv);
  reserveHuge(p.positions, nv);
  reserveHuge(p.vertex_scan, nv);
  reserveHuge(p.faces, nf);
  reserveHuge(p.face_scan, nf);
  if (any_intensity) reserveHuge(p.vertex_intensity, nv);
  for (size_t s = 0; s < scans.size(); ++s) {
    const ScanMesh& scan = scans[s];
    p.sensors.push_back(scan.sensor);
    p.positions.insert(p.positions.end(), scan.positions.begin(), scan.positions.end());
    p.vertex_scan.insert(p.vertex_scan.end(), scan.vertexCount(), static_cast<uint32_t>(s));
    if (any_intensity) {
      const AttributeColumn* col = scan.attribute("intensity");
      for (uint32_t v = 0; v < scan.vertexCount(); ++v)
        p.vertex_intensity.push_back(col ? static_cast<float>(col->value(v)) : -1.0f);
    }
    for (const Triangle& t : scan.triangles) {
      p.faces.push_back({t[0] + offsets[s], t[1] + offsets[s], t[2] + offsets[s]});
      p.face_scan.push_back(static_cast<uint32_t>(s));
    }
  }
  return p;
}

Result<std::vector<FusedFace>> fuseScans(std::vector<ScanMesh>& scans, const FusionOptions& options,
                                         FuseReport& report, ProgressSink* progress) {
  auto run = runFusion(scans, options, report, progress);
  if (!run.isOk()) return run.status();
  return run->fused();
}

Result<FusionRun> runFusion(std::vector<ScanMesh>& scans, const FusionOptions& options,
                            FuseReport& report, ProgressSink* progress,
                            const BeforeMerge& before_merge) {
  if (scans.empty()) return Status::invalid("no inputs");
  if (!(options.min_gap >= 0) || !(options.max_gap > 0))
    return Status::invalid("--min-gap must be >= 0 and --max-gap > 0");
  uint64_t total_vertices = 0;
  for (const auto& s : scans) total_vertices += s.vertexCount();
  if (total_vertices >= kNoIndex)
    return Status::invalid("more than 4 billion vertices: too many for one in-core fusion");

  auto t0 = std::chrono::steady_clock::now();
  report.inputs.resize(scans.size());
  for (size_t s = 0; s < scans.size(); ++s) {
    report.inputs[s].file = scans[s].file;
    report.inputs[s].repaired_dropped = dropLongInputFaces(scans[s], options.max_input_edge) +
                                        dropZeroAreaFaces(scans[s]) +
                                        scans[s].dropped_degenerate_faces;
  }
  FusionRun run;
  std::vector<uint32_t>& offsets = run.offsets;
  FusionProblem& problem = run.problem;
  FaceFrames& frames = run.frames;
  // The inputs' half-edge meshes check them (checkScans: one mesh of all faces, kept for
  // reduce, up to kWholeMeshFaces; above, each scan's in turn). A scan with faces they refuse
  // is repaired on its own (see repairInputMesh) and everything is built again.
  HalfedgeMesh mesh;
  double frames_s = 0;
  auto prepare = [&] {
    problem = buildProblem(scans, offsets);
    const auto t = std::chrono::steady_clock::now();
    frames.build(problem);
    frames_s += secondsSince(t);
    return checkScans(scans, problem, frames, options,
                      problem.faceCount() <= kWholeMeshFaces ? &mesh : nullptr);
  };
  ScanChecks checks = prepare();
  if (!checks.refusing.empty()) {
    for (uint32_t s : checks.refusing)
      report.inputs[s].repaired_dropped += repairInputMesh(scans[s]).dropped;
    report.scans_repaired = static_cast<uint32_t>(checks.refusing.size());
    checks = prepare();
    if (!checks.refusing.empty())
      return Status::internal("repaired input refused by the half-edge mesh");
  }
  for (size_t s = 0; s < scans.size(); ++s) {
    report.inputs[s].vertices = scans[s].vertexCount();
    report.inputs[s].triangles = scans[s].triangles.size();
    if (scans[s].triangles.empty())
      return noTrianglesLeft(scans[s].file, report.inputs[s].repaired_dropped);
  }
  report.border_edges_input = checks.border_halfedges;
  report.seconds_frames = frames_s;
  // The qualities are reduce's work (they are computed here for the scans' own meshes): their
  // time counts to reduce, not to prepare.
  const double quality_s = checks.seconds_quality;
  report.seconds_mesh = secondsSince(t0) - frames_s - quality_s;
  const auto t1 = std::chrono::steady_clock::now();
  BoxGrid grid;
  const double cell = faceGridCell(options.min_gap, frames);
  grid.buildWith(
      problem.faceCount(), [&](uint32_t f) { return frames.box(problem, f); }, problem.face_scan,
      cell);
  report.seconds_index = secondsSince(t1);
  report.seconds_prepare = secondsSince(t0) - quality_s;

  if (progress) progress->beginPhase("reduce", 0);
  t0 = std::chrono::steady_clock::now();
  run.reduce = reduceOverlap(problem, frames, grid, checks.ring_quality, mesh, options);
  checks = {};
  const ReduceResult& red = run.reduce;
  report.seconds_reduce = secondsSince(t0) + quality_s;
  if (progress) progress->endPhase();
  report.candidate_faces = red.candidate_faces;
  report.redundant_pairs_tested = red.redundant_pairs_tested;
  report.seconds_candidates = red.seconds_candidates;
  report.seconds_quality = quality_s + red.seconds_quality;
  report.seconds_sort = red.seconds_sort;
  report.seconds_decide = red.seconds_decide;
  report.seconds_repair = red.seconds_repair;

  // Merge's grid is built before before_merge, which may query it too (its time is merge's).
  t0 = std::chrono::steady_clock::now();
  buildKeptFaceGrid(grid, problem, frames, red.fate, cell);
  report.seconds_merge = secondsSince(t0);
  const MergeBounds* bounds = nullptr;
  if (before_merge && !before_merge(run, grid, bounds)) return run;
  if (progress) progress->beginPhase("merge", 0);
  t0 = std::chrono::steady_clock::now();
  run.merge = mergeBorders(problem, frames, grid, mesh, red.fate, options, bounds);
  const MergeResult& mer = run.merge;
  report.seconds_merge += secondsSince(t0);
  if (progress) progress->endPhase();
  report.border_vertices = mer.border_vertices;
  report.seed_pairs = mer.seed_pairs;
  report.seeds = mer.seeds;
  report.stitched = mer.stitched;
  report.removed_bow_tie = mer.removed_bow_tie;
  report.border_edges_before = mer.border_edges_before;
  report.border_edges_after = mer.border_edges_after;
  report.merge_candidates_tested = mer.candidates_tested;

  for (uint32_t f = 0; f < problem.faceCount(); ++f) {
    InputReport& in = report.inputs[problem.face_scan[f]];
    switch (red.fate[f]) {
      case FaceFate::kKept:
        ++in.kept;
        break;
      case FaceFate::kRedundant:
        ++in.deleted;
        break;
      case FaceFate::kBowTie:
        ++in.dropped_bow_tie;
        break;
    }
  }
  return run;
}

std::vector<FusedFace> FusionRun::fused() const {
  // Reserved exactly: a fused mesh is about a third of its inputs, and a smaller buffer fits
  // in memory that the run has freed (memory first touched costs, see common/huge_pages.h).
  size_t kept = 0;
  for (const FaceFate fate : reduce.fate) kept += fate == FaceFate::kKept;
  std::vector<FusedFace> out;
  reserveHuge(out, kept + merge.created.size());
  auto gid = [&](uint32_t v) {
    const uint32_t s = problem.vertex_scan[v];
    return globalVertexId(s, v - offsets[s]);
  };
  for (uint32_t f = 0; f < problem.faceCount(); ++f) {
    if (reduce.fate[f] != FaceFate::kKept) continue;
    const Triangle t = frames.input(problem, f);
    out.push_back({{gid(t[0]), gid(t[1]), gid(t[2])}, static_cast<int32_t>(problem.face_scan[f])});
  }
  for (const Triangle& t : merge.created) out.push_back({{gid(t[0]), gid(t[1]), gid(t[2])}, -1});
  return out;
}

}  // namespace meshfuse
