// SPDX-License-Identifier: BSD-3-Clause
// Regression test of the benchmark runner on the real 3dmatch-mini (7-scenes-redkitchen, 14 3DMatch + 7
// 3DLoMatch pairs), seed 42, 5000 keypoints. Floors = values measured with this code (see
// docs/BENCHMARK_TOOL.md, "Regression floors") minus a stated margin, so the test fails when a change
// makes registration clearly worse, not when one borderline pair flips.
#include <spherenet/eval/benchmark.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/io/cloud_io.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

using namespace spherenet;
using namespace spherenet::eval;
namespace fs = std::filesystem;

namespace {

BenchmarkConfig mini_config(const std::string& method) {
  BenchmarkConfig cfg;
  cfg.dataset_dir = test::mini_dir();
  cfg.benchmarks = {"3DMatch", "3DLoMatch"};
  cfg.methods = {parse_method(method)};
  cfg.keypoints = {5000};
  // A fixed 5000, as spherenet_benchmark measures without --keypoint-rounds: with the rounds, FMR and IR
  // would be those of whichever round the verdict stopped at.
  cfg.registrar.keypoint_rounds.clear();
  cfg.seed = 42;
  cfg.progress = false;
  return cfg;
}

const RunResult& run_of(const BenchmarkReport& r, const std::string& bench) {
  for (const auto& run : r.runs)
    if (run.benchmark == bench) return run;
  throw std::runtime_error("no run for " + bench);
}

fs::path temp_dir(const std::string& name) { return test::temp_dir("benchmark", name); }

}  // namespace

// Measured (seed 42): 3DMatch FMR 100%, IR 26.2%, RR 100% (10/10); 3DLoMatch FMR 57.1%, IR 6.7%, RR 57.1% (4/7).
// Margins: RR/FMR two pairs of the benchmark, IR about a quarter of the measured value.
TEST(Benchmark, FpfhFloorsOnThreeDMatchMini) {
  if (!test::exists(test::mini_dir())) SPHERENET_MISSING_DATA("3dmatch-mini not found at " << test::mini_dir());
  BenchmarkConfig cfg = mini_config("fpfh");
  cfg.out_dir = temp_dir("fpfh").string();
  const BenchmarkReport rep = run_benchmark(cfg);
  ASSERT_EQ(rep.runs.size(), 2u);
  EXPECT_TRUE(rep.missing_pairs.empty());
  const Summary& m = run_of(rep, "3DMatch").summary.pooled;
  const Summary& lo = run_of(rep, "3DLoMatch").summary.pooled;
  EXPECT_EQ(m.num_pairs, 14);
  EXPECT_EQ(m.num_rr_pairs, 10);
  EXPECT_EQ(lo.num_pairs, 7);
  EXPECT_GE(m.rr_official, 0.80);    // measured 1.000 - 2/10
  EXPECT_GE(m.fmr, 0.85);            // measured 1.000 - 2/14
  EXPECT_GE(m.inlier_ratio, 0.20);   // measured 0.262
  EXPECT_GE(lo.rr_official, 0.28);   // measured 0.571 - 2/7
  EXPECT_GE(lo.fmr, 0.28);           // measured 0.571 - 2/7
  EXPECT_GE(lo.inlier_ratio, 0.05);  // measured 0.067
  // Registered pairs are accurate (the official criterion is ~0.2 m RMSE).
  EXPECT_LT(m.rte, 0.10);
  EXPECT_LT(m.rre_deg, 5.0);

  write_report(rep, cfg);
  for (const char* f : {"pairs.csv", "summary.md", "summary.json", "fmr_vs_tau1.png", "fmr_vs_tau2.png"})
    EXPECT_TRUE(fs::exists(fs::path(cfg.out_dir) / f)) << f;
  std::ifstream csv(fs::path(cfg.out_dir) / "pairs.csv");
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 1 + 14 + 7);
  // The estimates in the official log format, one est.log per run and scene: every converged pair, the
  // transform the metrics were computed from.
  for (const RunResult& run : rep.runs) {
    const fs::path log =
        fs::path(cfg.out_dir) / "estimates" / ("fpfh_kp5000_none_" + run.benchmark) / "7-scenes-redkitchen" / "est.log";
    ASSERT_TRUE(fs::exists(log)) << log;
    const std::vector<LogEntry> entries = read_log_file(log.string(), 4);
    std::size_t converged = 0;
    for (const PairMetrics& p : run.pairs) {
      if (!p.converged) continue;
      ++converged;
      const auto e =
          std::find_if(entries.begin(), entries.end(), [&](const LogEntry& x) { return x.i == p.i && x.j == p.j; });
      ASSERT_NE(e, entries.end()) << run.benchmark << " " << p.i << " " << p.j;
      EXPECT_EQ(e->n, p.num_fragments);
      EXPECT_LT((e->matrix - p.T_est).cwiseAbs().maxCoeff(), 1e-6);
    }
    EXPECT_EQ(entries.size(), converged);
  }
  fs::remove_all(cfg.out_dir);
}

