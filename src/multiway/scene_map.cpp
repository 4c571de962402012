// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/multiway/scene_map.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/util/png.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace spherenet {
namespace {

// A raster of the map seen from above: the two axes of widest extent, scaled to fit with a margin.
struct TopDown {
  int u = 0, v = 1;
  Eigen::Vector3d low = Eigen::Vector3d::Zero();
  double scale = 1.0;
  int width = 1, height = 1;

  Eigen::Vector2i pixel(const Eigen::Vector3d& p) const {
    return {static_cast<int>(std::lround((p[u] - low[u]) * scale)) + kMargin,
            height - 1 - kMargin - static_cast<int>(std::lround((p[v] - low[v]) * scale))};
  }
  static constexpr int kMargin = 10;
};

TopDown top_down(const PointsD& points, int width) {
  TopDown view;
  Eigen::Vector3d low = Eigen::Vector3d::Constant(1e300), high = Eigen::Vector3d::Constant(-1e300);
  for (const auto& p : points) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  if (points.empty()) low = high = Eigen::Vector3d::Zero();
  const Eigen::Vector3d extent = (high - low).cwiseMax(1e-6);
  int drop = 0;
  extent.minCoeff(&drop);  // the narrowest axis is the one looked along
  view.u = drop == 0 ? 1 : 0;
  view.v = drop == 2 ? 1 : 2;
  view.low = low;
  view.width = width;
  view.scale = (width - 2 * TopDown::kMargin - 1) / extent[view.u];
  view.height =
      std::max(2 * TopDown::kMargin + 1, static_cast<int>(extent[view.v] * view.scale) + 2 * TopDown::kMargin + 1);
  return view;
}

void draw_line(Image& image, Eigen::Vector2i a, const Eigen::Vector2i& b, const std::array<std::uint8_t, 3>& c) {
  const int steps = std::max(std::abs(b.x() - a.x()), std::abs(b.y() - a.y()));
  for (int k = 0; k <= steps; ++k) {
    const double t = steps ? static_cast<double>(k) / steps : 0.0;
    const int x = static_cast<int>(std::lround(a.x() + t * (b.x() - a.x())));
    const int y = static_cast<int>(std::lround(a.y() + t * (b.y() - a.y())));
    for (int d = 0; d < 4; ++d) image.set(x + d % 2, y + d / 2, c[0], c[1], c[2]);  // 2 px wide
  }
}

Eigen::Vector3d transformed(const Eigen::Matrix4d& T, const Eigen::Vector3d& p) {
  return T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
}

}  // namespace

std::array<std::uint8_t, 3> scan_colour(int scan) {
  const double hue = std::fmod(0.618033988749895 * scan, 1.0) * 6.0;
  const double f = hue - std::floor(hue);
  const double s = 0.75, v = 0.95;
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  const double rgb[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
  const auto& c = rgb[static_cast<int>(hue) % 6];
  return {static_cast<std::uint8_t>(255 * c[0]), static_cast<std::uint8_t>(255 * c[1]),
          static_cast<std::uint8_t>(255 * c[2])};
}

SceneMap build_scene_map(const SceneResult& result, const std::vector<ScanInput>& scans, double voxel) {
  SceneMap map;
  for (std::size_t s = 0; s < scans.size(); ++s) {
    const PointsD& cloud = scans[s].points;
    const ScanPose& pose = result.scans[s];
    const Eigen::Vector3d offset = recentring_offset(cloud);
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : cloud) centre += p / static_cast<double>(cloud.size());
    map.scan_centres.push_back(transformed(pose.T_map_scan, centre));
    if (pose.component != 0) continue;
    const auto colour = scan_colour(static_cast<int>(s));
    for (const Point& p : voxel_downsample(to_float(cloud, offset), static_cast<float>(voxel))) {
      map.points.push_back(transformed(pose.T_map_scan, offset + p.cast<double>()));
      map.colours.push_back(colour);
    }
  }
  return map;
}

void write_map_ply(const std::string& path, const SceneMap& map) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << "ply\nformat binary_little_endian 1.0\ncomment spherenet_multiway map\nelement vertex " << map.points.size()
      << "\nproperty double x\nproperty double y\nproperty double z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (std::size_t k = 0; k < map.points.size(); ++k) {
    out.write(reinterpret_cast<const char*>(map.points[k].data()), 3 * sizeof(double));
    out.write(reinterpret_cast<const char*>(map.colours[k].data()), 3);
  }
  if (!out) throw InputError(path + ": cannot write");
}

void write_map_png(const std::string& path, const SceneResult& result, const SceneMap& map, int width) {
  const TopDown view = top_down(map.points, width);
  Image image(view.width, view.height);
  for (std::size_t k = 0; k < map.points.size(); ++k) {
    const Eigen::Vector2i px = view.pixel(map.points[k]);
    for (int d = 0; d < 4; ++d)  // 2 x 2 pixels: the voxelised map is sparse at this scale
      image.set(px.x() + d % 2, px.y() + d / 2, map.colours[k][0], map.colours[k][1], map.colours[k][2]);
  }
  for (const GraphEdge& e : result.edges) {
    const bool drawn = e.status == EdgeStatus::Kept || e.status == EdgeStatus::Inconsistent;
    if (!drawn || result.scans[e.i].component != 0 || result.scans[e.j].component != 0) continue;
    using Rgb = std::array<std::uint8_t, 3>;
    const Rgb colour = e.status != EdgeStatus::Kept ? Rgb{220, 0, 0} : e.corroborated ? Rgb{0, 90, 220} : Rgb{0, 0, 0};
    draw_line(image, view.pixel(map.scan_centres[e.i]), view.pixel(map.scan_centres[e.j]), colour);
  }
  for (std::size_t s = 0; s < map.scan_centres.size(); ++s) {
    if (result.scans[s].component != 0) continue;
    const Eigen::Vector2i c = view.pixel(map.scan_centres[s]);
    for (int d = 0; d < 49; ++d) image.set(c.x() + d % 7 - 3, c.y() + d / 7 - 3, 0, 0, 0);  // the scan's node
  }
  write_png(path, image);
}

}  // namespace spherenet
