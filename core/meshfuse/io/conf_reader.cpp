#include "meshfuse/io/conf_reader.h"

#include <charconv>
#include <cmath>
#include <filesystem>

#include "meshfuse/io/ply_reader.h"

namespace meshfuse {
namespace {

std::vector<std::string> splitWords(const std::string& line) {
  std::vector<std::string> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

bool parseDouble(const std::string& s, double& v) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b < e && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  return ec == std::errc() && p == e && std::isfinite(v);
}

}  // namespace

std::array<std::array<double, 3>, 3> quaternionRotationTransposed(double x, double y, double z,
                                                                  double w) {
  const double n = std::sqrt(x * x + y * y + z * z + w * w);
  x /= n;
  y /= n;
  z /= n;
  w /= n;
  // R(q), row-major.
  const double r[3][3] = {
      {1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
      {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
      {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)},
  };
  std::array<std::array<double, 3>, 3> t{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t[i][j] = r[j][i];
  return t;
}

Result<Registration> parseConf(const std::string& text, const std::string& path) {
  Registration reg;
  reg.conf_path = path;
  size_t line_no = 0, pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    auto w = splitWords(line);
    if (w.empty() || w[0] != "bmesh") continue;
    auto fail = [&](const std::string& m) {
      return Status::invalid(path + ": line " + std::to_string(line_no) + ": " + m);
    };
    if (w.size() != 9) return fail("expected 'bmesh FILE tx ty tz qx qy qz qw'");
    double v[7];
    for (int k = 0; k < 7; ++k)
      if (!parseDouble(w[2 + k], v[k])) return fail("bad number '" + w[2 + k] + "'");
    const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (qn < 1e-9) return fail("zero quaternion");
    if (std::abs(qn - 1) > 1e-3) return fail("quaternion is not unit length");
    ConfEntry e;
    e.file = w[1];
    e.line = line_no;
    e.transform.translation = {v[0], v[1], v[2]};
    e.transform.rotation = quaternionRotationTransposed(v[3], v[4], v[5], v[6]);
    for (const auto& other : reg.entries)
      if (other.file == e.file) return fail("scan '" + e.file + "' listed twice");
    reg.entries.push_back(std::move(e));
  }
  if (reg.entries.empty()) return Status::invalid(path + ": no 'bmesh' lines");
  return reg;
}

Result<Registration> readConf(const std::string& path) {
  auto text = readWholeFile(path);
  if (!text.isOk()) return text.status();
  return parseConf(*text, path);
}

const ConfEntry* Registration::find(const std::string& input) const {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path in = fs::weakly_canonical(fs::path(input), ec);
  for (const auto& e : entries) {
    const fs::path p = fs::weakly_canonical(fs::path(resolve(e)), ec);
    if (!in.empty() && p == in) return &e;
  }
  const std::string base = fs::path(input).filename().string();
  const ConfEntry* found = nullptr;
  for (const auto& e : entries)
    if (fs::path(e.file).filename().string() == base) {
      if (found) return nullptr;  // ambiguous base name
      found = &e;
    }
  return found;
}

std::string Registration::resolve(const ConfEntry& e) const {
  namespace fs = std::filesystem;
  fs::path f(e.file);
  if (f.is_absolute()) return f.string();
  return (fs::path(conf_path).parent_path() / f).lexically_normal().string();
}

}  // namespace meshfuse
