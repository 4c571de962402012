// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/eval/datasets.hpp>
#include <spherenet/io/cloud_io.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace fs = std::filesystem;

namespace spherenet::eval {

int Dataset::fragment_index(const std::string& scene, int id) const {
  auto it = index_.find({scene, id});
  return it == index_.end() ? -1 : it->second;
}

int Dataset::add_fragment(Fragment f) {
  const auto key = std::make_pair(f.scene, f.id);
  auto it = index_.find(key);
  if (it != index_.end()) return it->second;
  fragments.push_back(std::move(f));
  index_[key] = int(fragments.size()) - 1;
  return int(fragments.size()) - 1;
}

std::vector<const GtPair*> Dataset::missing_pairs() const {
  std::vector<const GtPair*> out;
  for (const auto& p : pairs) {
    const int a = fragment_index(p.scene, p.source), b = fragment_index(p.scene, p.target);
    if (a < 0 || b < 0 || !fragments[a].exists || !fragments[b].exists) out.push_back(&p);
  }
  return out;
}

std::vector<LogEntry> read_log_file(const std::string& path, int rows) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path);
  std::vector<LogEntry> out;
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& why) { throw InputError(path + ":" + std::to_string(line_no) + ": " + why); };
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    LogEntry e;
    std::istringstream hs(line);
    if (!(hs >> e.i >> e.j >> e.n)) fail("expected a header 'i j N'");
    e.matrix.resize(rows, rows);
    for (int r = 0; r < rows; ++r) {
      if (!std::getline(in, line)) fail("file ends inside a matrix block");
      ++line_no;
      std::istringstream rs(line);
      for (int c = 0; c < rows; ++c)
        if (!(rs >> e.matrix(r, c))) fail("expected " + std::to_string(rows) + " numbers");
    }
    if (rows == 4) {
      const std::string problem = rigid_transform_problem(e.matrix);
      if (!problem.empty())
        fail("pair " + std::to_string(e.i) + " " + std::to_string(e.j) + ": not a rigid transform: " + problem);
    }
    out.push_back(std::move(e));
  }
  return out;
}

std::map<std::pair<int, int>, double> read_overlap_file(const std::string& path) {
  std::map<std::pair<int, int>, double> out;
  std::ifstream in(path);
  if (!in) return out;
  std::string line;
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    int i, j;
    double r;
    if (ss >> i >> j >> r) out[{i, j}] = r;
  }
  return out;
}

Points read_keypts_bin(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + path);
  float count_f = 0;
  in.read(reinterpret_cast<char*>(&count_f), sizeof(float));
  if (!in || !(count_f >= 0) || count_f > 1e8) throw InputError(path + ": bad keypoint count");
  const auto n = std::size_t(count_f);
  std::vector<float> xyz(n * 3);
  in.read(reinterpret_cast<char*>(xyz.data()), std::streamsize(xyz.size() * sizeof(float)));
  if (!in) throw InputError(path + ": truncated (expected " + std::to_string(n) + " keypoints)");
  Points pts(n);
  for (std::size_t k = 0; k < n; ++k) pts[k] = Point(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
  return pts;
}

Points read_keypoint_file(const std::string& path, const Points& cloud) {
  if (fs::path(path).extension() == ".bin") return read_keypts_bin(path);
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path);
  Points out;
  long long idx;
  while (in >> idx) {
    if (idx < 0 || idx >= static_cast<long long>(cloud.size()))
      throw InputError(path + ": keypoint index " + std::to_string(idx) + " out of range (cloud has " +
                       std::to_string(cloud.size()) + " points)");
    out.push_back(cloud[std::size_t(idx)]);
  }
  if (!in.eof()) throw InputError(path + ": expected one integer index per line");
  return out;
}

std::string find_keypoint_file(const std::string& dir, const std::string& scene, int id) {
  if (dir.empty()) return "";
  const std::string n = "cloud_bin_" + std::to_string(id);
  for (const fs::path& base : {fs::path(dir) / scene, fs::path(dir)})
    for (const std::string& name : {n + ".keypts.bin", n + "_keypoints.txt", n + "Keypoints.txt"})
      if (fs::exists(base / name)) return (base / name).string();
  return "";
}

