// SPDX-License-Identifier: BSD-3-Clause
// spherenet_microbench: per-stage throughput of the SCNN front end on a real fragment.
#include "cli_args.hpp"

#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/util/paths.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/threads.hpp>
#include <spherenet/util/timer.hpp>

#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <iostream>

using namespace spherenet;

namespace {

struct Options {
  std::string cloud;
  int keypoints = 5000;
  std::vector<std::string> models;
  int threads = 0;
  int batch = 256;
  bool bf16 = false;
  int net_patches = 0;
  int repeat = 3;
  std::uint64_t seed = 42;
  std::string compare;  // "fpfh": whole-pipeline comparison instead of the stage table
  std::vector<std::string> pair;
  int runs = 5;
};

void declare(cli::Parser& p, Options& o) {
  p.option("--cloud", o.cloud, "FILE",
           "cloud to use (default: 3dmatch-mini cloud_bin_0 under $SPHERENET_SHARED_DIR or ../shared if present, "
           "else the bundled example)");
  p.option("--keypoints", o.keypoints, 1, 10000000, "keypoints");
  p.list("--model", o.models, "FILE,...", "TorchScript models to time (default: the bundled default model)");
  p.option("--threads", o.threads, 0, 4096, "threads (0: OMP_NUM_THREADS or all cores)");
  p.option("--batch", o.batch, 1, 65536, "network batch size");
  p.flag("--bf16", o.bf16, "also time the network in bfloat16");
  p.option("--net-patches", o.net_patches, 0, 10000000,
           "time each network on the first N patches only (0: all); patches/s is then extrapolated, which keeps "
           "the paper-size network (~0.1 s a patch) affordable");
  p.option("--repeat", o.repeat, 1, 1000, "repetitions, best time reported");
  p.option("--seed", o.seed, "keypoint seed");
  p.section("whole pipeline (what users run)");
  p.choice("--compare", o.compare, {"fpfh"},
           "fpfh: time spherenet_register SOURCE TARGET (default SCNN) against --descriptor fpfh as whole "
           "processes, interleaved A B A B, and print medians and their ratio");
  p.option("--runs", o.runs, 1, 100, "runs of each pipeline for --compare");
  p.positionals(o.pair, 0, 2, "SOURCE TARGET (for --compare)");
}

// Seconds of one whole spherenet_register process (start-up, loading, model load, registration).
double time_process(const std::string& command) {
  Stopwatch watch;
  if (std::system((command + " >/dev/null 2>&1").c_str()) != 0) throw InputError("failed: " + command);
  return watch.seconds();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// --compare fpfh: the SCNN pipeline against the FPFH pipeline on one pair, as users run them.
int compare_pipelines(const Options& o, const std::string& self) {
  if (o.pair.size() != 2) throw InputError("--compare needs SOURCE and TARGET");
  const std::string reg = (std::filesystem::path(self).parent_path() / "spherenet_register").string();
  if (!std::filesystem::exists(reg)) throw InputError("spherenet_register not found beside this program: " + reg);
  std::string base = "'" + reg + "' '" + o.pair[0] + "' '" + o.pair[1] + "' --keypoints " + std::to_string(o.keypoints);
  if (o.threads > 0) base += " --threads " + std::to_string(o.threads);
  std::vector<double> scnn, fpfh;
  for (int r = 0; r < o.runs; ++r) {
    scnn.push_back(time_process(base));
    fpfh.push_back(time_process(base + " --descriptor fpfh"));
    std::printf("run %d: scnn %.2f s, fpfh %.2f s\n", r + 1, scnn.back(), fpfh.back());
  }
  const double s = median(scnn), f = median(fpfh);
  std::printf("median of %d interleaved runs: scnn %.2f s, fpfh %.2f s, ratio scnn/fpfh %.2f\n", o.runs, s, f, s / f);
  return 0;
}

// The full-resolution real fragment when the shared data is beside us, else the bundled example.
std::string default_cloud() {
  std::vector<std::string> roots;
  if (const char* env = std::getenv("SPHERENET_SHARED_DIR")) roots.emplace_back(env);
  roots.emplace_back("../shared");
  for (const auto& r : roots) {
    const std::string mini = r + "/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen/cloud_bin_0.ply";
    if (std::ifstream(mini).good()) return mini;
  }
  const std::string example = find_data_file("examples/redkitchen/cloud_bin_5.ply");
  if (example.empty()) throw InputError("no --cloud given and no bundled example found");
  return example;
}

template <typename F>
double best_of(int repeat, F&& f) {
  double best = 1e30;
  for (int i = 0; i < repeat; ++i) {
    Stopwatch w;
    f();
    best = std::min(best, w.seconds());
  }
  return best;
}

void row(const std::string& stage, int n, double seconds) {
  std::printf("| %-44s | %9.3f | %12.0f |\n", stage.c_str(), seconds, n / seconds);
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_microbench", "[options]",
                     "Measures, for N keypoints of one cloud: patch extraction (FLANN radius search + fixed-size\n"
                     "sampling), LRF + spherical voxelization, the whole spheroid generator, and the network forward\n"
                     "pass of each --model given, and prints patches/s and descriptors/s.");
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return 0;
  if (o.compare == "fpfh") return compare_pipelines(o, argv[0]);
  if (!o.pair.empty()) throw InputError("SOURCE TARGET are for --compare fpfh");
  const std::string cloud_path = o.cloud.empty() ? default_cloud() : o.cloud;
  const int n_kp = o.keypoints;
  const int threads = resolve_threads(o.threads);
  const int repeat = o.repeat;
  std::vector<std::string> models = o.models;
  if (models.empty() && !default_model_path().empty()) models.push_back(default_model_path());

  const Points cloud = load_cloud(cloud_path, 10).points;
  const Points keypoints = gather(cloud, random_keypoint_indices(cloud.size(), n_kp, o.seed));
  const int n = static_cast<int>(keypoints.size());
  std::printf("cloud: %s (%zu points), %d keypoints, %d threads\n\n", cloud_path.c_str(), cloud.size(), n, threads);
  std::printf("| %-44s | %9s | %12s |\n|%s|%s|%s|\n", "stage", "seconds", "patches/s", std::string(46, '-').c_str(),
              std::string(11, '-').c_str(), std::string(14, '-').c_str());

  const SpheroidConfig sc;
  const PatchExtractor extractor(cloud, PatchConfig{sc.radius, sc.points_per_patch});
  std::vector<Patch> patches(static_cast<std::size_t>(n));
  const double t_patch = best_of(repeat, [&] {
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads)
    for (int k = 0; k < n; ++k) extractor.extract(keypoints[k], mix_seed(1, k), patches[k]);
  });
  row("patch extraction (radius search + sampling)", n, t_patch);

