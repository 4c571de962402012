// SPDX-License-Identifier: BSD-3-Clause
// spherenet_patches: training shards of matching patch pairs from a dataset in the 3DMatch layout.
#include "cli_args.hpp"

#include <spherenet/eval/datasets.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/training/patch_pairs.hpp>
#include <spherenet/training/shard_export.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/npy.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

using namespace spherenet;
namespace fs = std::filesystem;

namespace {

const char* kAbout =
    R"(Writes training shards for the spherical CNN: for every ground-truth pair of a dataset in the 3DMatch
layout (fragments/<scene>/cloud_bin_N.ply + gt_result/<benchmark>/<scene>/gt.log) or the KITTI odometry
layout (sequences/SS/velodyne/NNNNNN.bin + poses/SS.txt, e.g. spherenet_synth --mode outdoor; pairs: every
--pair-stride-th scan with each later scan --pair-distance apart, poses used as they are), anchors in the
overlap and their corresponding points in the other fragment, both voxelised by the library's own spheroid
generator (the code inference uses). Every distance of the cut (match distance, anchor spacing, the
augmentation's noise and density) is set for R = 0.30 m and scales with --radius. Output, per shard of
--shard-size samples:
  shard_NNNNN_anchor.npy, shard_NNNNN_positive.npy   float16 [N, C, N_r, N_theta, N_phi]
  shard_NNNNN_points.npy                              float32 [N, 3] anchor positions (target frame)
  shard_NNNNN_pair.npy                                int32   [N] pair id (samples of a pair are contiguous)
and index.json with the grid configuration, the shards, and every parameter and the seed.

Job arrays: --shard K/N exports only the pairs i with i % N == K (each exactly as the whole run does) as a
shard folder OUT/part-K-of-N/; after all N ran, --merge --out OUT re-packs them into OUT, byte-identical
to one run without --shard.)";

struct Options {
  std::string dataset, out;
  std::string layout = "auto";
  std::vector<std::string> benchmarks = {"3DMatch", "3DLoMatch"};
  std::vector<int> kitti_sequences;  // empty: every sequence found
  std::pair<double, double> pair_distance = {5.0, 15.0};
  int pair_stride = 1;
  PatchPairConfig pairs;
  bool msf = false;
  std::string front_end = cli::front_end_name(kDefaultFrontEnd);  // the grids inference will see
  int shard_size = 4096;
  int max_pairs = 0;
  std::uint64_t seed = 1;
  int threads = 0;
  std::string shard;  // "K/N"
  bool merge = false;
};

void declare(cli::Parser& p, Options& o) {
  p.option("--dataset", o.dataset, "DIR", "dataset root (3DMatch or KITTI layout; required)");
  p.choice("--layout", o.layout, {"auto", "3dmatch", "kitti"},
           "layout of --dataset (auto: kitti if it has poses/ and sequences/)");
  p.list("--benchmark", o.benchmarks, "LIST", "3DMatch layout: gt lists to read, 3DMatch, 3DLoMatch or both");
  p.list("--kitti-sequences", o.kitti_sequences, 0, 99, "KITTI layout: sequences (default: every one found)");
  p.option("--pair-distance", o.pair_distance, cli::between(0.0, 1e4),
           "KITTI layout: MIN,MAX sensor distance of a pair (m)");
  p.option("--pair-stride", o.pair_stride, 1, 1000000, "KITTI layout: first scans of pairs every N scans");
  p.option("--out", o.out, "DIR", "output folder (created; required)");
  p.option("--patches-per-pair", o.pairs.patches_per_pair, 1, 1000000, "anchors per pair");
  p.option("--shard-size", o.shard_size, 1, 100000000, "samples per shard");
  p.option("--radius", o.pairs.spheroid.radius, cli::between(1e-4, 1e3),
           "patch radius (m); the cut's distances scale with it (R / 12 match distance, R / 3 anchor spacing)");
  p.option("--match-distance", o.pairs.match_distance, cli::between(1e-6, 1e3),
           "an anchor needs a point of the other fragment this close under the GT pose (m; default R / 12)");
  p.option("--anchor-spacing", o.pairs.min_anchor_spacing, cli::between(0.0, 1e4),
           "anchors of a pair at least this far apart (m; default R / 3)");
  p.option("--points", o.pairs.spheroid.points_per_patch, 1, 1000000, "points per patch");
  p.flag("--msf", o.msf, "multiscale-fusion grids (3 x 5 x 20 x 40) instead of 1 x 15 x 20 x 40");
  cli::declare_front_end_flag(p, o.front_end);
  p.option("--augment", o.pairs.augment.probability, cli::between(0.0, 1.0),
           "probability of augmenting each fragment (noise, outliers, density)");
  p.option("--max-pairs", o.max_pairs, 0, 2000000000, "stop after N pairs (0: all)");
  p.option("--seed", o.seed, "seed");
  p.option("--threads", o.threads, 0, 4096, "threads (0: OMP_NUM_THREADS or all cores)");
  p.section("job arrays");
  p.option("--shard", o.shard, "K/N",
           "export only part K of N (0 <= K < N): pairs i with i % N == K, into OUT/part-K-of-N/ "
           "(e.g. --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)");
  p.flag("--merge", o.merge,
         "re-pack OUT/part-*-of-N/ (all N parts, same flags) into OUT: byte-identical to one run without --shard; "
         "only --out is read");
}

int run_merge(const cli::Parser& p, const Options& o) {
  if (p.given("--shard")) throw InputError("--merge and --shard exclude each other (merge after all parts ran)");
  if (o.out.empty()) throw InputError("--merge needs --out DIR");
  const PatchMergeSummary m = merge_patch_parts(o.out);
  std::cout << "merged " << m.parts << " parts: " << m.totals.samples << " samples from " << m.totals.pairs_used
            << " pairs in " << m.shards << " shards to " << o.out << "\n";
  return 0;
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_patches", "--dataset DIR --out DIR [options]", kAbout);
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return 0;
  parser.write_config_if_requested();
  if (o.merge) return run_merge(parser, o);
  ExportPart part;
  if (parser.given("--shard")) {
    const cli::ShardOf s = cli::parse_shard("--shard", o.shard);
    part.index = s.index;
    part.count = s.count;
  }
  if (o.dataset.empty() || o.out.empty()) throw InputError("--dataset and --out are required (see --help)");
  for (const std::string& bench : o.benchmarks)
    if (bench != "3DMatch" && bench != "3DLoMatch") throw InputError("--benchmark: unknown '" + bench + "'");
  if (o.pair_distance.first > o.pair_distance.second) throw InputError("--pair-distance: MIN must not exceed MAX");
  const std::string& root = o.dataset;
  const fs::path out = export_root(o.out, part);
  PatchPairConfig& cfg = o.pairs;
  {  // distances follow R; an explicit flag wins
    const PatchPairConfig given = cfg;
    scale_patch_distances(cfg, given.spheroid.radius);
    if (parser.given("--match-distance")) cfg.match_distance = given.match_distance;
    if (parser.given("--anchor-spacing")) cfg.min_anchor_spacing = given.min_anchor_spacing;
  }
  const bool kitti = o.layout == "kitti" || (o.layout == "auto" && fs::is_directory(fs::path(root) / "poses") &&
                                             fs::is_directory(fs::path(root) / "sequences"));
  cfg.spheroid.voxel.msf = o.msf;
  cfg.spheroid.front_end = cli::front_end_of(o.front_end);
  VoxelConfig vc = cfg.spheroid.voxel;
  vc.radius = cfg.spheroid.radius;
  vc.validate();
  const long shard_size = o.shard_size;
  const long max_pairs = o.max_pairs;
  const std::uint64_t seed = o.seed;
  const int threads = o.threads;
  std::string benchmarks;
  for (const auto& b : o.benchmarks) benchmarks += (benchmarks.empty() ? "" : ",") + b;

  std::vector<eval::GtPair> pairs;
  std::vector<eval::Fragment> fragments;
  std::ostringstream pair_rule;  // for index.json
  if (kitti) {
    std::vector<int> seqs = o.kitti_sequences.empty() ? eval::kitti_sequences_in(root) : o.kitti_sequences;
    if (seqs.empty()) throw InputError("no KITTI sequences (poses/SS.txt + sequences/SS/) under '" + root + "'");
    const eval::Dataset d =
        eval::load_kitti_span(root, seqs, o.pair_distance.first, o.pair_distance.second, o.pair_stride);
    pairs = d.pairs;
    fragments = d.fragments;
    benchmarks = "KITTI";
    pair_rule << "  \"layout\": \"kitti\", \"sequences\": [";
    for (std::size_t i = 0; i < seqs.size(); ++i) pair_rule << (i ? ", " : "") << seqs[i];
    pair_rule << "], \"pair_distance\": [" << o.pair_distance.first << ", " << o.pair_distance.second
              << "], \"pair_stride\": " << o.pair_stride << ",\n";
    if (pairs.empty()) {
      std::ostringstream msg;
      msg << "no scan pairs " << o.pair_distance.first << ".." << o.pair_distance.second << " m apart in '" << root
          << "'";
      throw InputError(msg.str());
    }
  } else {
    for (const std::string& bench : o.benchmarks) {
      if (!fs::exists(fs::path(root) / "gt_result" / bench)) continue;
      const eval::Dataset d = eval::load_3dmatch(root, bench);
      for (const auto& p : d.pairs) pairs.push_back(p);
      for (const auto& f : d.fragments) fragments.push_back(f);
    }
    if (pairs.empty()) throw InputError("no gt pairs found under '" + root + "/gt_result' for " + benchmarks);
  }
  std::map<std::pair<std::string, int>, std::string> fragment_path;
  for (const auto& f : fragments)
    if (f.exists) fragment_path[{f.scene, f.id}] = f.path;

  fs::create_directories(out);
  ShardWriter writer(out.string(), static_cast<std::size_t>(shard_size),
                     {static_cast<std::size_t>(vc.channels()), static_cast<std::size_t>(vc.radial_bins_out()),
                      static_cast<std::size_t>(vc.n_theta), static_cast<std::size_t>(vc.n_phi)});
  std::map<std::pair<std::string, int>, Points> cache;  // a scene's fragments are reused by many pairs
  std::string cached_scene;
  auto cloud_of = [&](const std::string& scene, int id) -> const Points& {
    if (scene != cached_scene) {
      cache.clear();
      cached_scene = scene;
    }
    auto it = cache.find({scene, id});
    if (it == cache.end())
      it = cache.emplace(std::make_pair(scene, id), load_cloud(fragment_path.at({scene, id}), 10).points).first;
    return it->second;
  };

  Stopwatch watch;
  std::size_t samples = 0, used_pairs = 0, skipped = 0;
  const std::size_t total =
      max_pairs > 0 ? std::min<std::size_t>(pairs.size(), static_cast<std::size_t>(max_pairs)) : pairs.size();
  const std::size_t mine = part.active() ? (total + part.count - 1 - part.index) / part.count : total;
  std::size_t done = 0;
  for (std::size_t k = 0; k < total; ++k) {
    if (!part.contains(k)) continue;  // another part's pair; pair k's seed is mix_seed(seed, k) in every part
    const eval::GtPair& p = pairs[k];
    if (!fragment_path.count({p.scene, p.target}) || !fragment_path.count({p.scene, p.source})) {
      ++skipped;
      std::cerr << "  skipping " << p.scene << " " << p.target << "-" << p.source << ": fragment missing\n";
      continue;
    }
    const std::uint64_t pair_seed = mix_seed(seed, k);
    const Points target = augment_fragment(cloud_of(p.scene, p.target), cfg.augment, mix_seed(pair_seed, 10));
    const Points source = augment_fragment(cloud_of(p.scene, p.source), cfg.augment, mix_seed(pair_seed, 11));
    const PatchPairs pp = sample_patch_pairs(target, source, p.T_gt, cfg, pair_seed, threads);
    writer.add(pp, static_cast<int>(k));
    samples += static_cast<std::size_t>(pp.count);
    ++used_pairs;
    const double el = watch.seconds();
    ++done;
    std::cerr << "\r[" << done << "/" << mine << "] " << samples << " samples, " << std::fixed << std::setprecision(0)
              << el << " s elapsed, ETA " << el / done * (mine - done) << " s   " << std::flush;
  }
  writer.flush();
  std::cerr << "\n";

  std::ostringstream head;
  head << "{\n  \"format\": 1,\n  \"dataset\": " << json_quoted(root)
       << ",\n  \"benchmarks\": " << json_quoted(benchmarks) << ",\n"
       << pair_rule.str() << "  \"seed\": " << seed << ",\n  \"grid\": {\"channels\": " << vc.channels()
       << ", \"n_r\": " << vc.n_r << ", \"n_theta\": " << vc.n_theta << ", \"n_phi\": " << vc.n_phi
       << ", \"msf\": " << (vc.msf ? "true" : "false") << ", \"radius\": " << vc.radius
       << ", \"points_per_patch\": " << cfg.spheroid.points_per_patch << "},\n"
       << "  \"patches_per_pair\": " << cfg.patches_per_pair << ", \"match_distance\": " << cfg.match_distance
       << ", \"min_anchor_spacing\": " << cfg.min_anchor_spacing
       << ",\n  \"augment\": {\"probability\": " << cfg.augment.probability
       << ", \"gaussian_sigma_max\": " << cfg.augment.gaussian_sigma_max
       << ", \"depth_sigma_max\": " << cfg.augment.depth_sigma_max
       << ", \"outlier_ratio_max\": " << cfg.augment.outlier_ratio_max
       << ", \"density_voxel_max\": " << cfg.augment.density_voxel_max;
  if (kitti)  // new keys only where the layout is new, so 3DMatch-layout index files stay as they were
    head << ", \"sigma_min\": " << cfg.augment.sigma_min << ", \"outlier_sigma\": " << cfg.augment.outlier_sigma
         << ", \"density_voxel_min\": " << cfg.augment.density_voxel_min;
  head << "},\n";
  write_shard_index((out / "index.json").string(), head.str(), part, static_cast<std::size_t>(shard_size),
                    {used_pairs, skipped, samples}, writer.shards());
  std::cout << "wrote " << samples << " samples from " << used_pairs << " pairs in " << writer.shards().size()
            << " shards to " << out.string() << " (" << std::fixed << std::setprecision(1) << watch.seconds()
            << " s)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_patches", [&] { return run(argc, argv); });
}