namespace {

std::vector<std::string> subdirs(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory()) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Reads gt.log (+ gt.info, gt_overlap.log) of one scene folder into pairs; fragment files are named by
// `fragment_path(id)`.
template <typename PathFn>
void read_scene_logs(Dataset& ds, const fs::path& gt_dir, const std::string& benchmark, const std::string& scene,
                     PathFn fragment_path, const fs::path& keypoint_dir) {
  const auto log = read_log_file((gt_dir / "gt.log").string(), 4);
  if (log.empty()) ds.notes.push_back(scene + ": " + (gt_dir / "gt.log").string() + " lists no pairs");
  std::map<std::pair<int, int>, Matrix6d> infos;
  if (fs::exists(gt_dir / "gt.info")) {
    for (const auto& e : read_log_file((gt_dir / "gt.info").string(), 6)) infos[{e.i, e.j}] = e.matrix;
  } else {
    ds.notes.push_back(scene + ": no gt.info, official RR not defined for its pairs");
  }
  const auto overlap = read_overlap_file((gt_dir / "gt_overlap.log").string());
  for (const auto& e : log) {
    GtPair p;
    p.benchmark = benchmark;
    p.scene = scene;
    p.target = e.i;
    p.source = e.j;
    p.num_fragments = e.n;
    p.T_gt = e.matrix;
    auto it = infos.find({e.i, e.j});
    if (it != infos.end() && it->second(0, 0) > 0) {
      p.has_info = true;
      p.info = it->second;
    } else if (!infos.empty()) {
      ds.notes.push_back(scene + ": pair " + std::to_string(e.i) + " " + std::to_string(e.j) +
                         " has no usable gt.info block");
    }
    auto ov = overlap.find({e.i, e.j});
    if (ov != overlap.end()) p.overlap = ov->second;
    for (int id : {p.target, p.source}) {
      Fragment f;
      f.scene = scene;
      f.id = id;
      f.path = fragment_path(id);
      f.exists = fs::exists(f.path);
      f.keypoints_path = find_keypoint_file(keypoint_dir.string(), scene, id);
      ds.add_fragment(std::move(f));
    }
    ds.pairs.push_back(std::move(p));
  }
}

void note_missing(Dataset& ds) {
  for (const auto& f : ds.fragments)
    if (!f.exists) ds.notes.push_back("missing fragment: " + f.path);
}

}  // namespace

Dataset load_3dmatch(const std::string& root, const std::string& benchmark, const std::vector<std::string>& scenes,
                     const std::string& gt_root_dir, const std::string& keypoint_root) {
  if (benchmark != "3DMatch" && benchmark != "3DLoMatch")
    throw InputError("unknown benchmark '" + benchmark + "' (3DMatch or 3DLoMatch)");
  const fs::path gt_root = (gt_root_dir.empty() ? fs::path(root) / "gt_result" : fs::path(gt_root_dir)) / benchmark;
  if (!fs::is_directory(gt_root))
    throw InputError(gt_root.string() + ": not a folder (expected the official 3DMatch layout, gt_result/" + benchmark +
                     "/<scene>/gt.log)");
  Dataset ds;
  ds.name = benchmark;
  ds.root = root;
  const auto names = scenes.empty() ? subdirs(gt_root) : scenes;
  for (const auto& scene : names) {
    const fs::path gt_dir = gt_root / scene;
    if (!fs::exists(gt_dir / "gt.log")) throw InputError(gt_dir.string() + ": no gt.log");
    const fs::path frag_dir = fs::path(root) / "fragments" / scene;
    const fs::path kp_dir = keypoint_root.empty() ? fs::path(root) / "keypoints" : fs::path(keypoint_root);
    read_scene_logs(
        ds, gt_dir, benchmark, scene,
        [&](int id) { return (frag_dir / ("cloud_bin_" + std::to_string(id) + ".ply")).string(); },
        fs::is_directory(kp_dir) ? kp_dir : fs::path());
  }
  note_missing(ds);
  return ds;
}

Dataset load_eth(const std::string& root, const std::vector<std::string>& scenes) {
  if (!fs::is_directory(root)) throw InputError(root + ": not a folder");
  Dataset ds;
  ds.name = "ETH";
  ds.root = root;
  std::vector<std::string> names = scenes;
  if (names.empty())
    for (const auto& s : subdirs(root))
      if (fs::exists(fs::path(root) / s / "gt.log")) names.push_back(s);
  if (names.empty()) throw InputError(root + ": no <scene>/gt.log found (expected the ETH layout)");
  for (const auto& scene : names) {
    const fs::path dir = fs::path(root) / scene;
    if (!fs::exists(dir / "gt.log")) throw InputError(dir.string() + ": no gt.log");
    read_scene_logs(
        ds, dir, "ETH", scene, [&](int id) { return (dir / ("Hokuyo_" + std::to_string(id) + ".ply")).string(); },
        fs::path());
  }
  ds.notes.push_back("ETH: sensor origin assumed at (0,0,0) of each scan (only used by noise type 4)");
  note_missing(ds);
  return ds;
}

namespace {

Eigen::Matrix4d read_kitti_tr(const fs::path& calib) {
  std::ifstream in(calib);
  if (!in) throw InputError("cannot open " + calib.string());
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Tr:", 0) != 0) continue;
    std::istringstream ss(line.substr(3));
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        if (!(ss >> T(r, c))) throw InputError(calib.string() + ": malformed Tr line");
    return T;
  }
  throw InputError(calib.string() + ": no 'Tr:' line");
}