  VoxelConfig vc = sc.voxel;
  vc.radius = sc.radius;
  const SphericalVoxelizer voxelizer(vc);
  std::vector<float> grids(static_cast<std::size_t>(n) * vc.grid_size());
  const double t_vox = best_of(repeat, [&] {
#pragma omp parallel num_threads(threads)
    {
      Points local;
      std::vector<float> scratch(static_cast<std::size_t>(vc.n_r * vc.n_theta * vc.n_phi));
#pragma omp for schedule(dynamic, 16)
      for (int k = 0; k < n; ++k) {
        voxelize_patch(cloud, patches[k], keypoints[k], voxelizer, local, scratch.data(),
                       grids.data() + static_cast<std::size_t>(k) * vc.grid_size());
      }
    }
  });
  row("LRF + spherical voxelization", n, t_vox);
  const double t_all = best_of(repeat, [&] { compute_spheroids(cloud, keypoints, sc, 1, grids, threads); });
  row("spheroid generator (all of the above)", n, t_all);

  for (const std::string& path : models) {
    for (int bf16 = 0; bf16 <= (o.bf16 ? 1 : 0); ++bf16) {
      InferenceConfig ic;
      ic.batch_size = o.batch;
      ic.bf16 = bf16 == 1;
      const ScnnModel model(path, ic, threads);
      SpheroidConfig msc = model.info().spheroid;
      std::vector<float> mgrids;
      compute_spheroids(cloud, keypoints, msc, 1, mgrids, threads);
      const int net_n = o.net_patches > 0 ? std::min(n, o.net_patches) : n;
      model.describe(mgrids.data(), std::min(net_n, ic.batch_size));  // warm-up
      const double t_net = best_of(repeat, [&] { model.describe(mgrids.data(), net_n); }) * n / net_n;
      row("network " + model.info().name + (bf16 ? " bf16" : " fp32") +
              (net_n < n ? " (from " + std::to_string(net_n) + " patches)" : ""),
          n, t_net);
      std::printf("|   -> spheroid generator / network time        | %9.3f |              |\n", t_all / t_net);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_microbench", [&] { return run(argc, argv); });
}
