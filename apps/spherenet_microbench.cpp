// SPDX-License-Identifier: BSD-3-Clause
// spherenet_microbench: per-stage throughput of the SCNN front end on a real fragment.
#include "cli_args.hpp"

#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/registration/matcher.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/util/paths.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/threads.hpp>
#include <spherenet/util/timer.hpp>

#include <flann/flann.hpp>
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
  std::string target;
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
  std::string variants;  // --compare: ';'-separated extra spherenet_register arguments, one SCNN pipeline each
  std::string front_end = cli::front_end_name(kDefaultFrontEnd);
  bool matching_only = false;
};

void declare(cli::Parser& p, Options& o) {
  p.option("--cloud", o.cloud, "FILE",
           "cloud to use (default: 3dmatch-mini cloud_bin_0 under $SPHERENET_SHARED_DIR or ../shared if present, "
           "else the bundled example)");
  p.option("--target", o.target, "FILE",
           "second cloud for the matching and RANSAC stages (default: the fragment registered with --cloud's "
           "default, cloud_bin_1 / the bundled example's partner; none: skip those stages)");
  p.option("--keypoints", o.keypoints, 1, 10000000, "keypoints");
  p.list("--model", o.models, "FILE,...", "TorchScript models to time (default: the bundled default model)");
  p.option("--threads", o.threads, 0, 4096, "threads (0: OMP_NUM_THREADS or all cores)");
  p.option("--batch", o.batch, 1, 65536, "network batch size");
  p.flag("--bf16", o.bf16, "also time libtorch's bfloat16 network (registration uses it only when asked: --bf16)");
  p.option("--net-patches", o.net_patches, 0, 10000000,
           "time each network on the first N patches only (0: all); patches/s is then extrapolated, which keeps "
           "the paper-size network (~0.1 s a patch) affordable");
  p.option("--repeat", o.repeat, 1, 1000, "repetitions, best time reported");
  p.option("--seed", o.seed, "keypoint seed");
  p.flag("--matching-only", o.matching_only,
         "time only the matching and RANSAC stages (needs --target or the default pair)");
  p.section("whole pipeline (what users run)");
  p.choice("--compare", o.compare, {"fpfh"},
           "fpfh: time spherenet_register SOURCE TARGET (default SCNN) against --descriptor fpfh as whole "
           "processes, interleaved A B A B, and print medians and their ratio");
  p.option("--runs", o.runs, 1, 100, "runs of each pipeline for --compare");
  p.option("--scnn-variants", o.variants, "'ARGS;ARGS'",
           "--compare: time several SCNN pipelines, each with these extra spherenet_register arguments (e.g. "
           "'--front-end reference;--front-end fast'), interleaved with FPFH (default: one, the default settings)");
  p.section("stages");
  cli::declare_front_end_flag(p, o.front_end);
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
  std::vector<std::string> variants;
  for (std::size_t start = 0; start <= o.variants.size();) {
    const std::size_t end = std::min(o.variants.find(';', start), o.variants.size());
    variants.push_back(o.variants.substr(start, end - start));
    start = end + 1;
  }
  std::vector<std::vector<double>> scnn(variants.size());
  std::vector<double> fpfh;
  for (int r = 0; r < o.runs; ++r) {
    std::printf("run %d:", r + 1);
    for (std::size_t v = 0; v < variants.size(); ++v) {
      scnn[v].push_back(time_process(base + " " + variants[v]));
      std::printf(" scnn%s %.2f s,", variants.size() > 1 ? ("[" + std::to_string(v + 1) + "]").c_str() : "",
                  scnn[v].back());
    }
    fpfh.push_back(time_process(base + " --descriptor fpfh"));
    std::printf(" fpfh %.2f s\n", fpfh.back());
    std::fflush(stdout);
  }
  const double f = median(fpfh);
  for (std::size_t v = 0; v < variants.size(); ++v) {
    const double s = median(scnn[v]);
    std::printf("median of %d interleaved runs: scnn%s %.2f s, fpfh %.2f s, ratio scnn/fpfh %.2f\n", o.runs,
                variants[v].empty() ? "" : (" [" + variants[v] + "]").c_str(), s, f, s / f);
  }
  return 0;
}

// The full-resolution real pair (cloud_bin_0, and cloud_bin_1 registered to it) when the shared data is
// beside us, else the bundled example pair.
std::pair<std::string, std::string> default_pair() {
  std::vector<std::string> roots;
  if (const char* env = std::getenv("SPHERENET_SHARED_DIR")) roots.emplace_back(env);
  roots.emplace_back("../shared");
  for (const auto& r : roots) {
    const std::string dir = r + "/benchmarks/3dmatch-mini/fragments/7-scenes-redkitchen/";
    if (std::ifstream(dir + "cloud_bin_0.ply").good()) return {dir + "cloud_bin_0.ply", dir + "cloud_bin_1.ply"};
  }
  const std::string example = find_data_file("examples/redkitchen/cloud_bin_5.ply");
  if (example.empty()) throw InputError("no --cloud given and no bundled example found");
  return {example, find_data_file("examples/redkitchen/cloud_bin_6.ply")};
}

