// SPDX-License-Identifier: BSD-3-Clause
// spherenet_benchmark: the paper's evaluation on a dataset in its official layout.
//   flags -> BenchmarkConfig -> run_benchmark -> pairs.csv, summary.md, summary.json, plots, estimates/*/est.log
#include "cli_args.hpp"
#include "pipeline_flags.hpp"

#include <spherenet/eval/benchmark.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

using namespace spherenet;
using namespace spherenet::eval;

namespace {

// Flag values that are not BenchmarkConfig fields as they stand: texts turned into enums, method specs
// or benchmark lists once all flags are read (so errors name the flag, and defaults show in --help).
struct Options {
  BenchmarkConfig config;
  std::string dataset_type = "3dmatch";
  std::string benchmark = "3DMatch";
  std::string noise = "none";
  cli::PipelineOptions pipeline;  // the registration settings, spelled as in spherenet_register
  std::vector<std::string> methods = {"fpfh"};
  float radius = 0.f;  // --radius: 0 = each model's own R and the default distances
  bool no_kitti_icp = false, no_progress = false;
};

void declare_dataset(cli::Parser& p, Options& o) {
  BenchmarkConfig& c = o.config;
  p.section("dataset");
  p.option("--dataset", c.dataset_dir, "DIR",
           "dataset root in its official layout (required; see docs/BENCHMARK_TOOL.md)");
  p.choice("--dataset-type", o.dataset_type, {"3dmatch", "eth", "kitti"}, "layout of --dataset");
  p.choice("--benchmark", o.benchmark, {"3DMatch", "3DLoMatch", "both"}, "3dmatch type: which pair list(s)");
  p.option("--gt", c.gt_dir, "DIR", "GT root with <3DMatch|3DLoMatch>/<scene>/gt.log (default: DATASET/gt_result)");
  p.flag("--official-keypoints", c.official_keypoints,
         "describe at the official keypoint files (see docs); pairs without them are listed");
  p.option("--keypoints-dir", c.keypoints_dir, "DIR",
           "where those files are (DIR or DIR/<scene>; default DATASET/keypoints)");
  p.list("--scenes", c.scenes, "a,b,...", "only these scenes (default: all)");
  // KITTI odometry names its sequences 00..21 (two digits); 99 leaves room for synthetic ones.
  p.list("--kitti-sequences", c.kitti_sequences, 0, 99, "KITTI sequences");
  p.option("--max-pairs", c.max_pairs, 0, 100000000, "only the first N pairs of each benchmark (0: all)");
}

void declare_grid(cli::Parser& p, Options& o) {
  BenchmarkConfig& c = o.config;
  p.section("what is run");
  p.list("--methods", o.methods, "M,M,...", "methods: fpfh, scnn (the bundled model), scnn:<model.pt>");
  p.list("--keypoints", c.keypoints, 1, 10000000,
         "keypoint counts, e.g. 5000,2500,1000,500,250 (each fixed; with --keypoint-rounds the rounds run up to each)");
  p.option("--noise", o.noise, "none|1|2|3|4", "3DMatch-noise type");
  // 0 is a clean point of a sweep; type 3's ratio is further limited to 1 (see finish()).
  p.list("--noise-levels", c.noise_levels, cli::between(0.0, 10.0),
         "intensity sweep (type 1/2/4: metres, type 3: ratio; default: 0.05)");
  p.flag("--rotated", c.rotated, "random SO(3) rotation per fragment (GT adjusted)");
  p.option("--seed", c.seed, "seed for keypoints, noise, rotations, RANSAC");
}

void declare_settings(cli::Parser& p, Options& o) {
  BenchmarkConfig& c = o.config;
  p.section("registration and metrics");
  cli::declare_estimate_choice_flags(p, o.pipeline);  // descriptor caches are shared across estimators
  p.option("--radius", o.radius, cli::off_or(1e-4, 1e3),
           "support radius R (m) for every method; the inlier threshold, FPFH and SCNN keypoint voxels, ICP and trust "
           "distances follow it as in spherenet_register (an explicit --threshold / --fpfh-voxel / --voxel ... wins); "
           "0 = the models' own R and the defaults (tools/radius_sweep.sh sweeps it)");
  p.option("--tau1", c.thresholds.inlier_distance, cli::positive(100.0), "inlier distance of IR/FMR in metres");
  // FMR counts IR > tau2: at tau2 = 1 no pair could pass, so the range stops short of it.
  p.option("--tau2", c.thresholds.inlier_ratio, cli::between(0.0, 0.99), "inlier-ratio threshold of FMR");
  p.flag("--no-kitti-icp", o.no_kitti_icp, "use the KITTI pose-file GT without ICP refinement");
  cli::declare_expert_flags(p, o.pipeline);
}

void declare_general(cli::Parser& p, Options& o) {
  BenchmarkConfig& c = o.config;
  p.section("general");
  p.option("--out", c.out_dir, "DIR", "output folder (required; created if absent)");
  p.option("--cache", c.cache_dir, "DIR",
           "keep descriptors on disk (keyed by fragment, method, keypoints, seed, noise)");
  p.option("--threads", c.threads, 0, 4096, "threads (0: all cores)");
  p.flag("--no-progress", o.no_progress, "no progress bar");
  p.epilog("exit codes: 0 ok, 2 bad input or arguments, 1 internal error.\n");
}

// parse_* of the library name the bad value, not the flag it came from.
template <typename Parse>
auto parse_flag(const std::string& flag, const std::string& text, Parse parse) {
  try {
    return parse(text);
  } catch (const InputError& e) {
    throw InputError(flag + ": " + e.what());
  }
}

// Cross-flag rules and the texts that become enums or method specs.
// The choice flags (strings) into the config; check_config comes after the scale (run()).
void finish(Options& o) {
  BenchmarkConfig& c = o.config;
  if (c.dataset_dir.empty()) throw InputError("--dataset is required (see --help)");
  if (c.out_dir.empty()) throw InputError("--out is required (see --help)");
  c.dataset_type = parse_dataset_type(o.dataset_type);
  c.benchmarks =
      o.benchmark == "both" ? std::vector<std::string>{"3DMatch", "3DLoMatch"} : std::vector<std::string>{o.benchmark};
  c.noise_type = parse_flag("--noise", o.noise, parse_noise_type);
  cli::finish_pipeline(o.pipeline);
  c.registrar = o.pipeline.config;
  for (const auto& m : o.methods) c.methods.push_back(parse_flag("--methods", m, parse_method));
  if (c.noise_type == NoiseType::None && !c.noise_levels.empty()) throw InputError("--noise-levels needs --noise 1-4");
  for (double level : c.noise_levels)
    if (c.noise_type == NoiseType::Outliers && level > 1.0)
      throw InputError("--noise-levels: noise 3 levels are ratios of the points, at most 1");
  c.kitti_refine_icp = !o.no_kitti_icp;
  c.progress = !o.no_progress;
}

std::string percent(double v) {
  char buf[16];
  if (std::isfinite(v))
    std::snprintf(buf, sizeof(buf), "%5.1f%%", 100 * v);
  else
    std::snprintf(buf, sizeof(buf), "    -");
  return buf;
}

void print_summary(const BenchmarkReport& report, const BenchmarkConfig& cfg) {
  for (const auto& r : report.runs) {
    const Summary& s = r.summary.scene_mean;
    const std::string noise = r.noise.label() + (r.rotated ? " rotated" : "");
    std::printf("%-10s %-9s kp=%-5d %-22s FMR %s  IR %s  RR %s  (%d/%d pairs)\n", r.method.c_str(), r.benchmark.c_str(),
                r.keypoints, noise.c_str(), percent(s.fmr).c_str(), percent(s.inlier_ratio).c_str(),
                percent(s.rr_official).c_str(), s.num_evaluated, s.num_pairs);
  }
  if (!report.missing_pairs.empty())
    std::printf("%zu pair(s) not evaluated (missing files), listed in summary.md\n", report.missing_pairs.size());
  std::printf("wrote %s/{pairs.csv,summary.md,summary.json,*.png,estimates/}\n", cfg.out_dir.c_str());
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_benchmark", "--dataset DIR --out DIR [options]",
                     "Registration benchmark (3DMatch/3DLoMatch, ETH, KITTI) with the paper's metrics (IR, FMR, "
                     "official RR,\nRRE/RTE, KITTI success), sweeps and runtime table.");
  declare_dataset(parser, o);
  declare_grid(parser, o);
  declare_settings(parser, o);
  declare_general(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return 0;
  finish(o);
  // A sweep measures each keypoint count as such: the rounds run only where --keypoint-rounds asks for them.
  if (!parser.given("--keypoint-rounds")) o.config.registrar.keypoint_rounds.clear();
  // One scale for every distance; the settings given explicitly keep their values (the library's rule).
  if (o.radius > 0.f) o.config.registrar = scaled_config(o.config.registrar, o.radius, cli::explicit_settings(parser));
  cli::adopt_config(o.config.registrar, o.pipeline);  // --write-config: the scaled settings
  parser.write_config_if_requested();
  check_config(o.config);  // the library's own rules, so that whatever they add fails here, before any work
  const BenchmarkConfig& cfg = o.config;
  // A run can take hours: find out now, not at the end, that its results could not be written.
  ensure_writable_dir(cfg.out_dir, "--out");
  if (!cfg.cache_dir.empty()) ensure_writable_dir(cfg.cache_dir, "--cache");
  const BenchmarkReport report = run_benchmark(cfg);
  write_report(report, cfg);
  print_summary(report, cfg);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_benchmark", [&] { return run(argc, argv); });
}
