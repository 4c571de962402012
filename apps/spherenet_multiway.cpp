// SPDX-License-Identifier: BSD-3-Clause
// spherenet_multiway: registration of a scene of many scans into one map through a pose graph.
#include "cli_args.hpp"
#include "multiway_mpi.hpp"
#include "pipeline_flags.hpp"

#include <spherenet/io/cloud_io.hpp>
#include <spherenet/multiway/scene_io.hpp>
#include <spherenet/multiway/scene_map.hpp>
#include <spherenet/multiway/scene_registrar.hpp>
#include <spherenet/util/job_part.hpp>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <set>
#include <tuple>
#include <sstream>

using namespace spherenet;
namespace fs = std::filesystem;

namespace {

struct Options {
  cli::PipelineOptions pipeline;
  MultiwayConfig multiway;
  std::vector<std::string> inputs;  // scans or folders
  std::string list, out, shard;
  double map_voxel = 0.0;
  bool quiet = false, merge = false, describe_only = false;
};

void declare(cli::Parser& p, Options& o) {
  p.positionals(o.inputs, 0, 1000000, "SCAN... (files, or folders of scans)");
  p.option("--list", o.list, "FILE", "more scans: one path per line (relative to the list's folder)");
  p.option("--out", o.out, "DIR", "output folder (required; created if missing)");
  cli::declare_pipeline_flags(p, o.pipeline);
  p.section("scene");
  PairingConfig& pairing = o.multiway.pairing;
  p.option("--all-pairs", pairing.all_pairs_max_scans, 2, 1000000, "register every pair up to this many scans");
  p.option("--sequential", pairing.sequential_window, 1, 1000000,
           "beyond --all-pairs: each scan with the K scans that follow it");
  p.option("--loop-candidates", pairing.loop_candidates, 0, 1000000,
           "beyond --all-pairs: each scan with its M nearest scans by global descriptor too");
  p.option("--max-rotation", o.multiway.graph.max_rotation_deg, cli::positive(180.0),
           "drop an edge that disagrees with the optimised poses by more than this (deg)");
  p.option("--max-translation", o.multiway.graph.max_translation_radii, cli::positive(1000.0),
           "... or moves its inliers by more than this many support radii R");
  p.option("--cache", o.multiway.cache_dir, "DIR",
           "keep each scan's descriptors here; a re-run describes only new scans");
  p.option("--map-voxel", o.map_voxel, cli::between(0.0, 1000.0), "map.ply / map.png voxel (m); 0: R / 6");
  p.flag("--quiet", o.quiet, "no progress on stderr");
  p.section("job arrays (docs/multiway.md)");
  p.option("--shard", o.shard, "K/N",
           "register only the pairs p with p % N == K into DIR/part-K-of-N/edges.json (e.g. --shard "
           "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)");
  p.flag("--describe-only", o.describe_only,
         "with --shard and --cache: describe scans s with s % N == K into the cache");
  p.flag("--merge", o.merge, "join DIR/part-*-of-N/edges.json (same scans and flags), optimise and write the outputs");
  p.expert_section("scene, expert");
  p.option("--corroboration", o.multiway.graph.corroboration_confidence, cli::between(-1.0, 2.0),
           "keep a pair the pairwise verdict held back, from this confidence on, where cycles of other pairs "
           "confirm it (docs/multiway.md); -1: the confidence model's corroboration threshold, above 1: never");
  p.epilog(R"(Outputs in DIR: poses.json, trajectory.log, poses_kitti.txt, pose_graph.g2o, pose_graph.json (Open3D),
map.ply, map.png (docs/multiway.md). Under mpirun, the ranks share the describe and pair stages; rank 0 writes.

exit codes: 0 done, 2 bad input or arguments, 1 internal error.
)");
}

bool is_cloud_file(const fs::path& p) {
  static const std::set<std::string> kExtensions = {".ply", ".pcd", ".las", ".xyz", ".txt", ".csv", ".bin"};
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return kExtensions.count(ext) > 0;
}

// "cloud_bin_2" before "cloud_bin_10": digit runs compare as numbers, so a folder keeps its sequence order.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      const std::string na = a.substr(i, ei - i), nb = b.substr(j, ej - j);
      const std::size_t za = na.find_first_not_of('0'), zb = nb.find_first_not_of('0');
      const std::string ta = za == std::string::npos ? "" : na.substr(za),
                        tb = zb == std::string::npos ? "" : nb.substr(zb);
      if (ta.size() != tb.size()) return ta.size() < tb.size();
      if (ta != tb) return ta < tb;
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void add_input(const std::string& input, std::vector<std::string>& scans) {
  if (!fs::is_directory(input)) {
    scans.push_back(input);
    return;
  }
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(input))
    if (entry.is_regular_file() && is_cloud_file(entry.path())) files.push_back(entry.path().string());
  if (files.empty()) throw InputError(input + ": a folder without point-cloud files");
  std::sort(files.begin(), files.end(), natural_less);
  scans.insert(scans.end(), files.begin(), files.end());
}