// The matcher this project used before the blocked product (exact FLANN kd-tree search in descriptor
// space, both directions), kept here as the reference the matching stage is compared with.
std::vector<int> kdtree_nearest(const DescriptorMatrix& data, const DescriptorMatrix& queries, int threads) {
  const std::size_t dim = static_cast<std::size_t>(data.cols());
  flann::Matrix<float> data_m(const_cast<float*>(data.data()), static_cast<std::size_t>(data.rows()), dim);
  flann::KDTreeSingleIndex<flann::L2<float>> index(data_m, flann::KDTreeSingleIndexParams(10));
  index.buildIndex();
  flann::Matrix<float> query_m(const_cast<float*>(queries.data()), static_cast<std::size_t>(queries.rows()), dim);
  std::vector<int> nn(static_cast<std::size_t>(queries.rows()));
  std::vector<float> d2(nn.size());
  flann::Matrix<int> nn_m(nn.data(), nn.size(), 1);
  flann::Matrix<float> d2_m(d2.data(), d2.size(), 1);
  flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED);
  params.cores = threads;
  index.knnSearch(query_m, nn_m, d2_m, 1, params);
  return nn;
}

Correspondences kdtree_mutual(const DescriptorMatrix& source, const DescriptorMatrix& target, int threads) {
  const std::vector<int> s2t = kdtree_nearest(target, source, threads);
  const std::vector<int> t2s = kdtree_nearest(source, target, threads);
  Correspondences out;
  for (std::size_t s = 0; s < s2t.size(); ++s)
    if (s2t[s] >= 0 && t2s[static_cast<std::size_t>(s2t[s])] == static_cast<int>(s))
      out.push_back({static_cast<int>(s), s2t[s], 0.f});
  return out;
}

bool same_pairs(const Correspondences& a, const Correspondences& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].source != b[i].source || a[i].target != b[i].target) return false;
  return true;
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

// Matching and RANSAC of one described pair: what spherenet_register does after describing both clouds.
void time_pair_stages(const Options& o, const std::string& label, const Features& source, const Features& target,
                      int threads) {
  std::printf("\n%s descriptors, %d x %d keypoints:\n\n", label.c_str(), static_cast<int>(source.keypoints.size()),
              static_cast<int>(target.keypoints.size()));
  std::printf("| %-44s | %9s | %12s |\n|%s|%s|%s|\n", "stage (per pair)", "seconds", "matches",
              std::string(46, '-').c_str(), std::string(11, '-').c_str(), std::string(14, '-').c_str());
  Correspondences gemm, kdtree;
  const double t_gemm =
      best_of(o.repeat, [&] { gemm = match_descriptors(source.descriptors, target.descriptors, {}, threads); });
  const double t_kd =
      best_of(o.repeat, [&] { kdtree = kdtree_mutual(source.descriptors, target.descriptors, threads); });
  std::printf("| %-44s | %9.3f | %12zu |\n", "mutual matching, exact blocked GEMM", t_gemm, gemm.size());
  std::printf("| %-44s | %9.3f | %12zu |\n", "mutual matching, exact FLANN kd-tree (before)", t_kd, kdtree.size());
  std::printf("|   -> same correspondences: %-17s |           |              |\n",
              same_pairs(gemm, kdtree) ? "yes" : "NO");
  RansacResult sac;
  const double t_sac = best_of(
      o.repeat, [&] { sac = estimate_rigid_ransac(source.keypoints, target.keypoints, gemm, RansacConfig{}, 42); });
  std::printf("| %-44s | %9.3f | %12zu |\n", "RANSAC (PCL, 50k max, 5 cm) + refit", t_sac, sac.inliers.size());
  std::printf("|   -> iterations run: %-23d |           |              |\n", sac.iterations);
}

