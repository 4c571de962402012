// spherenet_benchmark: the paper's evaluation on a dataset in its official layout.
//   flags -> BenchmarkConfig -> run_benchmark -> pairs.csv, summary.md, summary.json, plots
#include <spherenet/eval/benchmark.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

using namespace spherenet;
using namespace spherenet::eval;

namespace {

const char* kUsage = R"(spherenet_benchmark: registration benchmark (3DMatch/3DLoMatch, ETH, KITTI) with the
paper's metrics (IR, FMR, official RR, RRE/RTE, KITTI success), sweeps and runtime table.

Usage: spherenet_benchmark --dataset DIR --out DIR [options]

  --dataset DIR          dataset root in its official layout (see docs/BENCHMARK_TOOL.md)
  --dataset-type T       3dmatch (default) | eth | kitti
  --benchmark B          3DMatch (default) | 3DLoMatch | both   (3dmatch type)
  --gt DIR               GT root with <3DMatch|3DLoMatch>/<scene>/gt.log (default: DATASET/gt_result),
                         e.g. ../shared/data/3dmatch_benchmark_gt (it also has gt_overlap.log)
  --official-keypoints   describe at the official keypoint files (cloud_bin_N.keypts.bin, or index files
                         cloud_bin_N_keypoints.txt / cloud_bin_NKeypoints.txt); pairs without them are listed
  --keypoints-dir DIR    where those files are (DIR or DIR/<scene>; default DATASET/keypoints)
  --scenes a,b,...       only these scenes (default: all)
  --kitti-sequences L    KITTI sequences (default 8,9,10)
  --methods L            comma list of fpfh, scnn, scnn:<model.pt> (default fpfh)
  --keypoints L          keypoint counts, e.g. 5000,2500,1000,500,250 (default 5000)
  --noise N              none (default) | 1 | 2 | 3 | 4   (3DMatch-noise types)
  --noise-levels L       intensity sweep, e.g. 0.01,0.03,0.05,0.07 (type 1/2/4: metres; type 3: ratio)
  --rotated              random SO(3) rotation per fragment (GT adjusted)
  --seed S               seed for keypoints, noise, rotations, RANSAC (default 42)
  --threads N            threads (default: all cores)
  --cache DIR            keep descriptors on disk (keyed by fragment, method, keypoints, seed, noise)
  --max-pairs N          only the first N pairs of each benchmark (quick runs)
  --ransac-iterations N  RANSAC iterations (default 50000)
  --ransac-threshold T   RANSAC inlier threshold in metres (default 0.05; KITTI: e.g. 0.6)
  --fpfh-voxel V         FPFH surface voxel in metres (default 0.05; KITTI: e.g. 0.3)
  --scnn-voxel V         SCNN: downsample before sampling keypoints (default 0 = off)
  --tau1 D               inlier distance of IR/FMR in metres (default 0.10)
  --tau2 R               inlier-ratio threshold of FMR (default 0.05)
  --no-kitti-icp         use the KITTI pose-file GT without ICP refinement
  --no-progress          no progress bar
  --help                 this text

Exit codes: 0 ok, 2 bad input or arguments, 1 internal error.
)";

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

long parse_int(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end) throw InputError(flag + ": not an integer: '" + v + "'");
  return x;
}
double parse_double(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end) throw InputError(flag + ": not a number: '" + v + "'");
  return x;
}