std::vector<std::string> scan_paths(const Options& o) {
  std::vector<std::string> scans;
  for (const auto& input : o.inputs) add_input(input, scans);
  if (!o.list.empty()) {
    std::ifstream in(o.list);
    if (!in) throw InputError("--list " + o.list + ": cannot read");
    const fs::path base = fs::path(o.list).parent_path();
    for (std::string line; std::getline(in, line);) {
      line.erase(line.find_last_not_of(" \t\r") + 1);
      if (line.empty() || line[0] == '#') continue;
      add_input(fs::path(line).is_absolute() ? line : (base / line).string(), scans);
    }
  }
  if (scans.size() < 2) throw InputError("need at least 2 scans, got " + std::to_string(scans.size()));
  std::set<std::string> seen;
  for (const auto& s : scans) {
    std::error_code ec;
    const std::string canonical = fs::weakly_canonical(s, ec).string();
    if (!seen.insert(ec ? s : canonical).second) throw InputError(s + ": given twice (duplicate scan)");
  }
  return scans;
}

}  // namespace

namespace {

// Progress lines on stderr; under MPI each rank's carry its rank.
struct Progress {
  bool quiet = false;
  mpi::World world;
  void operator()(const std::string& line) const {
    if (quiet) return;
    std::ostringstream os;
    if (world.size > 1) os << "rank " << world.rank << ": ";
    os << line << "\n";
    std::cerr << os.str() << std::flush;
  }
};

std::vector<ScanInput> read_scans(const std::vector<std::string>& paths) {
  std::vector<ScanInput> scans;
  for (const auto& path : paths) {
    RawCloud cloud = read_cloud(path, 10);
    for (const auto& w : cloud.warnings) std::cerr << "spherenet_multiway: warning: " << path << ": " << w << "\n";
    scans.push_back({path, std::move(cloud.points), file_content_hash(path)});
  }
  return scans;
}

std::string count_of(std::size_t k, std::size_t n) {
  return "[" + std::to_string(k + 1) + "/" + std::to_string(n) + "]";
}

// Records (index, bytes) in one string, and back: what a rank hands the others.
void pack(std::string& out, std::uint64_t index, const std::string& bytes) {
  const std::uint64_t size = bytes.size();
  out.append(reinterpret_cast<const char*>(&index), 8).append(reinterpret_cast<const char*>(&size), 8).append(bytes);
}
std::vector<std::pair<std::uint64_t, std::string>> unpack(const std::string& in) {
  std::vector<std::pair<std::uint64_t, std::string>> records;
  for (std::size_t at = 0; at + 16 <= in.size();) {
    std::uint64_t index = 0, size = 0;
    std::copy_n(in.data() + at, 8, reinterpret_cast<char*>(&index));
    std::copy_n(in.data() + at + 8, 8, reinterpret_cast<char*>(&size));
    records.emplace_back(index, in.substr(at + 16, size));
    at += 16 + size;
  }
  return records;
}

// Every scan's features on every rank: each describes its share (JobPart's rule over scans), then all swap.
std::vector<ScanFeatures> describe_stage(const SceneRegistrar& scene, const std::vector<ScanInput>& scans,
                                         const Progress& progress) {
  const JobPart share{progress.world.rank, progress.world.size > 1 ? progress.world.size : 0};
  std::vector<ScanFeatures> features(scans.size());
  std::string mine;
  for (std::size_t s = 0; s < scans.size(); ++s) {
    if (!share.contains(s)) continue;
    const bool cached = scene.cached(scans[s]);
    progress(count_of(s, scans.size()) + " describe scan " + scans[s].name + (cached ? " (cached)" : ""));
    features[s] = scene.describe(scans[s]);
    if (share.active()) pack(mine, s, encode_scan_features(scans[s].name, features[s]));
  }
  if (!share.active()) return features;
  for (const std::string& part : mpi::all_gather(mine))
    for (const auto& [s, bytes] : unpack(part)) {
      auto f = decode_scan_features(bytes, scans[s].name);
      if (!f) throw std::runtime_error("MPI: scan " + scans[s].name + " arrived damaged");
      features[s] = std::move(*f);
    }
  return features;
}

std::string edge_line(const GraphEdge& e) {
  std::ostringstream os;
  os << "pair " << e.i << "-" << e.j << ": ";
  if (!e.converged) return os.str() + "no transform";
  os << (e.trusted ? "trusted" : "not trusted") << ", confidence " << std::fixed << std::setprecision(3) << e.confidence
     << ", " << e.num_inliers << " inliers";
  return os.str();
}

// The edges of the pairs `part` holds, in pair order.
std::vector<GraphEdge> align_stage(const SceneRegistrar& scene, const std::vector<ScanFeatures>& features,
                                   const std::vector<std::pair<int, int>>& pairs, const JobPart& part,
                                   const Progress& progress) {
  std::vector<GraphEdge> edges;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (!part.contains(k)) continue;
    const auto [i, j] = pairs[k];
    bool cached = false;
    edges.push_back(scene.align_pair(i, j, features[i], features[j], &cached));
    progress(count_of(k, pairs.size()) + " " + edge_line(edges.back()) + (cached ? " (cached)" : ""));
  }
  return edges;
}