// Both descriptors of --cloud and --target through the Registrar, as a registration run makes them.
void time_matching(const Options& o, const Points& cloud, const std::string& target_path, const std::string& model_path,
                   int threads) {
  const Points target = load_cloud(target_path, 10).points;
  std::printf("\nmatching and RANSAC: --cloud against %s\n", target_path.c_str());
  for (const DescriptorKind kind : {DescriptorKind::Scnn, DescriptorKind::Fpfh}) {
    RegistrarConfig rc;
    rc.descriptor = kind;
    rc.model_path = model_path;
    rc.num_keypoints = o.keypoints;
    rc.num_threads = threads;
    rc.inference.batch_size = o.batch;
    const Registrar registrar(rc);
    const Features a = registrar.describe(cloud, 0), b = registrar.describe(target, 1);
    time_pair_stages(o, kind == DescriptorKind::Scnn ? registrar.model()->info().name : "FPFH", a, b, threads);
  }
}

// A/B of InferenceConfig::native_input_norm: the same network with the input normalisation done by
// libtorch's bf16 ops, timed in this process, and how far its descriptors are from the native path's.
void time_libtorch_input_norm(const std::string& path, InferenceConfig ic, int threads, const std::vector<float>& grids,
                              int n, int net_n, int repeat, double t_native, const ScnnModel& native) {
  ic.native_input_norm = false;
  const ScnnModel legacy(path, ic, threads);
  // Interleaved (native, libtorch, native, ...), best of each: a shared machine's load hits both alike.
  double t = 1e300;
  for (int r = 0; r < repeat; ++r) {
    t_native = std::min(t_native, best_of(1, [&] { native.describe(grids.data(), net_n); }) * n / net_n);
    t = std::min(t, best_of(1, [&] { legacy.describe(grids.data(), net_n); }) * n / net_n);
  }
  row("   native input normalisation (interleaved)", n, t_native);
  row("   input normalised by libtorch ops (interleaved)", n, t);
  const DescriptorMatrix a = native.describe(grids.data(), net_n), b = legacy.describe(grids.data(), net_n);
  int rows_differ = 0;
  for (int i = 0; i < net_n; ++i) rows_differ += (a.row(i) != b.row(i)) ? 1 : 0;
  std::printf("|   -> native / libtorch input normalisation    | %9.3f | %d of %d rows differ, max |d| %.2g |\n",
              t_native / t, rows_differ, net_n, static_cast<double>((a - b).cwiseAbs().maxCoeff()));
}

// The spheroid generator's best times: the reference front end and the fast one.
struct FrontEndTimes {
  double reference = 0.0, fast = 0.0;
};

// Patch extraction, LRF + voxelization and the whole generator (both front ends), one table row each.
FrontEndTimes time_front_end(const Points& cloud, const Points& keypoints, int threads, int repeat) {
  const int n = static_cast<int>(keypoints.size());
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
  FrontEndTimes t;
  t.reference = best_of(repeat, [&] { compute_spheroids(cloud, keypoints, sc, 1, grids, threads); });
  row("spheroid generator (all of the above)", n, t.reference);
  SpheroidConfig fast = sc;
  fast.front_end = FrontEnd::Fast;
  std::vector<float> fast_grids;
  t.fast = best_of(repeat, [&] { compute_spheroids(cloud, keypoints, fast, 1, fast_grids, threads); });
  row("spheroid generator, fast front end", n, t.fast);
  return t;
}

// One model's forward pass on one engine in one precision: first call and best repeat, GFLOP/s,
// generator / network; returns the descriptors of the timed patches.
DescriptorMatrix time_network(const Options& o, const std::string& path, NetworkEngine engine, bool bf16,
                              const Points& cloud, const Points& keypoints, int threads,
                              const FrontEndTimes& front_end) {
  const int n = static_cast<int>(keypoints.size());
  InferenceConfig ic;
  ic.batch_size = o.batch;
  ic.bf16 = bf16;
  ic.engine = engine;
  const ScnnModel model(path, ic, threads);
  SpheroidConfig msc = model.info().spheroid;
  msc.front_end = cli::front_end_of(o.front_end);
  std::vector<float> mgrids;
  compute_spheroids(cloud, keypoints, msc, 1, mgrids, threads);
  const int net_n = o.net_patches > 0 ? std::min(n, o.net_patches) : n;
  // First call as a registration run makes it (no warm-up), then the best of the repeats.
  const double t_first = best_of(1, [&] { model.describe(mgrids.data(), net_n); }) * n / net_n;
  DescriptorMatrix out;
  const double t_net = best_of(o.repeat, [&] { out = model.describe(mgrids.data(), net_n); }) * n / net_n;
  const std::string name = "network " + model.info().name + ", " + model.engine() +
                           (net_n < n ? " (from " + std::to_string(net_n) + " patches)" : "");
  row(name + ", first call", n, t_first);
  row(name, n, t_net);
  // The net's own count: the native engine's Winograd layers do fewer products for the same function, so on
  // AVX2 this is the rate of a direct convolution that took as long.
  if (model.info().flops_per_patch > 0.0)
    std::printf("|   -> GFLOP/s of the net's %.1f MFLOP/patch    | %9.1f |              |\n",
                model.info().flops_per_patch * 1e-6, model.info().flops_per_patch * n / t_net * 1e-9);
  if (model.info().inference_flops_per_patch > 0.0 && model.engine().rfind("libtorch", 0) == 0)
    std::printf("|   -> %s form, dense GFLOP/s (%.1f MFLOP) | %9.1f |              |\n",
                model.info().inference_form.c_str(), model.info().inference_flops_per_patch * 1e-6,
                model.info().inference_flops_per_patch * n / t_net * 1e-9);
  std::printf("|   -> spheroid generator / network time        | %9.3f |              |\n",
              (msc.front_end == FrontEnd::Fast ? front_end.fast : front_end.reference) / t_net);
  if (bf16) time_libtorch_input_norm(path, ic, threads, mgrids, n, net_n, o.repeat, t_net, model);
  return out;
}

