// SPDX-License-Identifier: BSD-3-Clause
// Outdoor dataset writer: scene -> drive -> one LiDAR revolution per pose -> KITTI odometry files.
#include <spherenet/synth/kitti_writer.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/png.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include "dataset_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

namespace spherenet::synth {

void OutdoorDatasetConfig::validate() const {
  if (out_dir.empty()) throw InputError("dataset: an output directory is required");
  if (sequences < 1 || sequences > 100) throw InputError("dataset: sequences must be in [1, 100]");
  if (first_sequence < 0 || first_sequence + sequences > 100)
    throw InputError("dataset: sequence numbers must stay in [0, 99] (two digits)");
  if (scans < 2 || scans > 100000) throw InputError("dataset: scans per sequence must be in [2, 100000]");
  if (!(pair_distance > 0 && pair_distance < 1000)) throw InputError("dataset: pair distance must be in (0, 1000) m");
  scene.validate();
  drive.validate();
  lidar.validate();
  preview.validate();
  part.validate("dataset");
}

Eigen::Isometry3d kitti_T_cam_velo() {
  // velodyne (x fwd, y left, z up) -> camera (x right, y down, z fwd), with a small mounting tilt and the offset
  // of KITTI's rig (camera ~27 cm in front of / 8 cm below the velodyne).
  Eigen::Matrix3d axes;
  axes << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(0.4 * M_PI / 180, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd(-0.3 * M_PI / 180, Eigen::Vector3d::UnitY()))
                                   .toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = tilt * axes;
  T.translation() = Eigen::Vector3d(-0.004, -0.076, -0.272);
  return T;
}

std::vector<std::pair<int, int>> kitti_test_pairs(
    const std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>>& pos, double min_distance) {
  std::vector<std::pair<int, int>> out;
  const int n = static_cast<int>(pos.size());
  int a = 0;
  while (a < n) {
    int far = -1;
    for (int k = a; k < std::min(n, a + 100); ++k)
      if ((pos[a] - pos[k]).norm() > min_distance) {
        far = k;
        break;
      }
    if (far < 0) {
      ++a;
      continue;
    }
    const int b = far - 1;
    if (b > a) out.emplace_back(a, b);
    a = b + 1;
  }
  return out;
}

void write_kitti_bin(const std::string& path, const Points& pts, const std::vector<float>& inten) {
  if (inten.size() != pts.size()) throw std::logic_error("write_kitti_bin: intensity count differs");
  std::vector<float> buf(4 * pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    buf[4 * i] = pts[i].x();
    buf[4 * i + 1] = pts[i].y();
    buf[4 * i + 2] = pts[i].z();
    buf[4 * i + 3] = inten[i];
  }
  std::ofstream os(path, std::ios::binary);
  if (!os) throw InputError("cannot write '" + path + "'");
  // KITTI files are little endian; so is every platform this builds on (checked below).
  static_assert(sizeof(float) == 4, "float32 expected");
  const std::uint16_t probe = 1;
  if (*reinterpret_cast<const std::uint8_t*>(&probe) != 1) throw std::logic_error("big-endian hosts are not supported");
  os.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size() * sizeof(float)));
  if (!os) throw InputError("write failed: '" + path + "'");
}

namespace {

namespace fs = std::filesystem;

void write_3x4(std::ofstream& os, const Eigen::Matrix<double, 3, 4>& M) {
  char buf[40];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof buf, "%s%.9e", (r || c) ? " " : "", M(r, c));
      os << buf;
    }
  os << "\n";
}

void write_calib(const fs::path& p) {
  // KITTI odometry camera numbers (sequences 00-02): rectified focal length, principal point, stereo baselines.
  const double f = 718.856, cx = 607.1928, cy = 185.2157;
  const double tx[4][3] = {
      {0, 0, 0}, {-386.1448, 0, 0}, {45.38225, -0.1130887, 3.779761e-3}, {-337.2877, 2.369057, 4.915215e-3}};
  std::ofstream os = open_output(p);
  for (int k = 0; k < 4; ++k) {
    Eigen::Matrix<double, 3, 4> P;
    P << f, 0, cx, tx[k][0], 0, f, cy, tx[k][1], 0, 0, 1, tx[k][2];
    os << "P" << k << ": ";
    write_3x4(os, P);
  }
  os << "Tr: ";
  write_3x4(os, kitti_T_cam_velo().matrix().topRows<3>());
}