// Every pipeline setting as resolved for the run (the scale as a number), as --write-config writes them, less
// the thread count and --icp (pair results depend on neither; --icp refines the graph's edges after the pairs):
// what the pair cache keys results by.
std::string pipeline_settings(const RunSetup& setup) {
  cli::PipelineOptions o;
  cli::Parser p("spherenet_multiway", "", "");
  cli::declare_pipeline_flags(p, o);
  cli::adopt_resolved(setup, o);
  std::string text;
  std::istringstream lines(p.config_text());
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("threads =", 0) != 0 && line.rfind("icp =", 0) != 0) text += line + "\n";
  return text;
}

// What parts of one run share: a merge refuses parts made otherwise.
std::string run_settings(const SceneRegistrar& scene) {
  const PairingConfig& p = scene.config().pairing;
  return pipeline_settings(scene.setup()) + "all-pairs = " + std::to_string(p.all_pairs_max_scans) +
         "\nsequential = " + std::to_string(p.sequential_window) +
         "\nloop-candidates = " + std::to_string(p.loop_candidates) + "\n";
}

EdgeFile edge_file_of(const std::vector<ScanInput>& scans, const SceneRegistrar& scene, std::size_t pairs_total,
                      std::vector<GraphEdge> edges) {
  EdgeFile file;
  for (const auto& s : scans) file.scans.push_back(s.name);
  file.settings = run_settings(scene);
  file.pairs_total = pairs_total;
  file.edges = std::move(edges);
  return file;
}

// Every rank's edges to every rank, in pair order (as one process makes them).
std::vector<GraphEdge> gather_edges(const std::vector<ScanInput>& scans, const SceneRegistrar& scene,
                                    std::size_t pairs_total, std::vector<GraphEdge> mine) {
  std::vector<GraphEdge> all;
  for (const std::string& text :
       mpi::all_gather(edge_file_json(edge_file_of(scans, scene, pairs_total, std::move(mine)))))
    for (GraphEdge& e : parse_edge_file(text, "MPI edges").edges) all.push_back(std::move(e));
  std::sort(all.begin(), all.end(),
            [](const GraphEdge& a, const GraphEdge& b) { return std::tie(a.i, a.j) < std::tie(b.i, b.j); });
  return all;
}

}  // namespace