// Each row's cosine with the reference's, the smallest.
double min_cosine(const DescriptorMatrix& a, const DescriptorMatrix& b) {
  double worst = 1.0;
  for (Eigen::Index i = 0; i < std::min(a.rows(), b.rows()); ++i)
    worst = std::min(worst, static_cast<double>(a.row(i).dot(b.row(i))) / (a.row(i).norm() * b.row(i).norm()));
  return worst;
}

// The stage table for one cloud (and the matching stages with a target).
int time_stages(const Options& o) {
  const auto defaults = o.cloud.empty() ? default_pair() : std::pair<std::string, std::string>{o.cloud, ""};
  const std::string cloud_path = defaults.first;
  const std::string target_path = o.target == "none" ? "" : (o.target.empty() ? defaults.second : o.target);
  const int threads = resolve_threads(o.threads);
  std::vector<std::string> models = o.models;
  if (models.empty() && !default_model_path().empty()) models.push_back(default_model_path());

  const Points cloud = load_cloud(cloud_path, 10).points;
  if (o.matching_only) {
    if (target_path.empty() || models.empty()) throw InputError("--matching-only needs a target cloud and a model");
    time_matching(o, cloud, target_path, models.front(), threads);
    return 0;
  }
  const Points keypoints = gather(cloud, random_keypoint_indices(cloud.size(), o.keypoints, o.seed));
  std::printf("cloud: %s (%zu points), %zu keypoints, %d threads\n\n", cloud_path.c_str(), cloud.size(),
              keypoints.size(), threads);
  std::printf("| %-44s | %9s | %12s |\n|%s|%s|%s|\n", "stage", "seconds", "patches/s", std::string(46, '-').c_str(),
              std::string(11, '-').c_str(), std::string(14, '-').c_str());
  const FrontEndTimes front_end = time_front_end(cloud, keypoints, threads, o.repeat);
  // The native engine and libtorch in fp32 (the reference every other is compared with), and libtorch's bf16
  // where --bf16 asks.
  for (const std::string& path : models) {
    const DescriptorMatrix ref =
        time_network(o, path, NetworkEngine::Libtorch, false, cloud, keypoints, threads, front_end);
    if (o.bf16) {
      const DescriptorMatrix bf =
          time_network(o, path, NetworkEngine::Libtorch, true, cloud, keypoints, threads, front_end);
      std::printf("|   -> smallest cosine to libtorch fp32          | %9.6f |              |\n", min_cosine(bf, ref));
    }
    if (model_has_native_form(path)) {
      const DescriptorMatrix nat =
          time_network(o, path, NetworkEngine::Native, false, cloud, keypoints, threads, front_end);
      std::printf("|   -> smallest cosine to libtorch fp32          | %9.6f |              |\n", min_cosine(nat, ref));
    }
  }
  if (!target_path.empty() && !models.empty()) time_matching(o, cloud, target_path, models.front(), threads);
  return 0;
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_microbench", "[options]",
                     "Measures, for N keypoints of one cloud: patch extraction (FLANN radius search + fixed-size\n"
                     "sampling), LRF + spherical voxelization, the whole spheroid generator, the network forward\n"
                     "pass of each --model given (first call and best repeat, GFLOP/s), and, with a second cloud,\n"
                     "mutual matching (blocked GEMM vs the FLANN kd-tree it replaced, outputs compared) and RANSAC;\n"
                     "prints seconds and patches/s. --compare fpfh times whole spherenet_register processes instead.");
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return 0;
  parser.write_config_if_requested();
  if (o.compare == "fpfh") return compare_pipelines(o, argv[0]);
  if (!o.pair.empty()) throw InputError("SOURCE TARGET are for --compare fpfh");
  return time_stages(o);
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_microbench", [&] { return run(argc, argv); });
}
