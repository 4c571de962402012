// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/synth/preview.hpp>
#include <spherenet/util/png.hpp>

#include <algorithm>
#include <cmath>

namespace spherenet::synth {

void PreviewConfig::validate() const {
  if (max_side < 16 || max_side > 16384) throw InputError("preview size must be in [16, 16384] pixels");
}

namespace {
// HSV with golden-angle hue steps: neighbouring fragments get clearly different colours.
void fragment_colour(int i, std::uint8_t rgb[3]) {
  const double h = std::fmod(i * 137.50776, 360.0) / 60.0, s = 0.75, v = 0.92;
  const double c = v * s, x = c * (1 - std::fabs(std::fmod(h, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0:
      r = c;
      g = x;
      break;
    case 1:
      r = x;
      g = c;
      break;
    case 2:
      g = c;
      b = x;
      break;
    case 3:
      g = x;
      b = c;
      break;
    case 4:
      r = x;
      b = c;
      break;
    default:
      r = c;
      b = x;
      break;
  }
  rgb[0] = static_cast<std::uint8_t>(255 * (r + m));
  rgb[1] = static_cast<std::uint8_t>(255 * (g + m));
  rgb[2] = static_cast<std::uint8_t>(255 * (b + m));
}
}  // namespace

void write_preview(const std::string& path, const std::vector<Points>& fragments, const Poses& poses,
                   const PreviewConfig& cfg) {
  cfg.validate();
  if (fragments.size() != poses.size()) throw InputError("preview: fragments and poses differ in number");
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  for (std::size_t f = 0; f < fragments.size(); ++f)
    for (const auto& p : fragments[f]) {
      const Eigen::Vector3d w = poses[f] * p.cast<double>();
      if (w.z() > cfg.max_height) continue;
      x0 = std::min(x0, w.x());
      x1 = std::max(x1, w.x());
      y0 = std::min(y0, w.y());
      y1 = std::max(y1, w.y());
    }
  if (!(x1 > x0) || !(y1 > y0)) throw InputError("preview: no points to draw");
  const double scale = (cfg.max_side - 1) / std::max(x1 - x0, y1 - y0);
  const int W = std::max(1, static_cast<int>((x1 - x0) * scale) + 1),
            H = std::max(1, static_cast<int>((y1 - y0) * scale) + 1);
  Image img(W, H, 255, 255, 255);
  std::vector<float> zbuf(static_cast<std::size_t>(W) * H, -1e30f);
  auto pixel = [&](const Eigen::Vector3d& w, int& u, int& v) {
    u = static_cast<int>((w.x() - x0) * scale);
    v = H - 1 - static_cast<int>((w.y() - y0) * scale);  // y up in the picture
    return u >= 0 && v >= 0 && u < W && v < H;
  };
  for (std::size_t f = 0; f < fragments.size(); ++f) {
    std::uint8_t c[3];
    fragment_colour(static_cast<int>(f), c);
    for (const auto& p : fragments[f]) {
      const Eigen::Vector3d w = poses[f] * p.cast<double>();
      int u, v;
      if (w.z() > cfg.max_height || !pixel(w, u, v)) continue;
      float& z = zbuf[static_cast<std::size_t>(v) * W + u];
      if (w.z() <= z) continue;
      z = static_cast<float>(w.z());
      // shade by height so furniture stands out from the floor
      const double k = 0.55 + 0.45 * std::min(1.0, std::max(0.0, w.z() / 2.0));
      img.set(u, v, static_cast<std::uint8_t>(c[0] * k), static_cast<std::uint8_t>(c[1] * k),
              static_cast<std::uint8_t>(c[2] * k));
    }
  }
  for (const auto& T : poses) {
    int u, v;
    if (!pixel(T.translation(), u, v)) continue;
    for (int dv = -2; dv <= 2; ++dv)
      for (int du = -2; du <= 2; ++du) img.set(u + du, v + dv, 0, 0, 0);
  }
  write_png(path, img);
}

}  // namespace spherenet::synth