namespace {

// The part folders DIR/part-K-of-N of one run, all N of them, read and checked against this run.
std::vector<GraphEdge> merge_parts(const std::string& out_dir, const std::vector<ScanInput>& scans,
                                   const SceneRegistrar& scene) {
  std::map<int, EdgeFile> parts;
  int count = -1;
  for (const auto& entry : fs::directory_iterator(out_dir)) {
    int k = 0, n = 0;
    char tail = 0;
    if (std::sscanf(entry.path().filename().c_str(), "part-%d-of-%d%c", &k, &n, &tail) != 2) continue;
    if (count >= 0 && n != count)
      throw InputError(out_dir + ": parts of different counts (" + std::to_string(count) + ", " + std::to_string(n) +
                       ")");
    count = n;
    const std::string file = (entry.path() / "edges.json").string();
    std::ifstream in(file);
    if (!in) throw InputError(file + ": missing (did part " + std::to_string(k) + " finish?)");
    std::stringstream text;
    text << in.rdbuf();
    parts[k] = parse_edge_file(text.str(), file);
  }
  if (count < 0) throw InputError(out_dir + ": no part-K-of-N folders to merge");
  if (static_cast<int>(parts.size()) != count)
    throw InputError(out_dir + ": " + std::to_string(parts.size()) + " of " + std::to_string(count) + " parts present");
  const EdgeFile expected = edge_file_of(scans, scene, 0, {});
  std::vector<GraphEdge> edges;
  for (auto& [k, part] : parts) {
    if (part.scans != expected.scans)
      throw InputError("part " + std::to_string(k) + ": made from other scans than this merge's");
    if (part.settings != expected.settings)
      throw InputError("part " + std::to_string(k) + ": made with other settings (" + part.settings + ")");
    if (part.pairs_total != parts.begin()->second.pairs_total)
      throw InputError("part " + std::to_string(k) + ": another pair list");
    for (GraphEdge& e : part.edges) edges.push_back(std::move(e));
  }
  std::sort(edges.begin(), edges.end(),
            [](const GraphEdge& a, const GraphEdge& b) { return std::tie(a.i, a.j) < std::tie(b.i, b.j); });
  if (edges.size() != parts.begin()->second.pairs_total)
    throw InputError(out_dir + ": the parts hold " + std::to_string(edges.size()) + " of " +
                     std::to_string(parts.begin()->second.pairs_total) + " pairs");
  return edges;
}

void print_summary(const SceneResult& r) {
  std::size_t registered = 0, trusted = 0, corroborated = 0, dropped = 0;
  int components = 0;
  for (const ScanPose& s : r.scans) {
    registered += s.registered;
    components = std::max(components, s.component + 1);
  }
  for (const GraphEdge& e : r.edges) {
    trusted += e.trusted;
    corroborated += e.corroborated && e.status == EdgeStatus::Kept;
    dropped += e.status == EdgeStatus::Inconsistent;
  }
  std::cout << "registered " << registered << " of " << r.scans.size() << " scans in " << components
            << " component(s); pairs tried " << r.edges.size() << ", trusted " << trusted << ", corroborated by cycles "
            << corroborated << ", dropped as inconsistent " << dropped << "; optimisations " << r.optimisations << "\n";
  for (const ScanPose& s : r.scans)
    if (!s.registered) std::cout << "not registered: " << s.name << "\n";
  for (const GraphEdge& e : r.edges)
    if (e.status == EdgeStatus::Inconsistent)
      std::cout << "dropped edge " << e.i << "-" << e.j << ": " << e.reason << "\n";
}

void write_outputs(const Options& o, const SceneResult& result, const std::vector<ScanInput>& scans) {
  const fs::path dir(o.out);
  cli::write_file((dir / "poses.json").string(), poses_json(result));
  cli::write_file((dir / "trajectory.log").string(), trajectory_log(result));
  cli::write_file((dir / "poses_kitti.txt").string(), kitti_poses(result));
  cli::write_file((dir / "pose_graph.g2o").string(), g2o_graph(result));
  cli::write_file((dir / "pose_graph.json").string(), open3d_pose_graph(result));
  const SceneMap map = build_scene_map(result, scans, o.map_voxel > 0 ? o.map_voxel : result.radius / 6.0);
  cli::write_file_with((dir / "map.ply").string(), [&](const std::string& file) { write_map_ply(file, map); });
  cli::write_file_with((dir / "map.png").string(), [&](const std::string& file) { write_map_png(file, result, map); });
}

void prepare_out_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw InputError("--out " + dir + ": cannot create the folder");
  cli::check_writable((fs::path(dir) / "poses.json").string(), "--out");
}

