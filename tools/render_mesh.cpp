// meshfuse-render: draws a PLY mesh to PNG with a z-buffer and flat shading, faces made by merge
// (face scan_id == -1) in red, so the README pictures come from a command anyone can rerun.
//
//   meshfuse-render IN.ply -o OUT.png [--size 1000x800] [--view AZ,EL] [--color scan|grey]
//                   [--center X,Y,Z --extent M]
#include <png.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "meshfuse/io/ply_reader.h"

namespace {

using meshfuse::Vec3;

struct Rgb {
  float r, g, b;
};

Rgb scanColor(int scan) {
  if (scan < 0) return {0.86f, 0.12f, 0.10f};
  static const Rgb palette[] = {{0.80f, 0.80f, 0.78f}, {0.62f, 0.74f, 0.86f}, {0.86f, 0.78f, 0.58f},
                                {0.66f, 0.82f, 0.66f}, {0.82f, 0.68f, 0.82f}, {0.60f, 0.80f, 0.80f},
                                {0.88f, 0.70f, 0.62f}, {0.72f, 0.72f, 0.88f}, {0.78f, 0.86f, 0.60f},
                                {0.70f, 0.66f, 0.60f}};
  return palette[scan % 10];
}

bool writePng(const std::string& path, int w, int h, const std::vector<unsigned char>& rgb) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    return false;
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, w, h, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < h; ++y)
    png_write_row(png, const_cast<png_bytep>(rgb.data() + static_cast<size_t>(y) * w * 3));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return std::fclose(f) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"meshfuse-render: draw a PLY mesh to PNG (faces with scan_id -1 in red)"};
  std::string in, out, size = "1000x800", view = "0,10", color = "scan", center, extent_s;
  double extent = 0;
  app.add_option("input", in, "PLY mesh")->required();
  app.add_option("-o,--output", out, "PNG file")->required();
  app.add_option("--size", size, "image size WxH")->capture_default_str();
  app.add_option("--view", view, "camera azimuth,elevation in degrees (0,0 looks along -z)")
      ->capture_default_str();
  app.add_option("--color", color, "scan: a colour per input scan; grey: one colour")
      ->capture_default_str();
  app.add_option("--center", center, "X,Y,Z: centre of a detail view (with --extent)");
  app.add_option("--extent", extent, "metres shown across the image around --center");
  CLI11_PARSE(app, argc, argv);

  int W, H;
  double az, el;
  if (std::sscanf(size.c_str(), "%dx%d", &W, &H) != 2 || W < 16 || H < 16 || W > 8000 || H > 8000) {
    std::fprintf(stderr, "meshfuse-render: bad --size '%s'\n", size.c_str());
    return 2;
  }
  if (std::sscanf(view.c_str(), "%lf,%lf", &az, &el) != 2) {
    std::fprintf(stderr, "meshfuse-render: bad --view '%s'\n", view.c_str());
    return 2;
  }
  auto mesh = meshfuse::readPly(in);
  if (!mesh.isOk()) {
    std::fprintf(stderr, "meshfuse-render: %s\n", mesh.status().message().c_str());
    return 2;
  }
  const auto* face_scan = mesh->faceAttribute("scan_id");

  // Camera frame: view direction from azimuth (about y) and elevation.
  const double a = az * std::numbers::pi / 180, e = el * std::numbers::pi / 180;
  const Vec3 fwd{-std::sin(a) * std::cos(e), -std::sin(e), -std::cos(a) * std::cos(e)};
  const Vec3 right = meshfuse::normalized(meshfuse::cross(fwd, Vec3{0, 1, 0}));
  const Vec3 up = meshfuse::cross(right, fwd);
  const int S = 2;  // supersampling
  const int w = W * S, h = H * S;

  // Fit: project all (or the detail's) vertices.
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  Vec3 c0;
  bool detail = false;
  if (!center.empty()) {
    if (std::sscanf(center.c_str(), "%lf,%lf,%lf", &c0.x, &c0.y, &c0.z) != 3 || !(extent > 0)) {
      std::fprintf(stderr, "meshfuse-render: --center needs X,Y,Z and --extent > 0\n");
      return 2;
    }
    detail = true;
    const double cu = meshfuse::dot(c0, right), cv = meshfuse::dot(c0, up);
    const double half = extent / 2, aspect = static_cast<double>(H) / W;
    umin = cu - half;
    umax = cu + half;
    vmin = cv - half * aspect;
    vmax = cv + half * aspect;
  } else {
    for (const Vec3& p : mesh->positions) {
      const double u = meshfuse::dot(p, right), v = meshfuse::dot(p, up);
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
  }
  const double margin = detail ? 1.0 : 1.06;
  const double scale = std::min(w / ((umax - umin) * margin), h / ((vmax - vmin) * margin));
  const double uc = (umin + umax) / 2, vc = (vmin + vmax) / 2;
  auto project = [&](const Vec3& p, double& x, double& y, double& z) {
    x = (meshfuse::dot(p, right) - uc) * scale + w / 2.0;
    y = h / 2.0 - (meshfuse::dot(p, up) - vc) * scale;
    z = meshfuse::dot(p, fwd);
  };

  std::vector<float> zbuf(static_cast<size_t>(w) * h, 1e30f);
  std::vector<Rgb> img(static_cast<size_t>(w) * h, Rgb{1, 1, 1});
  const Vec3 light = meshfuse::normalized(right * -0.4 + up * 0.6 - fwd * 0.7);
  for (size_t f = 0; f < mesh->triangles.size(); ++f) {
    const auto& t = mesh->triangles[f];
    const Vec3 &p0 = mesh->positions[t[0]], &p1 = mesh->positions[t[1]],
               &p2 = mesh->positions[t[2]];
    const Vec3 n = meshfuse::normalized(meshfuse::cross(p1 - p0, p2 - p0));
    const int scan = face_scan ? static_cast<int>(face_scan->value(f)) : 0;
    Rgb base = color == "grey" && scan >= 0 ? Rgb{0.80f, 0.80f, 0.78f} : scanColor(scan);
    const float shade = static_cast<float>(0.25 + 0.75 * std::abs(meshfuse::dot(n, light)));
    const Rgb c{base.r * shade, base.g * shade, base.b * shade};
    double x[3], y[3], z[3];
    project(p0, x[0], y[0], z[0]);
    project(p1, x[1], y[1], z[1]);
    project(p2, x[2], y[2], z[2]);
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({x[0], x[1], x[2]}))));
    const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({x[0], x[1], x[2]}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({y[0], y[1], y[2]}))));
    const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({y[0], y[1], y[2]}))));
    const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
    if (std::abs(area) < 1e-12) continue;
    for (int py = y0; py <= y1; ++py)
      for (int px = x0; px <= x1; ++px) {
        const double sx = px + 0.5, sy = py + 0.5;
        const double w0 = ((x[1] - sx) * (y[2] - sy) - (x[2] - sx) * (y[1] - sy)) / area;
        const double w1 = ((x[2] - sx) * (y[0] - sy) - (x[0] - sx) * (y[2] - sy)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float zz = static_cast<float>(w0 * z[0] + w1 * z[1] + w2 * z[2]);
        const size_t k = static_cast<size_t>(py) * w + px;
        if (zz < zbuf[k]) {
          zbuf[k] = zz;
          img[k] = c;
        }
      }
  }
  std::vector<unsigned char> rgb(static_cast<size_t>(W) * H * 3);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      Rgb acc{0, 0, 0};
      for (int sy = 0; sy < S; ++sy)
        for (int sx = 0; sx < S; ++sx) {
          const Rgb& p = img[static_cast<size_t>(y * S + sy) * w + (x * S + sx)];
          acc.r += p.r;
          acc.g += p.g;
          acc.b += p.b;
        }
      const size_t k = (static_cast<size_t>(y) * W + x) * 3;
      rgb[k] = static_cast<unsigned char>(std::clamp(acc.r / (S * S), 0.f, 1.f) * 255 + 0.5f);
      rgb[k + 1] = static_cast<unsigned char>(std::clamp(acc.g / (S * S), 0.f, 1.f) * 255 + 0.5f);
      rgb[k + 2] = static_cast<unsigned char>(std::clamp(acc.b / (S * S), 0.f, 1.f) * 255 + 0.5f);
    }
  if (!writePng(out, W, H, rgb)) {
    std::fprintf(stderr, "meshfuse-render: %s: cannot write\n", out.c_str());
    return 1;
  }
  return 0;
}