// The SCNN floors need a trained model; none is shipped yet.
TEST(Benchmark, DefaultModelFloorsOnThreeDMatchMini) {
  if (!test::exists(test::mini_dir())) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  const std::string model = test::source_dir() + "/models/spherenet_default.pt";
  if (!test::exists(model))
    SPHERENET_MISSING_DATA("models/spherenet_default.pt is absent (no trained model yet): SCNN floors not checked");
  BenchmarkConfig cfg = mini_config("scnn:" + model);
  const BenchmarkReport rep = run_benchmark(cfg);
  const Summary& m = run_of(rep, "3DMatch").summary.pooled;
  const Summary& lo = run_of(rep, "3DLoMatch").summary.pooled;
  // Floors = the values measured for the shipped model (seed 42, 5000 keypoints; README / models/README.md)
  // minus two pairs (IR: minus about a quarter). README (scene means) with the default fast front end
  // and inference-form file: 3DMatch FMR 1.000, IR 0.383, RR 1.000 (10/10); 3DLoMatch FMR 0.714, IR 0.106,
  // RR 0.857 (6/7); with the v0.1 front end and network form 3DLoMatch FMR was 0.857, IR 0.112.
  EXPECT_GE(m.rr_official, 0.80);  // 1.000 - 2/10
  EXPECT_GE(m.fmr, 0.85);          // 1.000 - 2/14
  EXPECT_GE(m.inlier_ratio, 0.28);
  EXPECT_GE(lo.rr_official, 0.57);  // 0.857 - 2/7
  EXPECT_GE(lo.fmr, 0.57);
  EXPECT_GE(lo.inlier_ratio, 0.08);
}

// Rotated benchmark: every fragment gets its own random rotation and the GT (and gt.info) is adjusted; for
// a rotation-invariant descriptor the results must stay (nearly) the same. A wrong GT adjustment would
// drop RR to ~0.
TEST(Benchmark, RotatedGtIsConsistent) {
  if (!test::exists(test::mini_dir())) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  BenchmarkConfig cfg = mini_config("fpfh");
  cfg.benchmarks = {"3DMatch"};
  cfg.rotated = true;
  const BenchmarkReport rep = run_benchmark(cfg);
  const Summary& m = run_of(rep, "3DMatch").summary.pooled;
  EXPECT_GE(m.rr_official, 0.80);
  EXPECT_GE(m.fmr, 0.85);
}

