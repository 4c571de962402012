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

// --shard K/N, or the whole run.
ExportPart part_of(const cli::Parser& p, const Options& o) {
  ExportPart part;
  if (p.given("--shard")) {
    const cli::ShardOf s = cli::parse_shard("--shard", o.shard);
    part.index = s.index;
    part.count = s.count;
  }
  return part;
}

void check_options(const Options& o) {
  if (o.dataset.empty() || o.out.empty()) throw InputError("--dataset and --out are required (see --help)");
  for (const std::string& bench : o.benchmarks)
    if (bench != "3DMatch" && bench != "3DLoMatch") throw InputError("--benchmark: unknown '" + bench + "'");
  if (o.pair_distance.first > o.pair_distance.second) throw InputError("--pair-distance: MIN must not exceed MAX");
}

// The pair sampling settings: distances follow R, an explicit flag wins.
PatchPairConfig pair_config(const cli::Parser& p, const Options& o) {
  PatchPairConfig cfg = o.pairs;
  scale_patch_distances(cfg, o.pairs.spheroid.radius);
  if (p.given("--match-distance")) cfg.match_distance = o.pairs.match_distance;
  if (p.given("--anchor-spacing")) cfg.min_anchor_spacing = o.pairs.min_anchor_spacing;
  cfg.spheroid.voxel.msf = o.msf;
  cfg.spheroid.front_end = cli::front_end_of(o.front_end);
  return cfg;
}

// The pairs to export and where their fragments are, with the index.json lines that say how they were chosen.
struct PairSet {
  std::vector<eval::GtPair> pairs;
  std::map<std::pair<std::string, int>, std::string> fragment_path;
  std::string benchmarks;  // "3DMatch,3DLoMatch" or "KITTI"
  std::string pair_rule;   // index.json lines (KITTI: layout, sequences, pair distance and stride)
};

void set_fragments(PairSet& set, const std::vector<eval::Fragment>& fragments) {
  for (const auto& f : fragments)
    if (f.exists) set.fragment_path[{f.scene, f.id}] = f.path;
}

PairSet kitti_pairs(const Options& o) {
  const std::vector<int> seqs = o.kitti_sequences.empty() ? eval::kitti_sequences_in(o.dataset) : o.kitti_sequences;
  if (seqs.empty()) throw InputError("no KITTI sequences (poses/SS.txt + sequences/SS/) under '" + o.dataset + "'");
  const eval::Dataset d =
      eval::load_kitti_span(o.dataset, seqs, o.pair_distance.first, o.pair_distance.second, o.pair_stride);
  PairSet set;
  set.pairs = d.pairs;
  set_fragments(set, d.fragments);
  set.benchmarks = "KITTI";
  std::ostringstream rule;
  rule << "  \"layout\": \"kitti\", \"sequences\": [";
  for (std::size_t i = 0; i < seqs.size(); ++i) rule << (i ? ", " : "") << seqs[i];
  rule << "], \"pair_distance\": [" << o.pair_distance.first << ", " << o.pair_distance.second
       << "], \"pair_stride\": " << o.pair_stride << ",\n";
  set.pair_rule = rule.str();
  if (set.pairs.empty()) {
    std::ostringstream msg;
    msg << "no scan pairs " << o.pair_distance.first << ".." << o.pair_distance.second << " m apart in '" << o.dataset
        << "'";
    throw InputError(msg.str());
  }
  return set;
}

PairSet match_pairs(const Options& o) {
  PairSet set;
  for (const auto& b : o.benchmarks) set.benchmarks += (set.benchmarks.empty() ? "" : ",") + b;
  std::vector<eval::Fragment> fragments;
  for (const std::string& bench : o.benchmarks) {
    if (!fs::exists(fs::path(o.dataset) / "gt_result" / bench)) continue;
    const eval::Dataset d = eval::load_3dmatch(o.dataset, bench);
    for (const auto& p : d.pairs) set.pairs.push_back(p);
    for (const auto& f : d.fragments) fragments.push_back(f);
  }
  if (set.pairs.empty())
    throw InputError("no gt pairs found under '" + o.dataset + "/gt_result' for " + set.benchmarks);
  set_fragments(set, fragments);
  return set;
}

struct ExportCounts {
  std::size_t used_pairs = 0, skipped = 0, samples = 0;
};

