// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Benchmark datasets in their official layouts. A Dataset is a list of fragments (clouds on disk) and
// a list of ground-truth pairs. Pair convention everywhere: T_gt maps the SOURCE fragment into the
// TARGET fragment's frame; for gt.log entries "i j N" the target is i and the source is j.
//
// Layouts read:
//   3DMatch / 3DLoMatch:  <root>/fragments/<scene>/cloud_bin_N.ply
//                         <root>/gt_result/<bench>/<scene>/{gt.log, gt.info[, gt_overlap.log]}
//                         optional official keypoints in <root>/keypoints/<scene>/ (or another folder):
//                         cloud_bin_N.keypts.bin (positions), cloud_bin_N_keypoints.txt or
//                         cloud_bin_NKeypoints.txt (0-based point indices, one per line; 3DSmoothNet/YOHO)
//   ETH:                  <root>/<scene>/Hokuyo_N.ply + <root>/<scene>/gt.log (same gt.log format)
//   KITTI odometry:       <root>/sequences/<SS>/velodyne/NNNNNN.bin, <root>/sequences/<SS>/calib.txt,
//                         <root>/poses/<SS>.txt; test pairs of sequences 8-10 (see load_kitti).
#include <spherenet/eval/metrics.hpp>
#include <spherenet/types.hpp>

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

namespace spherenet::eval {

struct Fragment {
  std::string scene;
  int id = -1;
  std::string path;  ///< cloud file
  bool exists = false;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< sensor position in the fragment's frame (noise 4)
  std::string keypoints_path;                        ///< official keypoint file if present, else empty
};

struct GtPair {
  std::string benchmark;  ///< "3DMatch", "3DLoMatch", "KITTI", "ETH"
  std::string scene;
  int target = -1;                                     ///< i
  int source = -1;                                     ///< j
  int num_fragments = 0;                               ///< N of the gt.log header
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();  ///< maps source into target
  bool has_info = false;
  Matrix6d info = Matrix6d::Zero();
  double overlap = -1.0;  ///< < 0: unknown
  bool consecutive() const { return source - target <= 1; }
};

struct Dataset {
  std::string name;
  std::string root;
  std::vector<Fragment> fragments;  ///< every fragment referenced by a pair (sorted by scene, id)
  std::vector<GtPair> pairs;        ///< in file order, scene by scene
  std::vector<std::string> notes;   ///< things the user should know (missing files, ...)

  /// Index into `fragments`; -1 if absent.
  int fragment_index(const std::string& scene, int id) const;
  /// Pairs whose source or target fragment file is missing.
  std::vector<const GtPair*> missing_pairs() const;
  /// Adds a fragment unless (scene, id) is already there; returns its index.
  int add_fragment(Fragment f);

 private:
  std::map<std::pair<std::string, int>, int> index_;
};

/// One gt.log entry (also the format of gt.info headers).
struct LogEntry {
  int i = -1, j = -1, n = 0;
  Eigen::MatrixXd matrix;  ///< 4x4 for gt.log, 6x6 for gt.info
};
/// Reads blocks of "i j N" + rows x rows numbers. Throws InputError naming the file and line.
std::vector<LogEntry> read_log_file(const std::string& path, int rows);
/// gt_overlap.log: CSV "i,j,ratio"; missing file -> empty map.
std::map<std::pair<int, int>, double> read_overlap_file(const std::string& path);

/// Official 3DMatch keypoint file (*.keypts.bin): float32 count, then count x (x, y, z) float32.
Points read_keypts_bin(const std::string& path);

/// Keypoints of a fragment from `path`: a .bin holds positions (read_keypts_bin), a .txt holds 0-based
/// indices into `cloud`. Throws InputError for a malformed file or an index out of range.
Points read_keypoint_file(const std::string& path, const Points& cloud);

/// The keypoint file of fragment `id` in `dir` (or dir/<scene>), empty if none.
std::string find_keypoint_file(const std::string& dir, const std::string& scene, int id);

/// benchmark: "3DMatch" or "3DLoMatch". scenes: empty = every folder under gt_result/<benchmark>.
/// Throws InputError if the layout is not there. Missing fragments are kept (exists = false) and noted.
/// gt_root: folder holding <benchmark>/<scene>/gt.log (default: <root>/gt_result), e.g. the shared
/// 3dmatch_benchmark_gt folder, which also has gt_overlap.log. keypoint_root: where official keypoint
/// files are looked up (default: <root>/keypoints).
Dataset load_3dmatch(const std::string& root, const std::string& benchmark, const std::vector<std::string>& scenes = {},
                     const std::string& gt_root = "", const std::string& keypoint_root = "");

/// ETH (gazebo_summer, gazebo_winter, wood_summer, wood_autumn by default when scenes is empty: every
/// sub-folder that has a gt.log). No gt.info: the official RR is not defined there (FMR is the metric).
Dataset load_eth(const std::string& root, const std::vector<std::string>& scenes = {});

/// KITTI odometry test pairs: for each sequence, poses in the velodyne frame (poses.txt are camera-0
/// poses; T_world_velo = T_cam * Tr from calib.txt, with the
/// first camera frame as world), pairs chosen like the common FCGF/D3Feat protocol:
/// from frame a, b = (first frame in a..a+99 farther than min_distance from a) - 1, then continue from
/// b + 1. T_gt = inv(P_a) * P_b maps scan b (source) into scan a (target); it is refined by ICP in the
/// runner (the pose files are too coarse), see BenchmarkConfig::kitti_refine_icp.
Dataset load_kitti(const std::string& root, const std::vector<int>& sequences = {8, 9, 10}, double min_distance = 10.0);

/// KITTI-layout pairs for training: for every `stride`-th scan a, every later scan b whose sensor lies
/// min_distance..max_distance (m) from a's; T_gt from the pose files as they are (exact for spherenet_synth;
/// real KITTI poses are coarse, see load_kitti).
Dataset load_kitti_span(const std::string& root, const std::vector<int>& sequences, double min_distance,
                        double max_distance, int stride = 1);

/// The sequence numbers under <root> that have poses/SS.txt and sequences/SS/ (sorted; empty if none).
std::vector<int> kitti_sequences_in(const std::string& root);

}  // namespace spherenet::eval