// Missing fragments are reported and count as failures; the disk cache reproduces the same numbers.
TEST(Benchmark, MissingPairsAndDiskCache) {
  if (!test::exists(test::mini_fragment(5))) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  const fs::path root = temp_dir("layout");
  const std::string scene = "7-scenes-redkitchen";
  fs::create_directories(root / "fragments" / scene);
  for (int id : {4, 5}) {  // 5 is a 2.5 cm fragment; 4 full resolution
    fs::create_symlink(test::mini_fragment(id),
                       root / "fragments" / scene / ("cloud_bin_" + std::to_string(id) + ".ply"));
  }
  // Pair 4 5 from the real gt.log plus a pair whose fragment (cloud_bin_99) does not exist.
  const fs::path gt = root / "gt_result/3DMatch" / scene;
  fs::create_directories(gt);
  {
    std::ofstream out(gt / "gt.log");
    for (const auto& e : read_log_file(test::mini_dir() + "/gt_result/3DMatch/" + scene + "/gt.log", 4))
      if (e.i == 4 && e.j == 5) out << "4 5 60\n" << e.matrix.format(Eigen::IOFormat(Eigen::FullPrecision)) << "\n";
    out << "4 99 60\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  BenchmarkConfig cfg;
  cfg.dataset_dir = root.string();
  cfg.methods = {parse_method("fpfh")};
  cfg.keypoints = {1000};
  cfg.progress = false;
  cfg.cache_dir = (root / "cache").string();
  const BenchmarkReport a = run_benchmark(cfg);
  ASSERT_EQ(a.runs.size(), 1u);
  ASSERT_EQ(a.runs[0].pairs.size(), 2u);
  ASSERT_EQ(a.missing_pairs.size(), 1u);
  EXPECT_NE(a.missing_pairs[0].find("4 99"), std::string::npos);
  EXPECT_FALSE(a.runs[0].pairs[1].evaluated);
  EXPECT_EQ(a.runs[0].summary.pooled.num_pairs, 2);
  EXPECT_EQ(a.runs[0].summary.pooled.num_evaluated, 1);
  EXPECT_LE(a.runs[0].summary.pooled.fmr, 0.5);  // the missing pair is a failure, not dropped
  EXPECT_EQ(a.runs[0].fragments_from_cache, 0);
  EXPECT_NE(summary_markdown(a, cfg).find("4 99"), std::string::npos);

  const BenchmarkReport b = run_benchmark(cfg);
  EXPECT_EQ(b.runs[0].fragments_from_cache, 2);
  EXPECT_EQ(b.runs[0].pairs[0].num_correspondences, a.runs[0].pairs[0].num_correspondences);
  EXPECT_DOUBLE_EQ(b.runs[0].pairs[0].inlier_ratio, a.runs[0].pairs[0].inlier_ratio);
  EXPECT_DOUBLE_EQ(b.runs[0].pairs[0].rr_error, a.runs[0].pairs[0].rr_error);

  cfg.seed = 7;  // another seed is another cache entry
  const BenchmarkReport c = run_benchmark(cfg);
  EXPECT_EQ(c.runs[0].fragments_from_cache, 0);
  fs::remove_all(root);
}

// ETH layout end to end (two real 3DMatch fragments dressed as Hokuyo scans): no gt.info, so the official
// RR is undefined; FMR and the KITTI-style success / RRE / RTE are reported.
TEST(Benchmark, EthLayoutEndToEnd) {
  if (!test::exists(test::mini_fragment(0))) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  const fs::path root = temp_dir("eth");
  fs::create_directories(root / "gazebo_summer");
  fs::create_symlink(test::mini_fragment(0), root / "gazebo_summer/Hokuyo_0.ply");
  fs::create_symlink(test::mini_fragment(1), root / "gazebo_summer/Hokuyo_1.ply");
  {
    std::ofstream out(root / "gazebo_summer/gt.log");
    const auto log = read_log_file(test::mini_dir() + "/gt_result/3DMatch/7-scenes-redkitchen/gt.log", 4);
    out << "0 1 2\n" << log.at(0).matrix.format(Eigen::IOFormat(Eigen::FullPrecision)) << "\n";  // pair 0 1
  }
  BenchmarkConfig cfg;
  cfg.dataset_dir = root.string();
  cfg.dataset_type = DatasetType::Eth;
  cfg.methods = {parse_method("fpfh")};
  cfg.keypoints = {2500};
  cfg.progress = false;
  const BenchmarkReport rep = run_benchmark(cfg);
  ASSERT_EQ(rep.runs.size(), 1u);
  const Summary& s = rep.runs[0].summary.pooled;
  EXPECT_EQ(rep.runs[0].benchmark, "ETH");
  EXPECT_EQ(s.num_evaluated, 1);
  EXPECT_DOUBLE_EQ(s.fmr, 1.0);  // this 80%-overlap pair has IR ~0.4 with FPFH
  EXPECT_TRUE(std::isnan(s.rr_official));
  EXPECT_DOUBLE_EQ(s.kitti_success, 1.0);
  EXPECT_LT(s.rte, 0.2);
  fs::remove_all(root);
}

// KITTI layout end to end (velodyne .bin, poses, calib, pair selection, ICP-refined GT) on a real indoor pair:
// frame 0 = cloud_bin_0, frame 10 = cloud_bin_1 with the gt.log pose, frame 11 far away, so the only test pair
// is (0, 10) and its GT is the 3DMatch GT (then refined by ICP). A too loose ICP gate (0.5 m) moved this GT by
// 0.2 m / 5 deg and failed this test; the FCGF-like 5 cm / 0.2 m setting keeps it within 4 cm / 1 deg.
TEST(Benchmark, KittiLayoutEndToEnd) {
  if (!test::exists(test::mini_fragment(0))) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  const fs::path root = temp_dir("kitti");
  fs::create_directories(root / "sequences/08/velodyne");
  fs::create_directories(root / "poses");
  auto write_bin = [&](int frame, int fragment) {
    const Points pts = load_cloud(test::mini_fragment(fragment)).points;
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.bin", frame);
    std::ofstream out(root / "sequences/08/velodyne" / name, std::ios::binary);
    for (const auto& p : pts) {
      const float v[4] = {p.x(), p.y(), p.z(), 0.f};
      out.write(reinterpret_cast<const char*>(v), sizeof(v));
    }
  };
  write_bin(0, 0);
  write_bin(10, 1);
  const Eigen::Matrix4d T01 =
      read_log_file(test::mini_dir() + "/gt_result/3DMatch/7-scenes-redkitchen/gt.log", 4).at(0).matrix;
  {
    std::ofstream poses(root / "poses/08.txt");
    poses.precision(17);
    for (int k = 0; k < 12; ++k) {
      Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
      if (k == 10) P = T01;
      if (k == 11) P(0, 3) = 50.0;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) poses << P(r, c) << (r == 2 && c == 3 ? "\n" : " ");
    }
    std::ofstream(root / "sequences/08/calib.txt") << "Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n";
  }
  BenchmarkConfig cfg;
  cfg.dataset_dir = root.string();
  cfg.dataset_type = DatasetType::Kitti;
  cfg.kitti_sequences = {8};
  cfg.methods = {parse_method("fpfh")};
  cfg.keypoints = {2500};
  cfg.progress = false;
  const BenchmarkReport rep = run_benchmark(cfg);
  ASSERT_EQ(rep.runs.size(), 1u);
  ASSERT_EQ(rep.runs[0].pairs.size(), 1u);
  const PairMetrics& p = rep.runs[0].pairs[0];
  EXPECT_EQ(p.i, 0);
  EXPECT_EQ(p.j, 10);
  EXPECT_TRUE(p.evaluated);
  EXPECT_TRUE(p.kitti_ok);
  EXPECT_LT(p.rte, 0.2);
  EXPECT_LT(p.rre_deg, 5.0);
  EXPECT_DOUBLE_EQ(rep.runs[0].summary.pooled.kitti_success, 1.0);
  EXPECT_NE(summary_markdown(rep, cfg).find("Success (%)"), std::string::npos);
  fs::remove_all(root);
}

