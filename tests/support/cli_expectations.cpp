#include "support/cli_expectations.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace meshfuse::testing {

std::vector<std::string> folderListing(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string describe(const std::vector<std::string>& args, const CommandResult& r) {
  std::string s = "meshfuse";
  for (const auto& a : args) s += " " + a;
  return s + "\nexit " + std::to_string(r.exit_code) + "\nstdout: " + r.out + "\nstderr: " + r.err;
}

void expectOneLineFailure(const std::vector<std::string>& args, int code,
                          const std::vector<std::string>& mention, const std::string& out_dir,
                          const std::vector<std::string>& keep) {
  const CommandResult r = runMeshfuse(args);
  const std::string what = describe(args, r);
  if (code >= 0)
    EXPECT_EQ(r.exit_code, code) << what;
  else
    EXPECT_NE(r.exit_code, 0) << what;
  EXPECT_LT(r.exit_code, 128) << "killed by a signal: " << what;
  EXPECT_TRUE(r.out.empty()) << what;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what;
  EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << what;
  for (const auto& m : mention) EXPECT_NE(r.err.find(m), std::string::npos) << m << "\n" << what;
  EXPECT_EQ(folderListing(out_dir), keep) << "left behind by: " << what;
}

std::vector<ProvenanceFace> provenanceFaces(const ScanMesh& m) {
  const AttributeColumn* scan = m.attribute("scan_id");
  const AttributeColumn* source = m.attribute("source_vertex");
  const AttributeColumn* face_scan = m.faceAttribute("scan_id");
  std::vector<ProvenanceFace> out;
  if (!scan || !source || !face_scan) {
    ADD_FAILURE() << m.file << ": provenance columns missing";
    return out;
  }
  for (size_t f = 0; f < m.triangles.size(); ++f) {
    std::array<uint64_t, 3> k;
    for (int i = 0; i < 3; ++i) {
      const uint32_t v = m.triangles[f][i];
      k[i] = static_cast<uint64_t>(scan->value(v)) << 32 | static_cast<uint64_t>(source->value(v));
    }
    std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
    out.push_back({k, static_cast<int32_t>(face_scan->value(f))});
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace meshfuse::testing