// Top-down height map: per pixel the highest point above the terrain; ground grey, objects coloured by height,
// the driven path in black.
class Preview {
 public:
  Preview(const OutdoorScene& sc, const Poses& poses, const PreviewConfig& pc, double reach) : sc_(sc) {
    for (const auto& T : poses) {
      x0_ = std::min(x0_, T.translation().x() - reach);
      x1_ = std::max(x1_, T.translation().x() + reach);
      y0_ = std::min(y0_, T.translation().y() - reach);
      y1_ = std::max(y1_, T.translation().y() + reach);
    }
    scale_ = (pc.max_side - 1) / std::max(x1_ - x0_, y1_ - y0_);
    W_ = static_cast<int>((x1_ - x0_) * scale_) + 1;
    H_ = static_cast<int>((y1_ - y0_) * scale_) + 1;
    top_.assign(static_cast<std::size_t>(W_) * H_, -1e30f);
  }
  bool pixel(const Eigen::Vector3d& w, int& u, int& v) const {
    u = static_cast<int>((w.x() - x0_) * scale_);
    v = H_ - 1 - static_cast<int>((w.y() - y0_) * scale_);
    return u >= 0 && v >= 0 && u < W_ && v < H_;
  }
  void add(const Points& pts, const Eigen::Isometry3d& T) {
    for (const auto& p : pts) {
      const Eigen::Vector3d w = T * p.cast<double>();
      int u, v;
      if (!pixel(w, u, v)) continue;
      float& t = top_[static_cast<std::size_t>(v) * W_ + u];
      t = std::max(t, static_cast<float>(w.z() - sc_.terrain(w.x(), w.y())));
    }
  }
  void write(const std::string& path, const Poses& poses) const {
    Image img(W_, H_, 255, 255, 255);
    for (int v = 0; v < H_; ++v)
      for (int u = 0; u < W_; ++u) {
        const float h = top_[static_cast<std::size_t>(v) * W_ + u];
        if (h < -1e29f) continue;
        if (h < 0.3f) {
          img.set(u, v, 170, 170, 170);
          continue;
        }
        const double k = std::min(1.0, (h - 0.3) / 10.0);  // blue (low) -> red (high)
        img.set(u, v, static_cast<std::uint8_t>(40 + 215 * k),
                static_cast<std::uint8_t>(90 + 100 * (1 - std::fabs(2 * k - 1))),
                static_cast<std::uint8_t>(40 + 215 * (1 - k)));
      }
    for (const auto& T : poses) {
      int u, v;
      if (!pixel(T.translation(), u, v)) continue;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) img.set(u + du, v + dv, 0, 0, 0);
    }
    write_png(path, img);
  }

 private:
  const OutdoorScene& sc_;
  double x0_ = 1e30, y0_ = 1e30, x1_ = -1e30, y1_ = -1e30, scale_ = 1;
  int W_ = 1, H_ = 1;
  std::vector<float> top_;
};