std::vector<Eigen::Matrix4d> read_kitti_poses(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("cannot open " + file.string());
  std::vector<Eigen::Matrix4d> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        if (!(ss >> T(r, c))) throw InputError(file.string() + ":" + std::to_string(line_no) + ": expected 12 numbers");
    out.push_back(T);
  }
  return out;
}

std::string kitti_sequence_name(int seq) {
  std::ostringstream sn;
  sn << std::setw(2) << std::setfill('0') << seq;
  return sn.str();
}

/// Velodyne-to-world poses of one sequence (world = the first camera frame): camera poses times Tr.
std::vector<Eigen::Matrix4d> kitti_velodyne_poses(const std::string& root, const std::string& scene) {
  const fs::path pose_file = fs::path(root) / "poses" / (scene + ".txt");
  if (!fs::exists(pose_file)) throw InputError(pose_file.string() + ": missing (KITTI odometry poses)");
  const Eigen::Matrix4d Tr = read_kitti_tr(fs::path(root) / "sequences" / scene / "calib.txt");
  std::vector<Eigen::Matrix4d> P;
  for (const auto& Tc : read_kitti_poses(pose_file)) P.push_back(Tc * Tr);
  return P;
}

/// Adds the pair (target a, source b) of a sequence and its two scans.
void add_kitti_pair(Dataset& ds, const std::string& root, const std::string& scene,
                    const std::vector<Eigen::Matrix4d>& P, int a, int b) {
  GtPair p;
  p.benchmark = "KITTI";
  p.scene = scene;
  p.target = a;
  p.source = b;
  p.num_fragments = static_cast<int>(P.size());
  p.T_gt = P[static_cast<std::size_t>(a)].inverse() * P[static_cast<std::size_t>(b)];
  ds.pairs.push_back(p);
  for (int id : {a, b}) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.bin", id);
    Fragment f;
    f.scene = scene;
    f.id = id;
    f.path = (fs::path(root) / "sequences" / scene / "velodyne" / name).string();
    f.exists = fs::exists(f.path);
    ds.add_fragment(std::move(f));
  }
}

double sensor_distance(const std::vector<Eigen::Matrix4d>& P, int a, int b) {
  return (P[static_cast<std::size_t>(a)].topRightCorner<3, 1>() - P[static_cast<std::size_t>(b)].topRightCorner<3, 1>())
      .norm();
}

// The pairs that choose(P, add) picks in each sequence (add(a, b) adds one), as a Dataset.
template <typename Choose>
Dataset kitti_dataset(const std::string& root, const std::vector<int>& sequences, Choose choose) {
  Dataset ds;
  ds.name = "KITTI";
  ds.root = root;
  for (int seq : sequences) {
    const std::string scene = kitti_sequence_name(seq);
    const std::vector<Eigen::Matrix4d> P = kitti_velodyne_poses(root, scene);
    choose(P, [&](int a, int b) { add_kitti_pair(ds, root, scene, P, a, b); });
  }
  note_missing(ds);
  return ds;
}

}  // namespace

Dataset load_kitti(const std::string& root, const std::vector<int>& sequences, double min_distance) {
  return kitti_dataset(root, sequences, [&](const std::vector<Eigen::Matrix4d>& P, auto add) {
    const int n = static_cast<int>(P.size());
    int a = 0;
    while (a < n) {
      int far = -1;
      for (int k = a; k < std::min(n, a + 100); ++k)
        if (sensor_distance(P, a, k) > min_distance) {
          far = k;
          break;
        }
      if (far < 0) {
        ++a;
        continue;
      }
      const int b = far - 1;
      if (b > a) add(a, b);
      a = b + 1;
    }
  });
}

Dataset load_kitti_span(const std::string& root, const std::vector<int>& sequences, double min_distance,
                        double max_distance, int stride) {
  if (!(min_distance >= 0.0 && max_distance >= min_distance) || stride < 1)
    throw InputError("KITTI pair span: need 0 <= min <= max distance and stride >= 1");
  return kitti_dataset(root, sequences, [&](const std::vector<Eigen::Matrix4d>& P, auto add) {
    const int n = static_cast<int>(P.size());
    for (int a = 0; a < n; a += stride)
      for (int b = a + 1; b < n; ++b) {
        const double d = sensor_distance(P, a, b);
        if (d >= min_distance && d <= max_distance) add(a, b);
      }
  });
}

std::vector<int> kitti_sequences_in(const std::string& root) {
  std::vector<int> out;
  const fs::path poses = fs::path(root) / "poses";
  if (!fs::is_directory(poses)) return out;
  for (const auto& e : fs::directory_iterator(poses)) {
    const std::string stem = e.path().stem().string();
    if (e.path().extension() != ".txt" || stem.size() != 2 || !std::isdigit(static_cast<unsigned char>(stem[0])) ||
        !std::isdigit(static_cast<unsigned char>(stem[1])))
      continue;
    if (fs::is_directory(fs::path(root) / "sequences" / stem)) out.push_back(std::stoi(stem));
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace spherenet::eval
