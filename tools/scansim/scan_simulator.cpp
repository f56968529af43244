// The scanner model of scan_simulator.h. The hot path is one column: the column's azimuth is
// computed once and the rows' elevations are tabled, and the scene's solids along the column's
// floor-plan line are found once (a RayFan), so a pixel costs one ray cast, three hash
// calls and one inverse normal CDF (Acklam's rational approximation, relative error < 1.2e-9,
// which needs one uniform instead of Box-Muller's two and is branch-light in the centre).
#include "scan_simulator.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace meshfuse::scansim {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline uint64_t columnKey(uint64_t seed, uint32_t station, uint32_t col) {
  return splitmix64(splitmix64(splitmix64(seed) ^ station) ^ col);
}

// Uniform in (0, 1), never 0 or 1.
inline double unitOpen(uint64_t x) { return (static_cast<double>(x >> 11) + 0.5) * 0x1.0p-53; }

// Inverse of the standard normal CDF (P. J. Acklam's algorithm).
double inverseNormal(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double p_low = 0.02425;
  if (p < p_low) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - p_low) {
    const double q = std::sqrt(-2 * std::log1p(-p));
    return -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// Base colours by kind of surface (the name's first word), shaded by incidence when written.
std::array<float, 3> baseColour(const std::string& name, uint32_t index) {
  const auto starts = [&](const char* prefix) { return name.rfind(prefix, 0) == 0; };
  if (starts("floor")) return {150, 118, 88};
  if (starts("ceiling")) return {236, 234, 228};
  if (starts("wall")) return {222, 210, 188};
  if (starts("window") && name.find("back") != std::string::npos) return {90, 112, 140};
  if (starts("window")) return {200, 198, 192};
  if (starts("column")) return {182, 180, 174};
  if (starts("relief")) return {232, 222, 200};
  // Boxes: a hue per surface, from its index.
  const double hue = static_cast<double>(splitmix64(index) >> 11) * 0x1.0p-53 * 6.0;
  const double x = 1 - std::fabs(std::fmod(hue, 2.0) - 1);
  const double rgb[6][3] = {{1, x, 0}, {x, 1, 0}, {0, 1, x}, {0, x, 1}, {x, 0, 1}, {1, 0, x}};
  const auto& c = rgb[static_cast<int>(hue) % 6];
  return {static_cast<float>(60 + 160 * c[0]), static_cast<float>(60 + 160 * c[1]),
          static_cast<float>(60 + 160 * c[2])};
}

}  // namespace

Status checkSettings(const ScanSettings& s) {
  const ScanPattern& p = s.pattern;
  const SensorModel& m = s.sensor;
  const auto in = [](double v, double lo, double hi, bool lo_open, const char* name,
                     const char* range) {
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
    return ok ? Status::ok() : Status::invalid(std::string(name) + " must be in " + range);
  };
  MESHFUSE_RETURN_IF_ERROR(in(p.h_step_deg, 0, 360, true, "--h-step-deg", "(0, 360]"));
  MESHFUSE_RETURN_IF_ERROR(in(p.v_step_deg, 0, 180, true, "--v-step-deg", "(0, 180]"));
  MESHFUSE_RETURN_IF_ERROR(in(p.v_min_deg, -90, 90, false, "--v-min-deg", "[-90, 90]"));
  MESHFUSE_RETURN_IF_ERROR(in(p.v_max_deg, -90, 90, false, "--v-max-deg", "[-90, 90]"));
  if (!(p.v_min_deg <= p.v_max_deg))
    return Status::invalid("--v-min-deg must not be above --v-max-deg");
  MESHFUSE_RETURN_IF_ERROR(in(p.h_fov_deg, 0, 360, true, "--h-fov-deg", "(0, 360]"));
  MESHFUSE_RETURN_IF_ERROR(in(m.sigma0, 0, 1, false, "--sigma0", "[0, 1] m"));
  MESHFUSE_RETURN_IF_ERROR(in(m.k, 0, 1, false, "--k", "[0, 1] 1/m"));
  MESHFUSE_RETURN_IF_ERROR(in(m.incidence_noise, 0, 1e3, false, "--incidence-noise", "[0, 1000]"));
  MESHFUSE_RETURN_IF_ERROR(in(m.dropout, 0, 1, false, "--dropout", "[0, 1]"));
  MESHFUSE_RETURN_IF_ERROR(in(m.max_range, 0, 1e6, true, "--max-range", "(0, 1e6] m"));
  const ScanGrid g = scanGrid(p);
  if (static_cast<uint64_t>(g.cols) * g.rows > 0xffffffffull)
    return Status::invalid("the scan pattern has more than 2^32-1 points per station (" +
                           std::to_string(g.cols) + " x " + std::to_string(g.rows) + ")");
  return Status::ok();
}