// Samples this part's pairs into the shards, with progress on stderr.
ExportCounts export_pairs(const Options& o, const PatchPairConfig& cfg, const PairSet& set, const ExportPart& part,
                          ShardWriter& writer, const Stopwatch& watch) {
  std::map<std::pair<std::string, int>, Points> cache;  // a scene's fragments are reused by many pairs
  std::string cached_scene;
  auto cloud_of = [&](const std::string& scene, int id) -> const Points& {
    if (scene != cached_scene) {
      cache.clear();
      cached_scene = scene;
    }
    auto it = cache.find({scene, id});
    if (it == cache.end())
      it = cache.emplace(std::make_pair(scene, id), load_cloud(set.fragment_path.at({scene, id}), 10).points).first;
    return it->second;
  };
  ExportCounts c;
  const std::size_t total =
      o.max_pairs > 0 ? std::min(set.pairs.size(), static_cast<std::size_t>(o.max_pairs)) : set.pairs.size();
  const std::size_t mine = part.active() ? (total + part.count - 1 - part.index) / part.count : total;
  std::size_t done = 0;
  for (std::size_t k = 0; k < total; ++k) {
    if (!part.contains(k)) continue;  // another part's pair; pair k's seed is mix_seed(seed, k) in every part
    const eval::GtPair& p = set.pairs[k];
    if (!set.fragment_path.count({p.scene, p.target}) || !set.fragment_path.count({p.scene, p.source})) {
      ++c.skipped;
      std::cerr << "  skipping " << p.scene << " " << p.target << "-" << p.source << ": fragment missing\n";
      continue;
    }
    const std::uint64_t pair_seed = mix_seed(o.seed, k);
    const Points target = augment_fragment(cloud_of(p.scene, p.target), cfg.augment, mix_seed(pair_seed, 10));
    const Points source = augment_fragment(cloud_of(p.scene, p.source), cfg.augment, mix_seed(pair_seed, 11));
    const PatchPairs pp = sample_patch_pairs(target, source, p.T_gt, cfg, pair_seed, o.threads);
    writer.add(pp, static_cast<int>(k));
    c.samples += static_cast<std::size_t>(pp.count);
    ++c.used_pairs;
    const double el = watch.seconds();
    ++done;
    std::cerr << "\r[" << done << "/" << mine << "] " << c.samples << " samples, " << std::fixed << std::setprecision(0)
              << el << " s elapsed, ETA " << el / done * (mine - done) << " s   " << std::flush;
  }
  writer.flush();
  std::cerr << "\n";
  return c;
}

// index.json up to the part line: the dataset, the pair rule, the grid and every sampling parameter.
std::string index_head(const Options& o, const PatchPairConfig& cfg, const VoxelConfig& vc, const PairSet& set,
                       bool kitti) {
  std::ostringstream head;
  head << "{\n  \"format\": 1,\n  \"dataset\": " << json_quoted(o.dataset)
       << ",\n  \"benchmarks\": " << json_quoted(set.benchmarks) << ",\n"
       << set.pair_rule << "  \"seed\": " << o.seed << ",\n  \"grid\": {\"channels\": " << vc.channels()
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
  return head.str();
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_patches", "--dataset DIR --out DIR [options]", kAbout);
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return 0;
  parser.write_config_if_requested();
  if (o.merge) return run_merge(parser, o);
  const ExportPart part = part_of(parser, o);
  check_options(o);
  const fs::path out = export_root(o.out, part);
  const PatchPairConfig cfg = pair_config(parser, o);
  const fs::path root = o.dataset;
  const bool kitti = o.layout == "kitti" ||
                     (o.layout == "auto" && fs::is_directory(root / "poses") && fs::is_directory(root / "sequences"));
  VoxelConfig vc = cfg.spheroid.voxel;
  vc.radius = cfg.spheroid.radius;
  vc.validate();
  const PairSet set = kitti ? kitti_pairs(o) : match_pairs(o);

  fs::create_directories(out);
  ShardWriter writer(out.string(), static_cast<std::size_t>(o.shard_size),
                     {static_cast<std::size_t>(vc.channels()), static_cast<std::size_t>(vc.radial_bins_out()),
                      static_cast<std::size_t>(vc.n_theta), static_cast<std::size_t>(vc.n_phi)});
  Stopwatch watch;
  const ExportCounts c = export_pairs(o, cfg, set, part, writer, watch);
  write_shard_index((out / "index.json").string(), index_head(o, cfg, vc, set, kitti), part,
                    static_cast<std::size_t>(o.shard_size), {c.used_pairs, c.skipped, c.samples}, writer.shards());
  std::cout << "wrote " << c.samples << " samples from " << c.used_pairs << " pairs in " << writer.shards().size()
            << " shards to " << out.string() << " (" << std::fixed << std::setprecision(1) << watch.seconds()
            << " s)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_patches", [&] { return run(argc, argv); });
}
