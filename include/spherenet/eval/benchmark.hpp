// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The benchmark runner: the paper's evaluation (SPHERENET_NOTES.md, "Evaluation protocol") on datasets in
// their official layouts. For each method x keypoint count x noise level, every fragment is described
// once (in memory; optionally on disk under cache_dir), every GT pair is aligned through the same
// keypoints / mutual matching / RANSAC of the Registrar, and the metrics are computed per pair.
//
// Every method goes through the same Registrar, so SCNN and FPFH share keypoint sampling, matching
// and the estimator (registrar.estimator: MAC or RANSAC); only the descriptor differs (FPFH keypoints come from
// its 5 cm surface, see FpfhConfig).
#include <spherenet/eval/datasets.hpp>
#include <spherenet/eval/metrics.hpp>
#include <spherenet/eval/noise.hpp>
#include <spherenet/registration/registrar.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace spherenet::eval {

struct MethodSpec {
  DescriptorKind kind = DescriptorKind::Fpfh;
  std::string model_path;  ///< SCNN only; empty = the bundled default model
  std::string label;       ///< "fpfh", "scnn", "scnn:<file stem>"
};
/// "fpfh" | "scnn" | "scnn:<model.pt>"; InputError otherwise (or for a missing model file).
MethodSpec parse_method(const std::string& text);

/// The dataset layouts the benchmark reads.
enum class DatasetType { ThreeDMatch, Eth, Kitti };
/// "3dmatch" | "eth" | "kitti" -> DatasetType; InputError otherwise.
DatasetType parse_dataset_type(const std::string& name);
std::string to_string(DatasetType type);

struct BenchmarkConfig {
  std::string dataset_dir;
  DatasetType dataset_type = DatasetType::ThreeDMatch;
  std::vector<std::string> benchmarks = {"3DMatch"};  ///< 3dmatch type: "3DMatch", "3DLoMatch"
  std::string gt_dir;                                 ///< 3dmatch type: GT root (<gt_dir>/<benchmark>/<scene>/);
                                                      ///< empty: <dataset_dir>/gt_result
  bool official_keypoints = false;                    ///< 3dmatch type: describe at the official keypoint files
                                                      ///< (a seeded subset if --keypoints is smaller); pairs
                                                      ///< without them are listed and not evaluated
  std::string keypoints_dir;                          ///< where they are (default <dataset_dir>/keypoints)
  std::vector<std::string> scenes;                    ///< empty: all
  std::vector<int> kitti_sequences = {8, 9, 10};
  std::vector<MethodSpec> methods;
  std::vector<int> keypoints = {5000};
  NoiseType noise_type = NoiseType::None;  ///< the 3DMatch-noise type applied to every fragment
  std::vector<double> noise_levels;        ///< empty: the type's default intensity
  bool rotated = false;                    ///< random SO(3) per fragment, GT (and Info) adjusted
  std::uint64_t seed = 42;
  int threads = 0;               ///< <= 0: all cores
  std::string out_dir;           ///< empty: no files written by write_report
  std::string cache_dir;         ///< empty: descriptors cached in memory only
  int max_pairs = 0;             ///< > 0: only the first N pairs of each benchmark
  bool progress = true;          ///< progress bar with ETA on stderr
  bool kitti_refine_icp = true;  ///< refine the KITTI pose-file GT by ICP (protocol)
  RegistrarConfig registrar;     ///< matching / RANSAC / FPFH settings shared by methods
  MetricThresholds thresholds;
  std::vector<double> tau1_curve = {0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08,
                                    0.09, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20};
  std::vector<double> tau2_curve = {0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08,
                                    0.09, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20};
};

/// One method x keypoints x noise setting on one benchmark.
struct RunResult {
  std::string method;
  int keypoints = 0;
  NoiseConfig noise;
  bool rotated = false;
  std::string benchmark;
  std::vector<PairMetrics> pairs;
  SceneSummaries summary;
  std::vector<double> fmr_vs_tau1;  ///< pooled, at tau2 = thresholds.inlier_ratio
  std::vector<double> fmr_vs_tau2;  ///< pooled, at tau1 = thresholds.inlier_distance
  double seconds_describe = 0.0;    ///< mean seconds per fragment (computed, not cache hits)
  int fragments_described = 0;
  int fragments_from_cache = 0;
  double seconds_match = 0.0;   ///< mean seconds per pair
  double seconds_ransac = 0.0;  ///< mean seconds per pair of the estimation and verification
  std::string estimator;        ///< RegistrarConfig::estimator of the run ("mac", "ransac")
  int mac_wins = 0;             ///< evaluated pairs whose transform is a MAC hypothesis
  int fallbacks = 0;            ///< mac: pairs where it found no hypothesis and RANSAC's result was used
};

struct BenchmarkReport {
  std::string dataset_name;
  std::vector<RunResult> runs;
  std::vector<std::string> missing_pairs;  ///< "benchmark scene i j: reason"
  std::vector<std::string> notes;
  double seconds_total = 0.0;
};

/// Throws InputError for settings no run can use (no method or keypoint count, a non-positive keypoint
/// count, negative max_pairs, a non-finite or out-of-domain threshold or noise level). run_benchmark calls
/// it first; apps call it too, so that nonsense fails before anything slow starts.
void check_config(const BenchmarkConfig& config);

/// Runs the whole grid. Throws InputError for a bad dataset or configuration.
BenchmarkReport run_benchmark(const BenchmarkConfig& config);

/// Creates `dir` (and its parents) and writes and removes a probe file in it, so that an unwritable
/// output folder fails before a long run rather than after it. `what` names the setting in the
/// InputError (e.g. "--out").
void ensure_writable_dir(const std::string& dir, const std::string& what);

/// Writes pairs.csv, summary.md, summary.json and the sweep plots (PNG) into config.out_dir.
void write_report(const BenchmarkReport& report, const BenchmarkConfig& config);

/// The summary markdown alone (also what write_report puts in summary.md).
std::string summary_markdown(const BenchmarkReport& report, const BenchmarkConfig& config);

}  // namespace spherenet::eval
