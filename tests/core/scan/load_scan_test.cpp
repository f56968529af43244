// streamScan against loadScan: a PLY mesh read block by block gets the registration (the same
// rounding to the file's types, integer coordinates widened), the sensor and the errors of the
// file loaded whole.
#include "meshfuse/scan/load_scan.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "support/test_paths.h"

namespace meshfuse {
namespace {

TEST(StreamScan, RegisteredBlocksAreWhatLoadScanGives) {
  const std::string dir = testing::scratchDir();
  const std::string faces = "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
  {
    std::ofstream f(dir + "/floats.ply");
    f << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
         "property float z\nproperty float intensity\n"
      << faces
      << "0.1 0.2 0.3 0.5\n1.7 0.2 0.3 0.25\n0.1 1.9 0.3 1\n1.3 1.1 0.7 0\n3 0 1 2\n3 1 3 2\n";
    std::ofstream g(dir + "/ints.ply");
    g << "ply\nformat ascii 1.0\nelement vertex 4\nproperty int x\nproperty int y\n"
         "property int z\n"
      << faces << "1 2 3\n17 2 3\n1 19 3\n13 11 7\n3 0 1 2\n3 1 3 2\n";
  }
  auto reg = parseConf(
      "camera 0 0 0 0 0 0 1\n"
      "bmesh floats.ply 0.01 -0.02 0.5 0.1 0.2 0.3 0.927362\n"
      "bmesh ints.ply 100.25 0 -3 0 0.7071068 0 0.7071068\n",
      dir + "/scans.conf");
  ASSERT_TRUE(reg.isOk()) << reg.status().message();
  LoadOptions lo;
  lo.registration = &*reg;
  for (const char* name : {"floats.ply", "ints.ply"}) {
    SCOPED_TRACE(name);
    const std::string path = dir + "/" + name;
    auto whole = loadScan(path, lo);
    ASSERT_TRUE(whole.isOk()) << whole.status().message();
    ScanMesh columns;
    std::vector<Vec3> positions;
    std::vector<Triangle> triangles;
    PlyMeshSink sink;
    sink.begin = [&](const ScanMesh& c, uint32_t) {
      columns = c;
      return Status::ok();
    };
    sink.vertices = [&](uint32_t, const ScanMesh& b) {
      EXPECT_EQ(b.position_type, columns.position_type);
      positions.insert(positions.end(), b.positions.begin(), b.positions.end());
      return Status::ok();
    };
    sink.triangles = [&](const std::vector<Triangle>& t) {
      triangles.insert(triangles.end(), t.begin(), t.end());
      return Status::ok();
    };
    auto r = streamScan(path, lo, sink);
    ASSERT_TRUE(r.isOk()) << r.status().message();
    EXPECT_EQ(columns.position_type, whole->position_type);
    EXPECT_EQ(positions, whole->positions);
    EXPECT_EQ(triangles, whole->triangles);
    EXPECT_EQ(columns.sensor.kind, SensorKind::kDirection);
    EXPECT_EQ(columns.sensor.kind, whole->sensor.kind);
    EXPECT_EQ(columns.sensor.position, whole->sensor.position);
    EXPECT_EQ(columns.sensor.toward_sensor, whole->sensor.toward_sensor);
  }
  EXPECT_EQ(loadScan(dir + "/ints.ply", lo)->position_type[0], ScalarType::kFloat64);
  // Without a .conf: the file's own values and no sensor.
  ScanMesh columns;
  PlyMeshSink plain;
  plain.begin = [&](const ScanMesh& c, uint32_t) {
    columns = c;
    return Status::ok();
  };
  ASSERT_TRUE(streamScan(dir + "/ints.ply", LoadOptions{}, plain).isOk());
  EXPECT_EQ(columns.position_type[0], ScalarType::kInt32);
  EXPECT_EQ(columns.sensor.kind, SensorKind::kNone);
  // A file the .conf does not list: loadScan's message.
  {
    std::ofstream f(dir + "/other.ply");
    f << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
         "property float z\n"
      << "element face 0\nproperty list uchar int vertex_indices\nend_header\n";
  }
  auto r = streamScan(dir + "/other.ply", lo, plain);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), loadScan(dir + "/other.ply", lo).status().message());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace meshfuse
