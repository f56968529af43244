// meshfuse-bench: timings behind the README's performance tables.
//
//   meshfuse-bench [--data DIR] [--repeat N]
//
// For the paper's split bunny (noisy and not) and the 10 registered range scans it reports,
// as the median of N runs on one core: the paper's measure (reduce + merge, without building
// the spatial index, as in its Table III), the index build, and the whole in-core fusion; and
// it compares the uniform box grid with a k-d tree (nanoflann) on reduce's neighbour queries.
#include <nanoflann.hpp>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "experiments/bunny_split.h"
#include "meshfuse/common/seconds.h"
#include "meshfuse/fusion/face_frames.h"
#include "meshfuse/fusion/fuse_scans.h"
#include "meshfuse/fusion/merge_borders.h"
#include "meshfuse/fusion/reduce_overlap.h"
#include "meshfuse/geometry/box_grid.h"
#include "meshfuse/io/conf_reader.h"
#include "meshfuse/io/ply_reader.h"
#include "meshfuse/scan/load_scan.h"

using namespace meshfuse;

namespace {

double seconds(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return meshfuse::secondsSince(t0);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Workload {
  std::string name;
  std::vector<ScanMesh> scans;
  FusionOptions options;
};

struct CentroidCloud {
  const FusionProblem* problem;
  const FaceFrames* frames;
  size_t kdtree_get_point_count() const { return problem->faces.size(); }
  double kdtree_get_pt(size_t i, size_t d) const {
    return frames->centroid(*problem, static_cast<uint32_t>(i))[static_cast<int>(d)];
  }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CentroidCloud>,
                                        CentroidCloud, 3, uint32_t>;

void run(const Workload& w, int repeat) {
  std::vector<ScanMesh> scans = w.scans;
  for (auto& s : scans) (void)repairInputMesh(s);
  uint64_t triangles = 0;
  for (const auto& s : scans) triangles += s.triangles.size();
  std::vector<uint32_t> offsets;
  FusionProblem problem = buildProblem(scans, offsets);
  FaceFrames frames;
  frames.build(problem);
  const FusionProblem& p = problem;
  const double cell = faceGridCell(w.options.min_gap, frames);
  std::vector<Aabb> all_boxes(p.faceCount());
  for (uint32_t f = 0; f < p.faceCount(); ++f) all_boxes[f] = frames.box(p, f);

  std::vector<double> t_index, t_reduce, t_merge, t_total, t_mesh;
  std::vector<double> t_candidates, t_quality, t_sort, t_decide, t_repair;  // reduce's parts
  ReduceResult red;
  MergeResult mer;
  for (int r = 0; r < repeat; ++r) {
    BoxGrid grid, merge_grid;
    HalfedgeMesh mesh;
    ScanChecks checks;
    t_mesh.push_back(seconds([&] {
      checks = checkScans(scans, p, frames, w.options,
                          p.faceCount() <= kWholeMeshFaces ? &mesh : nullptr);
    }));
    t_index.push_back(seconds([&] { grid.build(all_boxes, p.face_scan, cell); }));
    t_reduce.push_back(seconds(
        [&] { red = reduceOverlap(p, frames, grid, checks.ring_quality, mesh, w.options); }));
    // The qualities are reduce's work, done while the scans' own meshes are at hand.
    t_mesh.back() -= checks.seconds_quality;
    t_reduce.back() += checks.seconds_quality;
    red.seconds_quality += checks.seconds_quality;
    t_candidates.push_back(red.seconds_candidates);
    t_quality.push_back(red.seconds_quality);
    t_sort.push_back(red.seconds_sort);
    t_decide.push_back(red.seconds_decide);
    t_repair.push_back(red.seconds_repair);
    std::vector<Aabb> boxes;
    std::vector<uint32_t> ids, tags;
    for (uint32_t f = 0; f < p.faceCount(); ++f)
      if (red.fate[f] == FaceFate::kKept) {
        boxes.push_back(all_boxes[f]);
        ids.push_back(f);
        tags.push_back(p.face_scan[f]);
      }
    t_index.back() += seconds([&] { merge_grid.build(boxes, tags, cell, ids); });
    t_merge.push_back(
        seconds([&] { mer = mergeBorders(p, frames, merge_grid, mesh, red.fate, w.options); }));
    std::vector<ScanMesh> copy = w.scans;
    FuseReport rep;
    t_total.push_back(seconds([&] { (void)fuseScans(copy, w.options, rep); }));
  }
  const double rm = median(t_reduce) + median(t_merge);
  std::printf(
      "%-22s %9llu tri  deleted %7llu  created %6llu (%llu seeds)  reduce %7.1f ms  merge %7.1f ms"
      "  reduce+merge %7.1f ms  index %6.1f ms  half-edge %6.1f ms  fuse (all in-core) %7.1f ms  "
      "%5.2f M tri/s\n",
      w.name.c_str(), (unsigned long long)triangles,
      (unsigned long long)(red.deleted_redundant + red.dropped_bow_tie),
      (unsigned long long)(mer.seeds + mer.stitched), (unsigned long long)mer.seeds,
      median(t_reduce) * 1e3, median(t_merge) * 1e3, rm * 1e3, median(t_index) * 1e3,
      median(t_mesh) * 1e3, median(t_total) * 1e3,
      static_cast<double>(triangles) / median(t_total) / 1e6);

  std::printf(
      "%-22s reduce detail (medians): candidates %.1f ms, quality %.1f ms, sort %.1f ms, decide "
      "%.1f ms, repair %.1f ms; %llu candidate faces, %llu pairs tested\n",
      "", median(t_candidates) * 1e3, median(t_quality) * 1e3, median(t_sort) * 1e3,
      median(t_decide) * 1e3, median(t_repair) * 1e3, (unsigned long long)red.candidate_faces,
      (unsigned long long)red.redundant_pairs_tested);
  std::printf(
      "%-22s merge detail (last run): setup %.1f ms, seeds %.1f ms, stitch %.1f ms, repair %.1f "
      "ms\n",
      "", mer.seconds_setup * 1e3, mer.seconds_seeds * 1e3, mer.seconds_stitch * 1e3,
      mer.seconds_repair * 1e3);
  // Neighbour queries of reduce: every candidate face asks for the other scans' faces whose
  // boxes come within minGap. Grid versus k-d tree over centroids (radius minGap + both radii).
  std::vector<uint32_t> queries = red.order;
  std::sort(queries.begin(), queries.end());
  const double g = w.options.min_gap;
  uint64_t found_grid = 0, found_kd = 0;
  BoxGrid grid;
  const double t_grid_build = seconds([&] { grid.build(all_boxes, p.face_scan, cell); });
  const double t_grid = seconds([&] {
    for (uint32_t f : queries) {
      const Aabb q = all_boxes[f].inflated(g);
      grid.forEachOverlapping(q, [&](BoxGrid::Hit it) {
        if (it.tag != p.face_scan[f] && q.overlaps(all_boxes[it.id])) ++found_grid;
      });
    }
  });
  CentroidCloud cloud{&p, &frames};
  double max_radius = 0;
  for (uint32_t f = 0; f < p.faceCount(); ++f)
    max_radius = std::max(max_radius, frames.radius(p, f));
  KdTree* tree = nullptr;
  const double t_kd_build =
      seconds([&] { tree = new KdTree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16)); });
  std::vector<std::pair<uint32_t, double>> hits;
  const double t_kd = seconds([&] {
    for (uint32_t f : queries) {
      const Aabb q = all_boxes[f].inflated(g);
      // A triangle's box lies within sqrt(3) x its radius of its centroid.
      const double radius = std::sqrt(3.0) * (g + frames.radius(p, f) + max_radius);
      const Vec3 centroid = frames.centroid(p, f);
      double c[3] = {centroid.x, centroid.y, centroid.z};
      hits.clear();
      tree->radiusSearch(c, radius * radius, hits, nanoflann::SearchParams(0, 0.0, false));
      for (const auto& h : hits)
        if (p.face_scan[h.first] != p.face_scan[f] && q.overlaps(all_boxes[h.first])) ++found_kd;
    }
  });
  delete tree;
  std::printf(
      "%-22s neighbour queries: %zu; uniform grid %6.1f ms (+%5.1f ms build), k-d tree %6.1f ms "
      "(+%5.1f ms build); same answers: %s\n",
      "", queries.size(), t_grid * 1e3, t_grid_build * 1e3, t_kd * 1e3, t_kd_build * 1e3,
      found_grid == found_kd ? "yes" : "NO");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"meshfuse-bench: fusion timings on the Stanford bunny (one core)"};
  std::string data;
  int repeat = 5;
  std::string only;
  app.add_option("--data", data,
                 "folder holding stanford-bunny/ (default: $MESHFUSE_DATA or ../shared/data)");
  app.add_option("--repeat", repeat, "runs per measurement (median reported)")
      ->capture_default_str();
  app.add_option("--only", only, "run one workload: split, noisy or scans");
  CLI11_PARSE(app, argc, argv);
  if (data.empty()) data = experiments::findDataDir();
  if (data.empty()) {
    std::fprintf(stderr, "meshfuse-bench: no stanford-bunny data (set MESHFUSE_DATA or --data)\n");
    return 2;
  }
  const std::string bunny = data + "/stanford-bunny";
  auto zipper = readPly(bunny + "/reconstruction/bun_zipper.ply");
  if (!zipper.isOk()) {
    std::fprintf(stderr, "meshfuse-bench: %s\n", zipper.status().message().c_str());
    return 2;
  }
  auto split = experiments::splitBunny(*zipper);
  FusionOptions paper;
  paper.quality.weights = *qualityPreset("bunny");
  paper.quality.area_edge = paper.max_gap;
  std::vector<Workload> work;
  work.push_back({"bunny split", {split->bottom, split->top}, paper});
  work.push_back({"bunny split, noisy", {split->bottom_noisy, split->top}, paper});
  auto reg = readConf(bunny + "/data/bun.conf");
  if (!reg.isOk()) {
    std::fprintf(stderr, "meshfuse-bench: %s\n", reg.status().message().c_str());
    return 2;
  }
  LoadOptions lo;
  lo.registration = &*reg;
  Workload ten{"10 range scans", {}, FusionOptions{}};
  for (const auto& e : reg->entries) {
    auto s = loadScan(reg->resolve(e), lo);
    if (!s.isOk()) {
      std::fprintf(stderr, "meshfuse-bench: %s\n", s.status().message().c_str());
      return 2;
    }
    ten.scans.push_back(std::move(s).value());
  }
  work.push_back(std::move(ten));
  const char* keys[] = {"split", "noisy", "scans"};
  for (size_t i = 0; i < work.size(); ++i)
    if (only.empty() || only == keys[i]) run(work[i], repeat);
  return 0;
}