JobPart shard_part(const Options& o) {
  if (o.shard.empty()) return {};
  const cli::ShardOf s = cli::parse_shard("--shard", o.shard);
  return {s.index, s.count};
}

void check_modes(const cli::Parser& p, const Options& o, const mpi::World& world) {
  if (o.out.empty()) throw InputError("--out DIR is required");
  if (world.size > 1 && (p.given("--shard") || o.merge))
    throw InputError("--shard and --merge are for job arrays; under mpirun the ranks share the work by themselves");
  if (o.merge && p.given("--shard"))
    throw InputError("--merge and --shard exclude each other (merge after all parts ran)");
  if (o.describe_only && (!p.given("--shard") || o.multiway.cache_dir.empty()))
    throw InputError("--describe-only needs --shard K/N and --cache DIR (the parts that align read the cache)");
}

// --describe-only: this part's scans into the cache, for the pair parts that follow.
int describe_share(const SceneRegistrar& scene, const std::vector<ScanInput>& scans, const JobPart& part,
                   const Progress& progress) {
  for (std::size_t s = 0; s < scans.size(); ++s) {
    if (!part.contains(s)) continue;
    progress(count_of(s, scans.size()) + " describe scan " + scans[s].name);
    scene.describe(scans[s]);
  }
  return 0;
}

int run(int argc, char** argv, const mpi::World& world) {
  Options o;
  cli::Parser parser(
      "spherenet_multiway", "SCAN... --out DIR [options]",
      "Registers a scene of many scans into one map: pairwise registration of candidate pairs, then a "
      "pose graph over the trusted pairs and those that cycles of other pairs confirm; scans no such pair "
      "joins stay unregistered.");
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return 0;
  check_modes(parser, o, world);
  const RegistrationOptions options = cli::registration_options(parser, o.pipeline);
  o.multiway.refine = options.refine_icp;  // --icp: the kept pairs, once the graph is solved (edge_refinement.hpp)
  const JobPart part = shard_part(o);
  const std::string part_dir = part_folder(o.out, part, "--shard");
  // On every rank: one that cannot write fails before the exchanges. A describe part writes only the cache.
  prepare_out_dir(o.describe_only ? o.out : part_dir);
  const Progress progress{o.quiet, world};
  const std::vector<ScanInput> scans = read_scans(scan_paths(o));
  RunSetup setup = prepare_run(options, scans[0].points, scans[1].points);
  o.multiway.pair_settings = pipeline_settings(setup);
  cli::adopt_resolved(setup, o.pipeline);  // --write-config writes the run's own settings (R as a number)
  if (world.rank == 0) parser.write_config_if_requested();
  const SceneRegistrar scene(std::move(setup), o.multiway);
  if (o.describe_only) return describe_share(scene, scans, part, progress);
  std::vector<GraphEdge> edges;
  if (o.merge) {
    edges = merge_parts(o.out, scans, scene);
  } else {
    const std::vector<ScanFeatures> features = describe_stage(scene, scans, progress);
    const auto pairs = scene.pairs(features);
    const JobPart share = part.active() ? part : JobPart{world.rank, world.size > 1 ? world.size : 0};
    edges = align_stage(scene, features, pairs, share, progress);
    if (part.active()) {
      cli::write_file((fs::path(part_dir) / "edges.json").string(),
                      edge_file_json(edge_file_of(scans, scene, pairs.size(), std::move(edges))));
      return 0;
    }
    if (world.size > 1) edges = gather_edges(scans, scene, pairs.size(), std::move(edges));
  }
  if (world.rank != 0) return 0;
  progress(scene.solve_step());
  const SceneResult result = scene.solve(scans, std::move(edges));
  write_outputs(o, result, scans);
  print_summary(result);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int code = cli::run_app("spherenet_multiway", [&] {
    const mpi::World world = mpi::join(argc, argv);
    return run(argc, argv, world);
  });
  mpi::leave(code);
  return code;
}
