// Stanford .conf reader: bun.conf itself, the quaternion convention (hand-checked rotations,
// orthonormality), entry look-up, malformed fixtures, and the convention checked on the data:
// registered scans land on the zipper reconstruction with R(q)^T and not with R(q).
#include "meshfuse/io/conf_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <unordered_map>

#include "meshfuse/io/ply_reader.h"
#include "meshfuse/scan/load_scan.h"
#include "support/test_paths.h"

namespace meshfuse {
namespace {

namespace fs = std::filesystem;
using Matrix = std::array<std::array<double, 3>, 3>;

void expectMatrixNear(const Matrix& got, const Matrix& want, double tol = 1e-12) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(got[i][j], want[i][j], tol) << i << "," << j;
}

double det(const Matrix& m) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

void expectRotation(const Matrix& m) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += m[i][k] * m[j][k];
      EXPECT_NEAR(d, i == j ? 1.0 : 0.0, 1e-12) << "rows " << i << " " << j;
    }
  EXPECT_NEAR(det(m), 1.0, 1e-12);
}

Matrix transposed(const Matrix& m) {
  Matrix t{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t[i][j] = m[j][i];
  return t;
}

TEST(Quaternion, HandCheckedRotations) {
  const double h = std::sqrt(0.5);
  // Identity.
  expectMatrixNear(quaternionRotationTransposed(0, 0, 0, 1), {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}});
  // 90 degrees about z: R = [[0,-1,0],[1,0,0],[0,0,1]] takes x to y; its transpose takes y to x.
  const Matrix rz = quaternionRotationTransposed(0, 0, h, h);
  expectMatrixNear(rz, {{{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}}});
  // 90 degrees about x: R takes y to z.
  expectMatrixNear(quaternionRotationTransposed(h, 0, 0, h), {{{1, 0, 0}, {0, 0, 1}, {0, -1, 0}}});
  // 90 degrees about y: R takes z to x.
  expectMatrixNear(quaternionRotationTransposed(0, h, 0, h), {{{0, 0, -1}, {0, 1, 0}, {1, 0, 0}}});
  // 180 degrees about x: symmetric.
  expectMatrixNear(quaternionRotationTransposed(1, 0, 0, 0), {{{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}});
  // 120 degrees about (1,1,1): R cycles x -> y -> z -> x.
  expectMatrixNear(quaternionRotationTransposed(0.5, 0.5, 0.5, 0.5),
                   {{{0, 1, 0}, {0, 0, 1}, {1, 0, 0}}});
  // q and -q are the same rotation; a non-unit q is normalised first.
  expectMatrixNear(quaternionRotationTransposed(0, 0, -h, -h), rz);
  expectMatrixNear(quaternionRotationTransposed(0, 0, 3, 3), rz);

  RigidTransform t;
  t.rotation = rz;
  t.translation = {10, 20, 30};
  const Vec3 p = t.apply({0, 1, 0});  // R^T y = x
  EXPECT_NEAR(p.x, 11, 1e-12);
  EXPECT_NEAR(p.y, 20, 1e-12);
  EXPECT_NEAR(p.z, 30, 1e-12);
  const Vec3 r = t.rotate({1, 0, 0});  // R^T x = -y, no translation
  EXPECT_NEAR(r.x, 0, 1e-12);
  EXPECT_NEAR(r.y, -1, 1e-12);
  EXPECT_NEAR(r.z, 0, 1e-12);
}

TEST(Quaternion, AlwaysOrthonormalWithDeterminantOne) {
  uint64_t state = 0x9E3779B97F4A7C15ull;
  auto next = [&]() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / static_cast<double>(1ull << 53) * 2 - 1;
  };
  for (int k = 0; k < 200; ++k) {
    const double x = next(), y = next(), z = next(), w = next();
    SCOPED_TRACE(k);
    const Matrix m = quaternionRotationTransposed(x, y, z, w);
    expectRotation(m);
    // The rotation axis (x, y, z) is fixed by R and so by R^T.
    const double n = std::sqrt(x * x + y * y + z * z);
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(m[i][0] * x + m[i][1] * y + m[i][2] * z,
                  (i == 0   ? x
                   : i == 1 ? y
                            : z),
                  1e-12 * (1 + n));
  }
}