ScanGrid scanGrid(const ScanPattern& p) {
  ScanGrid g;
  const auto count = [](double span, double step) {
    return std::min(4e9, std::floor(span / step + 1e-9));
  };
  if (p.h_fov_deg >= 360 - 1e-9) {
    g.cols = static_cast<uint32_t>(std::max(1.0, count(360, p.h_step_deg)));
    g.az0_deg = 0;
  } else {
    g.cols = static_cast<uint32_t>(count(p.h_fov_deg, p.h_step_deg) + 1);
    g.az0_deg = -0.5 * p.h_fov_deg;
  }
  g.rows = static_cast<uint32_t>(count(p.v_max_deg - p.v_min_deg, p.v_step_deg) + 1);
  g.el0_deg = p.v_min_deg;
  return g;
}

double rangeSigma(const SensorModel& m, double range, double cos_incidence) {
  return (m.sigma0 + m.k * range * range) *
         (1 + m.incidence_noise * (1 / std::max(cos_incidence, 0.1) - 1));
}

double dropoutProbability(const SensorModel& m, double cos_incidence) {
  return std::min(1.0, m.dropout / std::max(cos_incidence, 0.1));
}

float simulatedIntensity(double reflectance, double range, double cos_incidence) {
  const double r = range / 40.0;
  const double v = reflectance * (0.25 + 0.75 * cos_incidence) / (1 + r * r);
  return static_cast<float>(std::clamp(v, 0.0, 1.0));
}

ScanSimulator::ScanSimulator(const Scene& scene, const ScanSettings& settings)
    : scene_(scene), settings_(settings), grid_(scanGrid(settings.pattern)) {
  cos_el_.resize(grid_.rows);
  sin_el_.resize(grid_.rows);
  for (uint32_t r = 0; r < grid_.rows; ++r) {
    const double el = (grid_.el0_deg + r * settings.pattern.v_step_deg) * kDeg;
    cos_el_[r] = std::cos(el);
    sin_el_[r] = std::sin(el);
  }
  for (uint32_t s = 0; s < scene.surfaceCount(); ++s)
    colour_.push_back(baseColour(scene.surfaceName(s), s));
}

PtxScanHeader ScanSimulator::header(const Station& st) const {
  PtxScanHeader h;
  h.cols = grid_.cols;
  h.rows = grid_.rows;
  h.scanner = st.position;
  const double yaw = st.yaw_deg * kDeg, c = std::cos(yaw), s = std::sin(yaw);
  h.axes = {Vec3{c, s, 0}, Vec3{-s, c, 0}, Vec3{0, 0, 1}};
  // Row-vector convention: world = [x y z 1] * M, so rows 0-2 are the local axes in the world
  // frame and row 3 the translation.
  for (int i = 0; i < 3; ++i) {
    h.transform[i][0] = h.axes[i].x;
    h.transform[i][1] = h.axes[i].y;
    h.transform[i][2] = h.axes[i].z;
    h.transform[i][3] = 0;
  }
  h.transform[3][0] = st.position.x;
  h.transform[3][1] = st.position.y;
  h.transform[3][2] = st.position.z;
  h.transform[3][3] = 1;
  h.has_rgb = settings_.sensor.rgb;
  return h;
}

