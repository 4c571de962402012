// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Outdoor LiDAR dataset writer in the KITTI odometry layout (the one eval::load_kitti reads):
//   <out>/sequences/<SS>/velodyne/NNNNNN.bin   float32 x y z reflectance per point, velodyne frame
//   <out>/sequences/<SS>/calib.txt             P0..P3 (3x4 projections) and Tr (velodyne -> camera 0)
//   <out>/sequences/<SS>/times.txt             scan time stamps, s
//   <out>/sequences/<SS>/pairs.txt             "a b distance": the 10 m test pairs (same rule as load_kitti)
//   <out>/poses/<SS>.txt                       3x4 row-major T_world_cam0 per scan, world = first scan's camera 0
//   <out>/manifest.json                        every parameter, the seed, per-sequence statistics
// With `part` set, only the sequences of that part, under <out>/part-<k>-of-<N>/ (dataset_parts.hpp).
#include <spherenet/synth/dataset_parts.hpp>
#include <spherenet/synth/lidar.hpp>
#include <spherenet/synth/outdoor_drive.hpp>
#include <spherenet/synth/outdoor_scene.hpp>
#include <spherenet/synth/preview.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace spherenet::synth {

struct OutdoorDatasetConfig {
  std::string out_dir;          ///< required; created if missing
  int sequences = 1;            ///< number of sequences (independent scenes)
  int first_sequence = 0;       ///< sequence k is named %02d of first_sequence + k
  int scans = 200;              ///< scans per sequence
  std::uint64_t seed = 0;       ///< everything derives from it; output independent of the thread count
  double pair_distance = 10.0;  ///< m, test-pair rule of the KITTI protocol (see kitti_test_pairs)
  std::string preview_png;      ///< top-down preview per sequence (<stem>-<SS>.png when sequences > 1)
  OutdoorSceneConfig scene;
  OutdoorDriveConfig drive;
  LidarConfig lidar;
  PreviewConfig preview;
  DatasetPart part;       ///< a job array's part: sequences q with q % count == index, in <out>/part-<k>-of-<N>
  void validate() const;  ///< throws InputError
};

struct SequenceStats {
  std::string name;
  int scans = 0;
  std::size_t min_points = 0, max_points = 0;
  double mean_points = 0;
  double mean_range = 0, max_range = 0;  ///< over all points, m
  double route_length = 0;               ///< m driven
  int pairs = 0;                         ///< test pairs
  double mean_pair_distance = 0;         ///< m
  int shapes = 0;
  double seconds = 0;
  std::map<std::string, int> objects;
};

/// Progress callback (one line per sequence / block of scans).
using OutdoorProgressFn = std::function<void(const std::string&)>;

/// One sequence before scanning: its scene and the sensor poses T_world_velodyne (world = the scene frame, z up).
struct OutdoorSequence {
  std::string name;        ///< "%02d"
  std::uint64_t seed = 0;  ///< the sequence's seed (scans use mix_seed(seed, 100 + k))
  OutdoorScene scene;
  Poses T_world_velo;
};
/// Sequence k (0-based) of the dataset, exactly as generate_outdoor_dataset makes it.
OutdoorSequence plan_outdoor_sequence(const OutdoorDatasetConfig& config, int k);

/// Generates and writes the whole dataset; returns per-sequence statistics (also in the manifest).
std::vector<SequenceStats> generate_outdoor_dataset(const OutdoorDatasetConfig& config,
                                                    const OutdoorProgressFn& progress = {});

/// KITTI-like calibration: velodyne -> camera 0 (camera x right, y down, z forward; a small tilt and offset).
Eigen::Isometry3d kitti_T_cam_velo();

/// Test pairs of the common KITTI protocol (FCGF / D3Feat, as in eval::load_kitti): from scan a, b = (first scan
/// in a..a+99 farther than min_distance from a) - 1, then continue from b + 1. Positions are sensor positions.
std::vector<std::pair<int, int>> kitti_test_pairs(
    const std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>>& positions, double min_distance);

/// float32 x y z reflectance, little endian (KITTI .bin). Throws InputError if the file cannot be written.
void write_kitti_bin(const std::string& path, const Points& points, const std::vector<float>& intensity);

}  // namespace spherenet::synth
