// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Indoor RGB-D dataset writer in the official 3DMatch benchmark layout:
//   <out>/fragments/<scene>/cloud_bin_N.ply            fused fragments, each in its first camera's frame
//   <out>/gt_result/3DMatch/<scene>/gt.log|gt.info|gt_overlap.log     pairs with overlap >= match_overlap
//   <out>/gt_result/3DLoMatch/<scene>/gt.log|gt.info|gt_overlap.log   pairs in [min_overlap, match_overlap)
//   <out>/poses/<scene>.log                            T_world_fragment per fragment (`i i N` + 4x4)
//   <out>/manifest.json                                every parameter, the seed, per-scene statistics
// With `part` set, only the scenes of that part, under <out>/part-<k>-of-<N>/ (dataset_parts.hpp).
#include <spherenet/synth/dataset_parts.hpp>
#include <spherenet/synth/fusion.hpp>
#include <spherenet/synth/indoor_scene.hpp>
#include <spherenet/synth/overlap.hpp>
#include <spherenet/synth/preview.hpp>
#include <spherenet/synth/sensor.hpp>
#include <spherenet/synth/trajectory.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace spherenet::synth {

struct IndoorDatasetConfig {
  std::string out_dir;  ///< required; created if missing
  int scenes = 1;
  int fragments_per_scene = 50;
  std::uint64_t seed = 0;                     ///< everything derives from it; output independent of the thread count
  std::string scene_prefix = "synth-indoor";  ///< scene k is named <prefix>-<kkk>
  std::vector<std::string> mesh_paths;        ///< real meshes placed as objects (empty: primitives only)
  std::string preview_png;  ///< if set, a top-down preview per scene (<stem>-<scene>.png when scenes > 1)
  IndoorSceneConfig scene;
  TrajectoryConfig trajectory;
  CameraIntrinsics camera;
  DepthSensorConfig sensor;
  FusionConfig fusion;
  OverlapConfig overlap;
  PreviewConfig preview;
  DatasetPart part;       ///< a job array's part: scenes s with s % count == index, in <out>/part-<k>-of-<N>
  void validate() const;  ///< throws InputError
};

struct SceneStats {
  std::string name;
  int fragments = 0;
  std::size_t min_points = 0, max_points = 0;
  double mean_points = 0;
  double mean_extent = 0;   ///< mean over fragments of the largest bounding-box side, m
  double mean_spacing = 0;  ///< mean nearest-neighbour distance on a sample, m
  int pairs_3dmatch = 0, pairs_3dlomatch = 0;
  int consecutive_3dmatch = 0;  ///< of which |i - j| == 1
  double seconds_render = 0, seconds_gt = 0;
  std::map<std::string, int> objects;
};

/// Progress callback (one line per scene / fragment); defaults to nothing.
using ProgressFn = std::function<void(const std::string&)>;

/// Generates and writes the whole dataset (or its part); returns per-scene statistics (also in the manifest).
std::vector<SceneStats> generate_indoor_dataset(const IndoorDatasetConfig& config, const ProgressFn& progress = {});

/// Writers for the benchmark text files (exposed for tests and other generators).
void write_gt_log(const std::string& path, const std::vector<PairGt>& pairs, int num_fragments);
void write_gt_info(const std::string& path, const std::vector<PairGt>& pairs, int num_fragments);
void write_gt_overlap(const std::string& path, const std::vector<PairGt>& pairs);

}  // namespace spherenet::synth
