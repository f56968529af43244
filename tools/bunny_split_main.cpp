// meshfuse-bunny-split: writes the paper's two-part bunny (bottom.ply, top.ply and
// bottom_noisy.ply) from bun_zipper.ply; see experiments/bunny_split.h for the exact rule.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "experiments/bunny_split.h"
#include "meshfuse/io/fused_ply_writer.h"
#include "meshfuse/io/ply_reader.h"

int main(int argc, char** argv) {
  CLI::App app{"meshfuse-bunny-split: the paper's bunny split of bun_zipper.ply"};
  std::string in, outdir;
  uint64_t seed = 1;
  app.add_option("input", in, "bun_zipper.ply (Stanford 3D Scanning Repository)")->required();
  app.add_option("-o,--outdir", outdir, "folder for bottom.ply, top.ply, bottom_noisy.ply")
      ->required();
  app.add_option("--seed", seed, "noise seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  auto z = meshfuse::readPly(in);
  if (!z.isOk()) {
    std::fprintf(stderr, "meshfuse-bunny-split: %s\n", z.status().message().c_str());
    return 2;
  }
  auto split = meshfuse::experiments::splitBunny(*z, seed);
  if (!split.isOk()) {
    std::fprintf(stderr, "meshfuse-bunny-split: %s\n", split.status().message().c_str());
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(outdir, ec);
  const meshfuse::PlyWriteOptions wo;
  for (const auto* m : {&split->bottom, &split->top, &split->bottom_noisy}) {
    const std::string path = (std::filesystem::path(outdir) / m->file).string();
    auto st = meshfuse::writeScanPly(path, *m, wo);
    if (!st.isOk()) {
      std::fprintf(stderr, "meshfuse-bunny-split: %s\n", st.message().c_str());
      return 1;
    }
    std::printf("%s: %u vertices, %zu faces\n", path.c_str(), m->vertexCount(),
                m->triangles.size());
  }
  return 0;
}