TEST(ConfReader, ParsesBunConf) {
  const auto dir = testing::bunnyDir();
  if (dir.empty()) return;
  const std::string path = dir + "/data/bun.conf";
  auto r = readConf(path);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const Registration& reg = *r;
  EXPECT_EQ(reg.conf_path, path);
  const char* want[] = {"bun000.ply", "bun045.ply", "bun090.ply", "bun180.ply", "bun270.ply",
                        "top2.ply",   "top3.ply",   "bun315.ply", "chin.ply",   "ear_back.ply"};
  ASSERT_EQ(reg.entries.size(), 10u);  // the camera line is not an entry
  for (size_t i = 0; i < 10; ++i) {
    EXPECT_EQ(reg.entries[i].file, want[i]);
    EXPECT_EQ(reg.entries[i].line, i + 2);
    expectRotation(reg.entries[i].transform.rotation);
    EXPECT_TRUE(fs::exists(reg.resolve(reg.entries[i]))) << reg.resolve(reg.entries[i]);
  }
  // bun000 is the reference frame.
  expectMatrixNear(reg.entries[0].transform.rotation, {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}, 0);
  EXPECT_EQ(reg.entries[0].transform.translation, (Vec3{0, 0, 0}));
  // bun045: t and R(q)^T as written in the file.
  const ConfEntry& e = reg.entries[1];
  EXPECT_EQ(e.transform.translation, (Vec3{-0.0520211, -0.000383981, -0.0109223}));
  expectMatrixNear(e.transform.rotation,
                   quaternionRotationTransposed(0.00548449, -0.294635, -0.0038555, 0.955586), 0);
  // About 34 degrees about -y (R^T turns the other way): trace = 1 + 2 cos(angle).
  const Matrix& m = e.transform.rotation;
  const double angle = std::acos((m[0][0] + m[1][1] + m[2][2] - 1) / 2) * 180 / std::numbers::pi;
  EXPECT_NEAR(angle, 34.3, 0.1);
  // R(q)[2][0] = 2 (xz - yw) = +0.5631 by hand; R(q)[0][2] = 2 (xz + yw) = -0.5631. The stored
  // matrix is the transpose, so its [0][2] is the positive one.
  EXPECT_NEAR(m[0][2], 0.5631, 1e-4);
  EXPECT_NEAR(m[2][0], -0.5631, 1e-4);
}

TEST(ConfReader, ParsesTextWithCommentsCrlfAndPlusSigns) {
  auto r = parseConf(
      "# made by hand\r\ncamera 0 0 0 0 0 0 1\r\n\r\n  bmesh a.ply 1 +2 -3e-2 0 0 0 1\r\n"
      "bmesh sub/b.ply 0 0 0 0 0 0.7071067811865476 0.7071067811865476",
      "reg/x.conf");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->entries.size(), 2u);
  EXPECT_EQ(r->entries[0].file, "a.ply");
  EXPECT_EQ(r->entries[0].line, 4u);
  EXPECT_EQ(r->entries[0].transform.translation, (Vec3{1, 2, -0.03}));
  EXPECT_EQ(r->entries[1].file, "sub/b.ply");
  EXPECT_EQ(r->entries[1].line, 5u);
  expectMatrixNear(r->entries[1].transform.rotation, {{{0, 1, 0}, {-1, 0, 0}, {0, 0, 1}}});
  EXPECT_EQ(r->resolve(r->entries[1]), "reg/sub/b.ply");
}

TEST(ConfReader, MalformedTextSaysWhereAndWhat) {
  const std::pair<std::string, std::string> cases[] = {
      {"bmesh a.ply 0 0 0 0 0 0 1\nbmesh a.ply 0 0 0 0 0 0 1\n",
       "line 2: scan 'a.ply' listed twice"},
      {"bmesh a.ply 0 0 0 0 0 0 2\n", "line 1: quaternion is not unit length"},
      {"bmesh a.ply 0 0 nan 0 0 0 1\n", "line 1: bad number 'nan'"},
      {"bmesh a.ply 0 0 inf 0 0 0 1\n", "line 1: bad number 'inf'"},
      {"bmesh a.ply 0 0 0 0 0 0 1 9\n", "line 1: expected 'bmesh FILE tx ty tz qx qy qz qw'"},
      {"\n\n", "no 'bmesh' lines"},
  };
  for (const auto& [text, want] : cases) {
    SCOPED_TRACE(want);
    auto r = parseConf(text, "x.conf");
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(r.status().message(), "x.conf: " + want);
  }
}

TEST(ConfReader, BadFixturesGiveLineAndProblem) {
  const std::pair<const char*, const char*> cases[] = {
      {"conf_bad_number.conf", ": line 3: bad number '0.0o1'"},
      {"conf_short_line.conf", ": line 3: expected 'bmesh FILE tx ty tz qx qy qz qw'"},
      {"conf_zero_quaternion.conf", ": line 3: zero quaternion"},
      {"conf_no_bmesh.conf", ": no 'bmesh' lines"},
  };
  for (const auto& [file, want] : cases) {
    SCOPED_TRACE(file);
    const std::string path = testing::fixture(std::string("bad/") + file);
    auto r = readConf(path);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(r.status().message(), path + want);
  }
  auto missing = readConf(testing::scratchDir() + "/absent.conf");
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("absent.conf"), std::string::npos);
}