void ScanSimulator::beam(const Station& st, uint32_t col, double& cos_az, double& sin_az) const {
  const double az = (st.yaw_deg + grid_.az0_deg + col * settings_.pattern.h_step_deg) * kDeg;
  cos_az = std::cos(az);
  sin_az = std::sin(az);
}

void ScanSimulator::measure(const Vec3& origin, const RayFan* fan, const Vec3& dir, uint64_t key,
                            Pixel& px) const {
  const SensorModel& m = settings_.sensor;
  // px = Pixel{} field by field: compilers make `rep stos` of the whole, slow to start.
  px.dir = dir;
  px.hit = px.returned = false;
  px.true_range = px.range = px.sigma = px.cos_incidence = 0;
  px.surface = 0;
  px.point = PtxPoint{};
  SceneHit hit;
  const bool any = fan ? scene_.intersect(*fan, dir, hit) : scene_.intersect(origin, dir, hit);
  if (!any || hit.t > m.max_range) return;
  px.hit = true;
  px.true_range = hit.t;
  px.surface = hit.surface;
  const double cos_i = std::clamp(-dot(hit.normal, dir), 0.0, 1.0);
  px.cos_incidence = cos_i;
  if (m.dropout > 0 && unitOpen(splitmix64(key + 2)) < dropoutProbability(m, cos_i)) return;
  px.sigma = rangeSigma(m, hit.t, cos_i);
  px.range = px.sigma > 0 ? hit.t + px.sigma * inverseNormal(unitOpen(splitmix64(key + 1)))
                          : hit.t;
  if (!(px.range > 1e-6)) return;  // noise cannot put a point behind the scanner
  px.returned = true;
  px.point.valid = true;
  px.point.position = origin + dir * px.range;
  const float refl = scene_.reflectance(hit.surface);
  px.point.intensity = simulatedIntensity(refl, hit.t, cos_i);
  if (m.rgb) {
    const float shade = static_cast<float>(0.35 + 0.65 * cos_i);
    for (int c = 0; c < 3; ++c)
      px.point.rgb[c] = static_cast<uint8_t>(std::lround(colour_[hit.surface][c] * shade));
  }
}

Pixel ScanSimulator::pixel(const Station& st, uint32_t station_index, uint32_t col,
                           uint32_t row) const {
  double ca, sa;
  beam(st, col, ca, sa);
  const Vec3 dir{cos_el_[row] * ca, cos_el_[row] * sa, sin_el_[row]};
  Pixel px;
  measure(st.position, nullptr, dir,
          splitmix64(columnKey(settings_.sensor.seed, station_index, col) ^ row), px);
  return px;
}

uint32_t ScanSimulator::column(const Station& st, uint32_t station_index, uint32_t col,
                               std::vector<PtxPoint>& out) const {
  double ca, sa;
  beam(st, col, ca, sa);
  const uint64_t ckey = columnKey(settings_.sensor.seed, station_index, col);
  out.resize(grid_.rows);
  // The column's rays share the origin and the azimuth (cos_el >= 0 for elevations in
  // [-90, 90]): a fan. pixel() casts each ray alone, and gives the same answers.
  const RayFan fan = scene_.fan(st.position, ca, sa);
  uint32_t returns = 0;
  Pixel px;
  for (uint32_t r = 0; r < grid_.rows; ++r) {
    const Vec3 dir{cos_el_[r] * ca, cos_el_[r] * sa, sin_el_[r]};
    measure(st.position, &fan, dir, splitmix64(ckey ^ r), px);
    out[r] = px.point;
    returns += px.returned ? 1 : 0;
  }
  return returns;
}

}  // namespace meshfuse::scansim