void write_manifest(const OutdoorDatasetConfig& c, const std::vector<SequenceStats>& stats, const fs::path& root) {
  std::ofstream os = open_output(root / "manifest.json");
  os.precision(10);
  const auto& s = c.scene;
  const auto& d = c.drive;
  const auto& l = c.lidar;
  os << "{\n  \"generator\": \"spherenet_synth outdoor\",\n  \"layout\": \"KITTI odometry "
        "(sequences/SS/velodyne/NNNNNN.bin, sequences/SS/calib.txt, poses/SS.txt)\",\n"
     << "  \"seed\": " << c.seed << ",\n  \"sequences\": " << c.sequences
     << ",\n  \"first_sequence\": " << c.first_sequence << ",\n  \"scans\": " << c.scans
     << ",\n  \"pair_distance\": " << c.pair_distance << ",\n"
     << "  \"scene\": {\"min_block\": " << s.min_block << ", \"max_block\": " << s.max_block
     << ", \"road_width\": " << s.road_width << ", \"sidewalk_width\": " << s.sidewalk_width
     << ", \"curb_height\": " << s.curb_height << ", \"slope\": " << s.slope
     << ", \"turn_probability\": " << s.turn_probability << ", \"building_probability\": " << s.building_probability
     << ", \"min_building_height\": " << s.min_building_height << ", \"max_building_height\": " << s.max_building_height
     << ", \"car_density\": " << s.car_density << ", \"tree_spacing\": " << s.tree_spacing
     << ", \"pole_spacing\": " << s.pole_spacing << ", \"ground_resolution\": " << s.ground_resolution << "},\n"
     << "  \"drive\": {\"speed\": " << d.speed << ", \"speed_variation\": " << d.speed_variation
     << ", \"scan_rate\": " << d.scan_rate << ", \"lane_offset\": " << d.lane_offset
     << ", \"sensor_height\": " << d.sensor_height << ", \"turn_radius\": " << d.turn_radius << "},\n"
     << "  \"lidar\": {\"beams\": " << l.elevations_deg.size() << ", \"elevations_deg\": [";
  for (std::size_t i = 0; i < l.elevations_deg.size(); ++i) os << (i ? ", " : "") << l.elevations_deg[i];
  os << "], \"azimuth_steps\": " << l.azimuth_steps << ", \"min_range\": " << l.min_range
     << ", \"max_range\": " << l.max_range << ", \"range_sigma\": " << l.range_sigma
     << ", \"max_incidence_deg\": " << l.max_incidence_deg << ", \"reference_range\": " << l.reference_range
     << ", \"signal_min\": " << l.signal_min << ", \"signal_full\": " << l.signal_full
     << ", \"random_dropout\": " << l.random_dropout << ", \"intensity_sigma\": " << l.intensity_sigma
     << ", \"noise\": " << (l.noise ? "true" : "false")
     << ", \"motion_distortion\": false},\n  \"sequence_stats\": [\n";
  for (std::size_t i = 0; i < stats.size(); ++i) {
    const auto& st = stats[i];
    os << "    {\"name\": " << json_quoted(st.name) << ", \"scans\": " << st.scans
       << ", \"min_points\": " << st.min_points << ", \"mean_points\": " << st.mean_points
       << ", \"max_points\": " << st.max_points << ", \"mean_range_m\": " << st.mean_range
       << ", \"max_range_m\": " << st.max_range << ", \"route_length_m\": " << st.route_length
       << ", \"pairs\": " << st.pairs << ", \"mean_pair_distance_m\": " << st.mean_pair_distance
       << ", \"shapes\": " << st.shapes << ", \"objects\": {";
    bool first = true;
    for (const auto& kv : st.objects) {
      os << (first ? "" : ", ") << json_quoted(kv.first) << ": " << kv.second;
      first = false;
    }
    os << "}}" << (i + 1 < stats.size() ? "," : "") << "\n";
  }
  os << "  ]\n}\n";
}

}  // namespace

OutdoorSequence plan_outdoor_sequence(const OutdoorDatasetConfig& c, int k) {
  c.validate();
  if (k < 0 || k >= c.sequences) throw InputError("sequence index out of range");
  OutdoorSequence s;
  char nb[8];
  std::snprintf(nb, sizeof nb, "%02d", c.first_sequence + k);
  s.name = nb;
  s.seed = mix_seed(c.seed, static_cast<std::uint64_t>(c.first_sequence + k));
  s.scene = generate_outdoor_scene(c.scene, required_route_length(c.drive, c.scans), mix_seed(s.seed, 0));
  s.T_world_velo = generate_drive(s.scene, c.drive, c.scans, mix_seed(s.seed, 1));
  return s;
}