TEST(ConfReader, FindMatchesByRelativePathThenByUniqueBaseName) {
  const std::string dir = testing::scratchDir();
  auto r = parseConf(
      "bmesh a.ply 0 0 0 0 0 0 1\nbmesh left/b.ply 0 0 0 0 0 0 1\n"
      "bmesh right/b.ply 0 0 0 0 0 0 1\nbmesh ../up.ply 0 0 0 0 0 0 1\n",
      dir + "/scans/reg.conf");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const Registration& reg = *r;
  const ConfEntry* a = &reg.entries[0];
  const ConfEntry* left = &reg.entries[1];
  const ConfEntry* right = &reg.entries[2];
  const ConfEntry* up = &reg.entries[3];
  // By path relative to the .conf's folder (the files need not exist).
  EXPECT_EQ(reg.find(dir + "/scans/a.ply"), a);
  EXPECT_EQ(reg.find(dir + "/scans/left/b.ply"), left);
  EXPECT_EQ(reg.find(dir + "/scans/right/../right/b.ply"), right);
  EXPECT_EQ(reg.find(dir + "/up.ply"), up);
  // By base name when the path differs, but only when it is unique.
  EXPECT_EQ(reg.find("elsewhere/a.ply"), a);
  EXPECT_EQ(reg.find("a.ply"), a);
  EXPECT_EQ(reg.find("elsewhere/b.ply"), nullptr);  // left/b.ply or right/b.ply?
  EXPECT_EQ(reg.find(dir + "/scans/c.ply"), nullptr);
  EXPECT_EQ(reg.find("A.ply"), nullptr);
  EXPECT_EQ(reg.resolve(*left), dir + "/scans/left/b.ply");
  EXPECT_EQ(reg.resolve(*up), dir + "/up.ply");
}

// ---- the convention, on the bunny ----------------------------------------------------------

// Vertices of the zipper reconstruction in 1 mm cells; near(p) is true if one lies within 1 mm.
class ZipperIndex {
 public:
  explicit ZipperIndex(const std::vector<Vec3>& points) : points_(points) {
    for (uint32_t i = 0; i < points_.size(); ++i) cells_[key(cellOf(points_[i]))].push_back(i);
  }
  bool near(const Vec3& p) const {
    const auto c = cellOf(p);
    for (int64_t dx = -1; dx <= 1; ++dx)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == cells_.end()) continue;
          for (uint32_t i : it->second)
            if (squaredDistance(points_[i], p) <= kRadius * kRadius) return true;
        }
    return false;
  }

 private:
  static constexpr double kRadius = 0.001;
  static std::array<int64_t, 3> cellOf(const Vec3& p) {
    return {static_cast<int64_t>(std::floor(p.x / kRadius)),
            static_cast<int64_t>(std::floor(p.y / kRadius)),
            static_cast<int64_t>(std::floor(p.z / kRadius))};
  }
  static uint64_t key(const std::array<int64_t, 3>& c) {
    return (static_cast<uint64_t>(c[0] & 0x1fffff) << 42) |
           (static_cast<uint64_t>(c[1] & 0x1fffff) << 21) | static_cast<uint64_t>(c[2] & 0x1fffff);
  }
  const std::vector<Vec3>& points_;
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;
};

// Fraction of every 20th vertex of each scan, registered by `reg`, within 1 mm of the zipper.
std::vector<double> fractionsNearZipper(const Registration& reg, const ZipperIndex& zipper) {
  std::vector<double> out;
  for (const ConfEntry& e : reg.entries) {
    LoadOptions o;
    o.registration = &reg;
    auto scan = loadScan(reg.resolve(e), o);
    EXPECT_TRUE(scan.isOk()) << scan.status().message();
    if (!scan.isOk()) {
      out.push_back(0);
      continue;
    }
    size_t sampled = 0, near = 0;
    for (size_t v = 0; v < scan->positions.size(); v += 20) {
      ++sampled;
      near += zipper.near(scan->positions[v]);
    }
    out.push_back(static_cast<double>(near) / static_cast<double>(sampled));
  }
  return out;
}

TEST(ConfReaderStanford, TransposedRotationPutsEveryScanOnTheZipper) {
  const auto dir = testing::bunnyDir();
  if (dir.empty()) return;
  auto zipper = readPly(dir + "/reconstruction/bun_zipper.ply");
  ASSERT_TRUE(zipper.isOk()) << zipper.status().message();
  const ZipperIndex index(zipper->positions);
  auto conf = readConf(dir + "/data/bun.conf");
  ASSERT_TRUE(conf.isOk()) << conf.status().message();

  const auto good = fractionsNearZipper(*conf, index);
  ASSERT_EQ(good.size(), 10u);
  for (size_t i = 0; i < good.size(); ++i)
    EXPECT_GE(good[i], 0.95) << conf->entries[i].file << ": only " << good[i] * 100
                             << "% of sampled vertices within 1 mm of bun_zipper.ply";

  // The other reading of the quaternion, R(q) instead of R(q)^T, misses for most scans.
  Registration plain = *conf;
  for (ConfEntry& e : plain.entries) e.transform.rotation = transposed(e.transform.rotation);
  const auto bad = fractionsNearZipper(plain, index);
  ASSERT_EQ(bad.size(), 10u);
  int misses = 0;
  for (double f : bad) misses += f < 0.30;
  EXPECT_GE(misses, 6) << "R(q) fits the zipper about as well as R(q)^T";
}

}  // namespace
}  // namespace meshfuse