// Official keypoints: the 3DSmoothNet/YOHO index files of redkitchen cloud_bin_0/1 (5000 each); only pair
// 0 1 has both, the others are listed as not evaluated. --keypoints 1000 takes a seeded subset.
TEST(Benchmark, OfficialKeypointFiles) {
  const std::string kp_dir = test::shared_dir() + "/data/yoho_demo_keypoints/Keypoints";
  if (!test::exists(test::mini_dir()) || !test::exists(kp_dir))
    SPHERENET_MISSING_DATA("mini or YOHO keypoints not found");
  BenchmarkConfig cfg = mini_config("fpfh");
  cfg.benchmarks = {"3DMatch"};
  cfg.official_keypoints = true;
  cfg.keypoints_dir = kp_dir;
  cfg.keypoints = {1000};
  const BenchmarkReport rep = run_benchmark(cfg);
  ASSERT_EQ(rep.runs.size(), 1u);
  const auto& pairs = rep.runs[0].pairs;
  ASSERT_EQ(pairs.size(), 14u);
  EXPECT_TRUE(pairs[0].evaluated);  // 0 1
  EXPECT_GT(pairs[0].num_correspondences, 50);
  EXPECT_LE(pairs[0].num_correspondences, 1000);
  EXPECT_TRUE(pairs[0].feature_match);
  for (std::size_t k = 1; k < pairs.size(); ++k) EXPECT_EQ(pairs[k].skip_reason, "no official keypoint file");
  EXPECT_EQ(rep.missing_pairs.size(), 13u);
}