namespace {

using Positions = std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>>;

// Scans one after another, each parallel inside: deterministic and memory-light. Writes velodyne/NNNNNN.bin,
// fills the point and range statistics and feeds the preview.
void scan_sequence(const OutdoorDatasetConfig& c, const OutdoorSequence& seq, const fs::path& velo_dir,
                   Preview* preview, const DatasetOutput& out, SequenceStats& st) {
  Stopwatch sw;
  st.min_points = ~std::size_t{0};
  double range_sum = 0;
  std::size_t range_n = 0;
  for (int k = 0; k < c.scans; ++k) {
    const LidarScan scan = scan_lidar(seq.scene.geometry, seq.scene.reflectance, seq.T_world_velo[k], c.lidar,
                                      mix_seed(seq.seed, 100 + k));
    char fn[32];
    std::snprintf(fn, sizeof fn, "%06d.bin", k);
    write_kitti_bin((velo_dir / fn).string(), scan.points, scan.intensity);
    st.min_points = std::min(st.min_points, scan.points.size());
    st.max_points = std::max(st.max_points, scan.points.size());
    st.mean_points += static_cast<double>(scan.points.size()) / c.scans;
    for (const auto& p : scan.points) {
      const double r = p.norm();
      range_sum += r;
      st.max_range = std::max(st.max_range, r);
    }
    range_n += scan.points.size();
    if (preview) preview->add(scan.points, seq.T_world_velo[k]);
    if ((k + 1) % 10 == 0 || k + 1 == c.scans)
      out.say("  sequence " + st.name + ": scan " + std::to_string(k + 1) + "/" + std::to_string(c.scans) + ", " +
              std::to_string(scan.points.size()) + " points, " + std::to_string(static_cast<int>(sw.seconds())) + " s");
  }
  st.mean_range = range_n ? range_sum / range_n : 0;
}

// poses/SS.txt: camera 0 in the world of the first scan's camera 0. Returns the sensor positions and adds up
// the route length.
Positions write_poses(const OutdoorSequence& seq, const fs::path& path, SequenceStats& st) {
  const Eigen::Isometry3d Tr = kitti_T_cam_velo();
  const Poses& T_w_velo = seq.T_world_velo;
  const Eigen::Isometry3d T_w_cam0 = T_w_velo[0] * Tr.inverse();
  Positions pos;
  std::ofstream os = open_output(path);
  for (std::size_t k = 0; k < T_w_velo.size(); ++k) {
    const Eigen::Isometry3d P = T_w_cam0.inverse() * T_w_velo[k] * Tr.inverse();
    write_3x4(os, P.matrix().topRows<3>());
    pos.push_back(T_w_velo[k].translation());
    if (k) st.route_length += (pos[k] - pos[k - 1]).norm();
  }
  return pos;
}

void write_times(const OutdoorDatasetConfig& c, const fs::path& path) {
  std::ofstream os = open_output(path);
  char buf[32];
  for (int k = 0; k < c.scans; ++k) {
    std::snprintf(buf, sizeof buf, "%e\n", k / c.drive.scan_rate);
    os << buf;
  }
}

void write_test_pairs(const Positions& pos, double pair_distance, const fs::path& path, SequenceStats& st) {
  const auto pairs = kitti_test_pairs(pos, pair_distance);
  std::ofstream os = open_output(path);
  char buf[64];
  for (const auto& [a, b] : pairs) {
    const double dist = (pos[a] - pos[b]).norm();
    st.mean_pair_distance += dist / pairs.size();
    std::snprintf(buf, sizeof buf, "%d %d %.3f\n", a, b, dist);
    os << buf;
  }
  st.pairs = static_cast<int>(pairs.size());
}

SequenceStats generate_sequence(const OutdoorDatasetConfig& c, int q, const DatasetOutput& out) {
  Stopwatch sw;
  const OutdoorSequence seq = plan_outdoor_sequence(c, q);
  SequenceStats st;
  st.name = seq.name;
  st.scans = c.scans;
  st.shapes = static_cast<int>(seq.scene.geometry.size());
  st.objects = seq.scene.counts;
  out.say("sequence " + st.name + ": " + std::to_string(st.shapes) + " shapes, block pitch " +
          std::to_string(static_cast<int>(seq.scene.pitch)) + " m, " + std::to_string(c.scans) + " scans");
  const fs::path seq_dir = fs::path("sequences") / st.name;
  const fs::path velo_dir = out.folder(seq_dir / "velodyne"), pose_dir = out.folder("poses");
  std::unique_ptr<Preview> preview;
  if (!c.preview_png.empty())
    preview = std::make_unique<Preview>(seq.scene, seq.T_world_velo, c.preview, 0.6 * c.lidar.max_range);
  scan_sequence(c, seq, velo_dir, preview.get(), out, st);
  const Positions pos = write_poses(seq, pose_dir / (st.name + ".txt"), st);
  write_calib(out.root() / seq_dir / "calib.txt");
  write_times(c, out.root() / seq_dir / "times.txt");
  write_test_pairs(pos, c.pair_distance, out.root() / seq_dir / "pairs.txt", st);
  if (preview) {
    const std::string path = DatasetOutput::preview_path(c.preview_png, c.sequences, st.name);
    preview->write(path, seq.T_world_velo);
    out.say("sequence " + st.name + ": preview " + path);
  }
  st.seconds = sw.seconds();
  out.say("sequence " + st.name + ": " + std::to_string(st.pairs) + " test pairs, " +
          std::to_string(static_cast<int>(st.route_length)) + " m driven, " +
          std::to_string(static_cast<int>(st.seconds)) + " s");
  return st;
}

}  // namespace

std::vector<SequenceStats> generate_outdoor_dataset(const OutdoorDatasetConfig& c, const OutdoorProgressFn& progress) {
  c.validate();
  const DatasetOutput out(part_root(c.out_dir, c.part), progress);
  Stopwatch total;
  std::vector<SequenceStats> all;
  for (int q = 0; q < c.sequences; ++q)
    if (c.part.contains(q)) all.push_back(generate_sequence(c, q, out));  // sequence q: seed and name from q alone
  out.folder("");  // a part without sequences has made no folder yet
  write_manifest(c, all, out.root());
  out.say("done in " + std::to_string(static_cast<int>(total.seconds())) + " s");
  return all;
}

}  // namespace spherenet::synth