BenchmarkConfig parse_args(int argc, char** argv, bool& help) {
  BenchmarkConfig cfg;
  cfg.methods = {parse_method("fpfh")};
  std::vector<std::string> method_texts;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    auto value = [&]() -> std::string {
      if (k + 1 >= argc) throw InputError(a + " needs a value");
      return argv[++k];
    };
    if (a == "--help" || a == "-h") help = true;
    else if (a == "--dataset") cfg.dataset_dir = value();
    else if (a == "--dataset-type") cfg.dataset_type = value();
    else if (a == "--benchmark") {
      const std::string b = value();
      if (b == "both") cfg.benchmarks = {"3DMatch", "3DLoMatch"};
      else if (b == "3DMatch" || b == "3DLoMatch") cfg.benchmarks = {b};
      else throw InputError("--benchmark: 3DMatch, 3DLoMatch or both, not '" + b + "'");
    } else if (a == "--scenes") cfg.scenes = split(value());
    else if (a == "--gt") cfg.gt_dir = value();
    else if (a == "--official-keypoints") cfg.official_keypoints = true;
    else if (a == "--keypoints-dir") cfg.keypoints_dir = value();
    else if (a == "--kitti-sequences") {
      cfg.kitti_sequences.clear();
      for (const auto& s : split(value())) cfg.kitti_sequences.push_back(int(parse_int(a, s)));
    } else if (a == "--methods") method_texts = split(value());
    else if (a == "--keypoints") {
      cfg.keypoints.clear();
      for (const auto& s : split(value())) cfg.keypoints.push_back(int(parse_int(a, s)));
    } else if (a == "--noise") {
      const std::string n = value();
      cfg.noise_type = n == "none" ? 0 : int(parse_int(a, n));
      if (cfg.noise_type < 0 || cfg.noise_type > 4) throw InputError("--noise: none or 1-4, not '" + n + "'");
    } else if (a == "--noise-levels") {
      for (const auto& s : split(value())) cfg.noise_levels.push_back(parse_double(a, s));
    } else if (a == "--rotated") cfg.rotated = true;
    else if (a == "--seed") cfg.seed = std::uint64_t(parse_int(a, value()));
    else if (a == "--threads") cfg.threads = int(parse_int(a, value()));
    else if (a == "--out") cfg.out_dir = value();
    else if (a == "--cache") cfg.cache_dir = value();
    else if (a == "--max-pairs") cfg.max_pairs = int(parse_int(a, value()));
    else if (a == "--ransac-iterations") cfg.registrar.ransac.max_iterations = int(parse_int(a, value()));
    else if (a == "--ransac-threshold") cfg.registrar.ransac.inlier_threshold = float(parse_double(a, value()));
    else if (a == "--fpfh-voxel") cfg.registrar.fpfh.voxel_size = float(parse_double(a, value()));
    else if (a == "--scnn-voxel") cfg.registrar.voxel_size = float(parse_double(a, value()));
    else if (a == "--tau1") cfg.thresholds.inlier_distance = parse_double(a, value());
    else if (a == "--tau2") cfg.thresholds.inlier_ratio = parse_double(a, value());
    else if (a == "--no-kitti-icp") cfg.kitti_refine_icp = false;
    else if (a == "--no-progress") cfg.progress = false;
    else throw InputError("unknown argument '" + a + "' (see --help)");
  }
  if (help) return cfg;
  if (!method_texts.empty()) {
    cfg.methods.clear();
    for (const auto& m : method_texts) cfg.methods.push_back(parse_method(m));
  }
  if (cfg.dataset_dir.empty()) throw InputError("--dataset is required (see --help)");
  if (cfg.out_dir.empty()) throw InputError("--out is required (see --help)");
  if (cfg.noise_type == 0 && !cfg.noise_levels.empty()) throw InputError("--noise-levels needs --noise 1-4");
  if (cfg.max_pairs < 0) throw InputError("--max-pairs must be >= 0");
  if (cfg.registrar.ransac.max_iterations <= 0) throw InputError("--ransac-iterations must be positive");
  if (!(cfg.registrar.ransac.inlier_threshold > 0)) throw InputError("--ransac-threshold must be positive");
  if (!(cfg.registrar.fpfh.voxel_size > 0)) throw InputError("--fpfh-voxel must be positive");
  if (!(cfg.registrar.voxel_size >= 0)) throw InputError("--scnn-voxel must be >= 0");
  if (!(cfg.thresholds.inlier_distance > 0)) throw InputError("--tau1 must be positive");
  if (!(cfg.thresholds.inlier_ratio >= 0 && cfg.thresholds.inlier_ratio < 1)) throw InputError("--tau2 must be in [0, 1)");
  return cfg;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    bool help = false;
    const BenchmarkConfig cfg = parse_args(argc, argv, help);
    if (help) {
      std::cout << kUsage;
      return 0;
    }
    const BenchmarkReport report = run_benchmark(cfg);
    write_report(report, cfg);
    for (const auto& r : report.runs) {
      const Summary& s = r.summary.scene_mean;
      const std::string noise = r.noise.label() + (r.rotated ? " rotated" : "");
      auto pct = [](double v) {
        char buf[16];
        if (std::isfinite(v)) std::snprintf(buf, sizeof(buf), "%5.1f%%", 100 * v);
        else std::snprintf(buf, sizeof(buf), "    -");
        return std::string(buf);
      };
      std::printf("%-10s %-9s kp=%-5d %-22s FMR %s  IR %s  RR %s  (%d/%d pairs)\n", r.method.c_str(),
                  r.benchmark.c_str(), r.keypoints, noise.c_str(), pct(s.fmr).c_str(), pct(s.inlier_ratio).c_str(),
                  pct(s.rr_official).c_str(), s.num_evaluated, s.num_pairs);
    }
    if (!report.missing_pairs.empty())
      std::printf("%zu pair(s) not evaluated (missing files), listed in summary.md\n", report.missing_pairs.size());
    std::printf("wrote %s/{pairs.csv,summary.md,summary.json,*.png}\n", cfg.out_dir.c_str());
    return 0;
  } catch (const InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return 1;
  }
}