TEST(Benchmark, BadConfigIsInputError) {
  EXPECT_THROW(parse_method("spinnet"), InputError);
  EXPECT_THROW(parse_method("scnn:/nonexistent.pt"), InputError);
  BenchmarkConfig cfg;
  cfg.dataset_dir = "/nonexistent";
  cfg.methods = {parse_method("fpfh")};
  EXPECT_THROW(run_benchmark(cfg), InputError);
  EXPECT_THROW(parse_dataset_type("foo"), InputError);
  EXPECT_EQ(parse_dataset_type(to_string(DatasetType::Kitti)), DatasetType::Kitti);
  cfg.methods.clear();
  EXPECT_THROW(run_benchmark(cfg), InputError);
}

// The settings the app's flag ranges reject are rejected by the library too, before any work: a NaN or
// infinite threshold would otherwise make every pair silently fail (or pass) instead of being an error.
TEST(Benchmark, OutOfRangeSettingsAreInputErrors) {
  BenchmarkConfig good;
  good.methods = {parse_method("fpfh")};
  EXPECT_NO_THROW(check_config(good));
  auto rejected = [&](auto&& change) {
    BenchmarkConfig cfg = good;
    change(cfg);
    EXPECT_THROW(check_config(cfg), InputError);
    cfg.dataset_dir = "/nonexistent";  // the check comes before the dataset is read
    EXPECT_THROW(run_benchmark(cfg), InputError);
  };
  rejected([](BenchmarkConfig& c) { c.keypoints = {1000, 0}; });
  rejected([](BenchmarkConfig& c) { c.max_pairs = -1; });
  rejected([](BenchmarkConfig& c) { c.thresholds.inlier_distance = std::nan(""); });
  rejected([](BenchmarkConfig& c) { c.thresholds.inlier_distance = HUGE_VAL; });
  rejected([](BenchmarkConfig& c) { c.thresholds.inlier_distance = 0.0; });
  rejected([](BenchmarkConfig& c) { c.thresholds.inlier_ratio = 1.0; });
  rejected([](BenchmarkConfig& c) { c.thresholds.inlier_ratio = -0.01; });
  rejected([](BenchmarkConfig& c) { c.noise_type = NoiseType::Gaussian, c.noise_levels = {0.01, std::nan("")}; });
  rejected([](BenchmarkConfig& c) { c.noise_type = NoiseType::Outliers, c.noise_levels = {0.05, 1.5}; });
  BenchmarkConfig sweep = good;
  sweep.noise_type = NoiseType::Gaussian;
  sweep.noise_levels = {0.0, 1.5};  // 0 is the clean end of a sweep; metres may exceed 1
  EXPECT_NO_THROW(check_config(sweep));
}

// --out is checked before the run: a folder that cannot be created or written into is an InputError
// (exit code 2 in the app), and a good one is created without leaving the probe file behind.
TEST(Benchmark, OutputFolderIsCheckedBeforeTheRun) {
  EXPECT_THROW(ensure_writable_dir("/proc/spherenet_benchmark_out", "--out"), InputError);
  EXPECT_THROW(ensure_writable_dir("/proc", "--out"), InputError);  // exists, refuses files
  const fs::path root = temp_dir("out_check");
  const fs::path out = root / "a" / "b";
  EXPECT_NO_THROW(ensure_writable_dir(out.string(), "--out"));
  EXPECT_TRUE(fs::is_directory(out));
  EXPECT_TRUE(fs::is_empty(out));
  const fs::path file = root / "plain_file";
  std::ofstream(file) << "x";
  EXPECT_THROW(ensure_writable_dir(file.string(), "--out"), InputError);  // a file is not a folder
  fs::remove_all(root);
}
