// spherenet_microbench: per-stage throughput of the SCNN front end on a real fragment.
#include "cli_args.hpp"

#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include <omp.h>

#include <cstdio>
#include <fstream>
#include <iostream>

using namespace spherenet;

namespace {

const char* kUsage = R"(usage: spherenet_microbench [options]

Measures, for N keypoints of one cloud: patch extraction (FLANN radius search + fixed-size sampling),
LRF + spherical voxelization, the whole spheroid generator, and the network forward pass of each
--model given, and prints patches/s and descriptors/s.

  --cloud FILE      cloud to use (default: 3dmatch-mini cloud_bin_0 if present, else the bundled example)
  --keypoints N     keypoints (default 5000)
  --model FILE      TorchScript model to time (repeatable: --model a.pt,b.pt); default: the bundled
                    default model if installed
  --threads N       threads (default: all cores)
  --batch N         network batch size (default 256)
  --bf16            also time the network in bfloat16
  --net-patches N   time each network on the first N patches only (default: all); patches/s is
                    then extrapolated, which keeps the paper-size network (~0.1 s a patch) affordable
  --repeat N        repetitions, best time reported (default 3)
  --seed S          keypoint seed (default 42)
)";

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
  const cli::Args args(argc, argv, {"--cloud", "--keypoints", "--model", "--threads", "--batch", "--repeat", "--seed", "--net-patches"},
                       {"--bf16"});
  if (args.help()) {
    std::cout << kUsage;
    return 0;
  }
  std::string cloud_path = args.get("--cloud", "");
  if (cloud_path.empty()) {
    const std::string mini = std::string(SPHERENET_SHARED_DEFAULT) + "/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen/cloud_bin_0.ply";
    cloud_path = std::ifstream(mini).good() ? mini : std::string(SPHERENET_SOURCE_DEFAULT) + "/examples/redkitchen/cloud_bin_5.ply";
  }
  const int n_kp = static_cast<int>(args.get_int("--keypoints", 5000));
  const int threads = static_cast<int>(args.get_int("--threads", 0)) > 0 ? static_cast<int>(args.get_int("--threads", 0))
                                                                          : omp_get_max_threads();
  const int repeat = std::max(1, static_cast<int>(args.get_int("--repeat", 3)));
  std::vector<std::string> models = cli::split(args.get("--model", ""));
  if (models.empty() && !default_model_path().empty()) models.push_back(default_model_path());

  const Points cloud = load_cloud(cloud_path, 10).points;
  const Points keypoints = gather(cloud, random_keypoint_indices(cloud.size(), n_kp, static_cast<std::uint64_t>(args.get_int("--seed", 42))));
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
    for (int bf16 = 0; bf16 <= (args.has("--bf16") ? 1 : 0); ++bf16) {
      InferenceConfig ic;
      ic.num_threads = threads;
      ic.batch_size = static_cast<int>(args.get_int("--batch", 256));
      ic.bf16 = bf16 == 1;
      const ScnnModel model(path, ic);
      SpheroidConfig msc = model.info().spheroid;
      std::vector<float> mgrids;
      compute_spheroids(cloud, keypoints, msc, 1, mgrids, threads);
      const int net_n = std::min(n, static_cast<int>(args.get_int("--net-patches", n)));
      model.describe(mgrids.data(), std::min(net_n, ic.batch_size));  // warm-up
      const double t_net = best_of(repeat, [&] { model.describe(mgrids.data(), net_n); }) * n / net_n;
      row("network " + model.info().name + (bf16 ? " bf16" : " fp32") +
              (net_n < n ? " (from " + std::to_string(net_n) + " patches)" : ""), n, t_net);
      std::printf("|   -> spheroid generator / network time        | %9.3f |              |\n", t_all / t_net);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return cli::guarded_main("spherenet_microbench", [&] { return run(argc, argv); }); }
