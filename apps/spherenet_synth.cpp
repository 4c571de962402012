// SPDX-License-Identifier: BSD-3-Clause
// spherenet_synth: synthetic RGB-D and LiDAR scan datasets with exact ground truth.
// --mode indoor (default): flags -> IndoorDatasetConfig -> generate_indoor_dataset (3DMatch layout).
// --mode outdoor: flags -> OutdoorDatasetConfig -> generate_outdoor_dataset (KITTI odometry layout).
// Exit codes: 0 ok, 2 bad input / arguments, 1 internal error.
#include "cli_args.hpp"

#include <spherenet/synth/dataset.hpp>
#include <spherenet/synth/kitti_writer.hpp>
#include <spherenet/synth/mesh.hpp>
#include <spherenet/types.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

using namespace spherenet;
using namespace spherenet::synth;

namespace {

const char* const kApp = "spherenet_synth";

// ---------------------------------------------------------------- flags of both modes

struct Common {
  std::string mode;
  int threads = 0;
  bool quiet = false;
  std::string shard;  // "K/N"
  bool merge = false;
};

void require_out_dir(const std::string& out_dir) {
  if (out_dir.empty()) throw InputError("--out DIR is required");
}

// Both dataset configs name these fields alike, so one declaration serves both modes.
template <typename DatasetConfig>
void declare_common(cli::Parser& p, Common& common, DatasetConfig& c) {
  p.section("general");
  p.option("--out", c.out_dir, "DIR", "output directory (required; created if missing)");
  p.choice("--mode", common.mode, {"indoor", "outdoor"},
           "indoor: RGB-D fragments, 3DMatch layout; outdoor: LiDAR, KITTI layout (--mode outdoor --help)");
  p.option("--seed", c.seed, "master seed; same seed -> identical files");
  p.option("--threads", common.threads, 0, 4096,
           "OpenMP threads, 0: OMP_NUM_THREADS or all cores (output does not depend on it)");
  p.option("--preview", c.preview_png, "FILE.png",
           "top-down preview per scene / sequence (FILE-<name>.png when there are several)");
  p.flag("--quiet", common.quiet, "no progress on stderr");
  p.section("job arrays (training/README.md)");
  p.option("--shard", common.shard, "K/N",
           "make only part K of N (0 <= K < N): the scenes / sequences i with i % N == K, each exactly as the "
           "whole run makes it, in DIR/part-K-of-N/ (e.g. --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)");
  p.flag("--merge", common.merge,
         "move DIR/part-*-of-N/ (all N parts, same flags) into DIR and write its manifest.json: byte-identical to "
         "one run without --shard; only --out is read");
}

// --shard K/N -> the dataset part.
template <typename DatasetConfig>
void set_part(const cli::Parser& p, const Common& common, DatasetConfig& c) {
  if (!p.given("--shard")) return;
  const cli::ShardOf s = cli::parse_shard("--shard", common.shard);
  c.part.index = s.index;
  c.part.count = s.count;
}

// --merge: the parts in DIR become the dataset.
int run_merge(const cli::Parser& p, const std::string& out_dir) {
  if (p.given("--shard")) throw InputError("--merge and --shard exclude each other (merge after all parts ran)");
  require_out_dir(out_dir);
  const MergeSummary m = merge_dataset_parts(out_dir);
  std::printf("merged %d parts (%s): %d %s, %zu files into %s\n", m.parts, m.generator.c_str(), m.items,
              m.generator == "spherenet_synth outdoor" ? "sequences" : "scenes", m.files, out_dir.c_str());
  return 0;
}

// `--mode outdoor` anywhere switches the parser; anything else is the indoor one, which rejects a bad mode.
// --mode picks the flag set, so it is read before parsing (from the command line or the --config file).
bool outdoor_requested(int argc, char** argv) { return cli::peek_value(argc, argv, "--mode") == "outdoor"; }

void set_threads(const Common& common) {
#ifdef _OPENMP
  if (common.threads > 0) omp_set_num_threads(common.threads);
#endif
}

// MIN,MAX flags are parsed into a pair (which holds the defaults for --help) and then copied to the two fields.
using Range = std::pair<double, double>;
void set_range(const Range& r, double& min, double& max) {
  min = r.first;
  max = r.second;
}

// ---------------------------------------------------------------- indoor

struct IndoorOptions {
  IndoorDatasetConfig c;
  std::string mesh_dir;
  std::vector<std::string> extra_meshes;
  bool no_meshes = false, no_noise = false;
  Range rooms{c.scene.min_rooms, c.scene.max_rooms};
  Range room_side{c.scene.min_room_side, c.scene.max_room_side};
  Range ceiling{c.scene.min_height, c.scene.max_height};
  Range mesh_size{c.scene.mesh_min_size, c.scene.mesh_max_size};
  Range cam_height{c.trajectory.min_height, c.trajectory.max_height};

  IndoorOptions() { c.fusion.frame_step = 5; }  // default trade-off: 10 of the 50 frames per fragment (docs/SYNTH.md)
};

void declare_indoor_dataset(cli::Parser& p, IndoorOptions& o) {
  IndoorDatasetConfig& c = o.c;
  p.section("dataset");
  p.option("--scenes", c.scenes, 1, 10000, "number of scenes");
  p.option("--fragments", c.fragments_per_scene, 2, 100000, "fragments per scene");
  p.option("--prefix", c.scene_prefix, "NAME", "scene name prefix (scene k = NAME-kkk)");
  p.option("--mesh-dir", o.mesh_dir, "DIR",
           "folder with libcgal-demo/ and stanford_bunny/ (default: the first of $SPHERENET_SHARED_DIR/data, "
           "../shared/data, <a parent of the executable>/../shared/data that has them)");
  p.repeated("--mesh", o.extra_meshes, "FILE", "add one mesh (.off/.ply)");
  p.flag("--no-meshes", o.no_meshes, "primitives only");
}

void declare_indoor_scene(cli::Parser& p, IndoorOptions& o) {
  IndoorSceneConfig& s = o.c.scene;
  p.section("scene");
  p.option("--rooms", o.rooms, cli::between(1, 12), "rooms per scene (whole numbers)");
  p.option("--room-side", o.room_side, cli::between(1.5, 30), "interior room sides (m)");
  p.option("--ceiling", o.ceiling, cli::between(2, 10), "ceiling height (m)");
  p.option("--furniture", s.furniture_coverage, cli::between(0, 0.6), "fraction of the floor covered by furniture");
  p.option("--clutter", s.clutter_density, cli::between(0, 100), "clutter items per m^2 of support surface");
  p.option("--mesh-prob", s.mesh_probability, cli::between(0, 1), "chance that a clutter item is a real mesh");
  p.option("--mesh-size", o.mesh_size, cli::positive(5), "largest side of a mesh placed as clutter (m)");
  p.option("--bevel", s.max_bevel, cli::between(0, 0.19), "largest edge chamfer of furniture boxes (m)");
}

void declare_indoor_sensor(cli::Parser& p, IndoorOptions& o) {
  CameraIntrinsics& k = o.c.camera;
  DepthSensorConfig& d = o.c.sensor;
  p.expert_section("camera / sensor (Kinect v1 / PrimeSense-like)");
  p.option("--width", k.width, 8, 8192, "image width (px)");
  p.option("--height", k.height, 8, 8192, "image height (px)");
  p.option("--fx", k.fx, cli::positive(1e5), "focal length x (px)");
  p.option("--fy", k.fy, cli::positive(1e5), "focal length y (px)");
  p.option("--cx", k.cx, cli::between(-1e5, 1e5), "principal point x (px)");
  p.option("--cy", k.cy, cli::between(-1e5, 1e5), "principal point y (px)");
  p.option("--min-depth", d.min_depth, cli::positive(100), "nearer returns are missing (m)");
  p.option("--max-depth", d.max_depth, cli::positive(100), "farther returns are missing (m)");
  p.option("--sigma-1m", d.sigma_z_1m, cli::between(0, 0.1), "depth noise at 1 m (m), grows ~z^2");
  p.option("--baseline", d.baseline, cli::positive(1), "projector-camera baseline (m)");
  p.option("--subpixel", d.disparity_subpixel, cli::between(0, 1024), "disparity quantisation 1/N px; 0 = off");
  p.option("--max-incidence", d.max_incidence_deg, cli::positive(90), "no depth beyond this incidence angle (deg)");
  p.option("--ramp-incidence", d.dropout_ramp_deg, cli::between(0, 90),
           "dropout rises linearly from here to --max-incidence (deg)");
  p.option("--edge-jump", d.edge_jump, cli::positive(10), "relative depth jump that marks a depth edge");
  p.option("--edge-dropout", d.edge_dropout, cli::between(0, 1), "probability that a depth-edge pixel is missing");
  p.option("--dropout", d.random_dropout, cli::between(0, 1), "probability that any pixel is missing");
  p.flag("--no-noise", o.no_noise, "exact depths (dropouts still apply)");
}

void declare_indoor_trajectory(cli::Parser& p, IndoorOptions& o) {
  TrajectoryConfig& t = o.c.trajectory;
  p.section("trajectory");
  p.option("--fps", t.fps, cli::positive(1000), "frames per second");
  p.option("--speed", t.speed, cli::positive(5), "camera speed (m/s)");
  p.option("--cam-height", o.cam_height, cli::positive(10), "camera height at waypoints (m)");
  p.option("--shake", t.shake_translation, cli::between(0, 1), "hand shake amplitude (m)");
  p.option("--shake-rot", t.shake_rotation_deg, cli::between(0, 45), "hand shake rotation (deg)");
  p.option("--roll", t.max_roll_deg, cli::between(0, 89), "slow roll amplitude (deg)");
  p.option("--room-change", t.room_change_probability, cli::between(0, 1),
           "after each waypoint: walk to a neighbouring room");
}

void declare_indoor_fusion(cli::Parser& p, IndoorOptions& o) {
  FusionConfig& f = o.c.fusion;
  OverlapConfig& v = o.c.overlap;
  p.section("fusion / ground truth");
  p.option("--frames", f.frames_per_fragment, 1, 100000, "frames per fragment");
  p.option("--frame-step", f.frame_step, 1, 100000, "fuse every N-th of the frames (default: 5, or --frames if fewer)");
  p.option("--voxel", f.voxel, cli::between(0.001, 0.5), "fusion voxel (m)");
  p.option("--min-obs", f.min_observations, 1, 100000, "voxels seen fewer times are dropped");
  p.option("--overlap-radius", v.radius, cli::positive(0.5), "neighbour distance for overlap and gt.info (m)");
  p.option("--min-overlap", v.min_overlap, cli::positive(0.99), "pairs below are not written (3DLoMatch lower bound)");
  p.option("--match-overlap", v.match_overlap, cli::positive(0.99), "pairs at or above are 3DMatch pairs");
}

// Cross-flag rules and the values the per-flag declarations cannot set directly.
void finish_indoor(const cli::Parser& p, IndoorOptions& o) {
  IndoorDatasetConfig& c = o.c;
  if (o.rooms.first != std::floor(o.rooms.first) || o.rooms.second != std::floor(o.rooms.second))
    throw InputError("--rooms: MIN and MAX must be whole numbers");
  c.scene.min_rooms = static_cast<int>(o.rooms.first);
  c.scene.max_rooms = static_cast<int>(o.rooms.second);
  set_range(o.room_side, c.scene.min_room_side, c.scene.max_room_side);
  set_range(o.ceiling, c.scene.min_height, c.scene.max_height);
  set_range(o.mesh_size, c.scene.mesh_min_size, c.scene.mesh_max_size);
  set_range(o.cam_height, c.trajectory.min_height, c.trajectory.max_height);
  if (o.no_noise) c.sensor.noise = false;
  // The default step never exceeds the frames of a fragment; a given --frame-step is checked as it is.
  if (!p.given("--frame-step")) c.fusion.frame_step = std::min(c.fusion.frame_step, c.fusion.frames_per_fragment);
  require_out_dir(c.out_dir);
}

// The CGAL demo meshes and the bunny, from the shared data folder beside the checkout (no compiled-in paths).
std::string auto_mesh_dir(const char* argv0) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("SPHERENET_SHARED_DIR")) candidates.push_back(fs::path(env) / "data");
  candidates.push_back(fs::path("../shared/data"));
  std::error_code ec;
  const fs::path exe = fs::canonical(fs::path(argv0), ec);
  if (!ec)
    for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path())
      candidates.push_back(p / ".." / "shared" / "data");
  for (const auto& c : candidates)
    if (fs::is_directory(c / "libcgal-demo", ec) || fs::is_directory(c / "stanford_bunny", ec)) return c.string();
  return "";
}

void find_meshes(IndoorOptions& o, const char* argv0, bool quiet) {
  if (!o.no_meshes) {
    std::string dir = o.mesh_dir;
    if (dir.empty())
      dir = auto_mesh_dir(argv0);
    else if (!std::filesystem::is_directory(dir))
      throw InputError("--mesh-dir '" + dir + "' is not a directory");
    if (!dir.empty()) o.c.mesh_paths = find_object_meshes(dir);
    if (o.c.mesh_paths.empty() && !quiet)
      std::cerr << kApp << ": no meshes found (pass --mesh-dir ../shared/data); using primitives only\n";
  }
  for (const auto& m : o.extra_meshes) o.c.mesh_paths.push_back(m);
}

void print_indoor(const std::vector<SceneStats>& stats) {
  for (const auto& s : stats)
    std::printf(
        "%s: %d fragments, points min/mean/max %zu/%.0f/%zu, extent %.2f m, spacing %.4f m, "
        "3DMatch pairs %d (%d consecutive), 3DLoMatch pairs %d, render %.1f s, gt %.1f s\n",
        s.name.c_str(), s.fragments, s.min_points, s.mean_points, s.max_points, s.mean_extent, s.mean_spacing,
        s.pairs_3dmatch, s.consecutive_3dmatch, s.pairs_3dlomatch, s.seconds_render, s.seconds_gt);
}

const char* const kIndoorAbout =
    R"(Synthetic RGB-D scan datasets with exact ground truth, in the official 3DMatch layout: procedural rooms,
a virtual Kinect v1 on a hand-held trajectory, fused fragments (docs/SYNTH.md).

output: DIR/fragments/<scene>/cloud_bin_N.ply, DIR/gt_result/{3DMatch,3DLoMatch}/<scene>/{gt.log,gt.info,
        gt_overlap.log}, DIR/poses/<scene>.log, DIR/manifest.json (all parameters + seed + statistics))";

int run_indoor(int argc, char** argv) {
  IndoorOptions o;
  Common common;
  common.mode = "indoor";
  cli::Parser p(kApp, "--out DIR [options]   (or: --mode outdoor --help)", kIndoorAbout);
  declare_common(p, common, o.c);
  declare_indoor_dataset(p, o);
  declare_indoor_scene(p, o);
  declare_indoor_sensor(p, o);
  declare_indoor_trajectory(p, o);
  declare_indoor_fusion(p, o);
  p.epilog("exit codes: 0 ok, 2 bad input or arguments, 1 internal error.\n");
  if (!p.parse(argc, argv, std::cout)) return 0;
  p.write_config_if_requested();
  if (common.merge) return run_merge(p, o.c.out_dir);
  finish_indoor(p, o);
  set_part(p, common, o.c);
  set_threads(common);
  find_meshes(o, argv[0], common.quiet);
  ProgressFn progress;
  if (!common.quiet) progress = [](const std::string& s) { std::cerr << s << "\n"; };
  print_indoor(generate_indoor_dataset(o.c, progress));
  return 0;
}

// ---------------------------------------------------------------- outdoor

struct OutdoorOptions {
  OutdoorDatasetConfig c;
  int beams = 0;  // 0: the HDL-64E beam table
  double fov_up = 2.0, fov_down = -24.8;
  bool no_noise = false;
  Range block{c.scene.min_block, c.scene.max_block};
  Range building_height{c.scene.min_building_height, c.scene.max_building_height};
};

void declare_outdoor_dataset(cli::Parser& p, OutdoorOptions& o) {
  OutdoorDatasetConfig& c = o.c;
  p.section("dataset");
  p.option("--sequences", c.sequences, 1, 100, "number of sequences (independent scenes)");
  p.option("--first-sequence", c.first_sequence, 0, 99, "number of the first sequence (SS = %02d)");
  p.option("--scans", c.scans, 2, 100000, "scans per sequence");
  p.option("--pair-distance", c.pair_distance, cli::positive(500),
           "test-pair rule, m (as spherenet_benchmark's KITTI reader)");
}

void declare_outdoor_scene(cli::Parser& p, OutdoorOptions& o) {
  OutdoorSceneConfig& s = o.c.scene;
  p.section("scene (Manhattan grid of streets on gentle terrain)");
  p.option("--block", o.block, cli::between(20, 500), "grid pitch (m)");
  p.option("--road-width", s.road_width, cli::between(5, 40), "curb to curb (m)");
  p.option("--sidewalk", s.sidewalk_width, cli::between(0.5, 10), "sidewalk width (m)");
  p.option("--curb", s.curb_height, cli::between(0, 0.5), "curb height (m)");
  p.option("--slope", s.slope, cli::between(0, 0.15), "largest terrain slope (rise / run)");
  p.option("--turn-prob", s.turn_probability, cli::between(0, 1), "the route turns at an intersection");
  p.option("--building-prob", s.building_probability, cli::between(0, 1), "a block side gets a row of buildings");
  p.option("--building-height", o.building_height, cli::between(2, 200), "building heights (m)");
  p.option("--car-density", s.car_density, cli::between(0, 1), "fraction of the curb length with parked cars");
  p.option("--tree-spacing", s.tree_spacing, cli::between(3, 1000), "mean distance between sidewalk trees (m)");
  p.option("--pole-spacing", s.pole_spacing, cli::between(5, 1000), "distance between street lamps (m)");
  p.option("--ground-res", s.ground_resolution, cli::between(0.25, 20), "terrain mesh cell (m)");
}

void declare_outdoor_drive(cli::Parser& p, OutdoorOptions& o) {
  OutdoorDriveConfig& d = o.c.drive;
  p.section("drive");
  p.option("--speed", d.speed, cli::Bounds{0.1, 50, true, false}, "mean driving speed (m/s)");
  p.option("--speed-variation", d.speed_variation, cli::between(0, 0.89), "relative amplitude of the speed change");
  p.option("--scan-rate", d.scan_rate, cli::between(1, 50), "scans per second (Hz)");
  p.option("--lane-offset", d.lane_offset, cli::between(-10, 10), "right of the street centre line (m)");
  p.option("--sensor-height", d.sensor_height, cli::between(0.3, 5), "above the road (m)");
  p.option("--turn-radius", d.turn_radius, cli::between(3, 30), "corner arcs at intersections (m)");
}

void declare_outdoor_lidar(cli::Parser& p, OutdoorOptions& o) {
  LidarConfig& l = o.c.lidar;
  p.section("lidar (HDL-64E-like; beam table: 32 beams +2.0..-8.33 deg, 32 beams -8.83..-24.8 deg)");
  p.option("--beams", o.beams, 1, 512,
           "N beams evenly spaced in --fov-up..--fov-down instead of the table (0: the table)");
  p.option("--fov-up", o.fov_up, cli::between(-89.9, 89.9), "highest beam with --beams (deg)");
  p.option("--fov-down", o.fov_down, cli::between(-89.9, 89.9), "lowest beam with --beams (deg)");
  p.option("--azimuth-steps", l.azimuth_steps, 8, 20000, "firings per revolution (HDL-64E: ~2000)");
  p.option("--min-range", l.min_range, cli::between(0, 1000), "closer returns are discarded (m)");
  p.option("--max-range", l.max_range, cli::positive(1000), "farther returns are discarded (m)");
  p.option("--range-sigma", l.range_sigma, cli::between(0, 1), "range noise (m)");
  p.option("--max-incidence", l.max_incidence_deg, cli::positive(90), "no return beyond this incidence (deg)");
  p.option("--reference-range", l.reference_range, cli::positive(1000), "signal falls off with (this / range)^2 (m)");
  p.option("--signal-min", l.signal_min, cli::between(0, 1), "below: never a return");
  p.option("--signal-full", l.signal_full, cli::positive(1), "above: always a return");
  p.option("--dropout", l.random_dropout, cli::between(0, 0.99), "extra random loss per ray");
  p.option("--intensity-sigma", l.intensity_sigma, cli::between(0, 1), "noise on the reflectance value");
  p.flag("--no-noise", o.no_noise, "exact ranges and reflectances (dropouts still apply)");
}

// N beams from fov_up down to fov_down, evenly spaced.
std::vector<double> even_beams(int beams, double fov_up, double fov_down) {
  std::vector<double> elevations;
  for (int b = 0; b < beams; ++b)
    elevations.push_back(beams == 1 ? fov_up : fov_up - b * (fov_up - fov_down) / (beams - 1));
  return elevations;
}

void finish_outdoor(const cli::Parser& p, OutdoorOptions& o) {
  OutdoorDatasetConfig& c = o.c;
  set_range(o.block, c.scene.min_block, c.scene.max_block);
  set_range(o.building_height, c.scene.min_building_height, c.scene.max_building_height);
  if (o.no_noise) c.lidar.noise = false;
  if ((p.given("--fov-up") || p.given("--fov-down")) && !p.given("--beams"))
    throw InputError("--fov-up / --fov-down need --beams N");
  if (p.given("--beams")) {
    if (!(o.fov_up > o.fov_down)) throw InputError("--fov-up must be above --fov-down");
    c.lidar.elevations_deg = even_beams(o.beams, o.fov_up, o.fov_down);
  }
  require_out_dir(c.out_dir);
}

void print_outdoor(const std::vector<SequenceStats>& stats) {
  for (const auto& s : stats)
    std::printf(
        "sequence %s: %d scans, points min/mean/max %zu/%.0f/%zu, range mean %.1f m max %.1f m, %.0f m driven, "
        "%d test pairs (mean %.2f m apart), %d shapes, %.1f s\n",
        s.name.c_str(), s.scans, s.min_points, s.mean_points, s.max_points, s.mean_range, s.max_range, s.route_length,
        s.pairs, s.mean_pair_distance, s.shapes, s.seconds);
}

const char* const kOutdoorAbout =
    R"(Synthetic LiDAR sequences with exact poses in the KITTI odometry layout: procedural streets scanned by a
spinning 64-beam LiDAR on a car (docs/SYNTH.md).

output: DIR/sequences/SS/velodyne/NNNNNN.bin (float32 x y z reflectance, velodyne frame), DIR/sequences/SS/calib.txt
        (P0..P3, Tr), DIR/sequences/SS/times.txt, DIR/sequences/SS/pairs.txt (test pairs: a b distance),
        DIR/poses/SS.txt (3x4 camera-0 poses, world = first camera 0), DIR/manifest.json
Read it back with: spherenet_benchmark --dataset DIR --dataset-type kitti --kitti-sequences 0)";

int run_outdoor(int argc, char** argv) {
  OutdoorOptions o;
  Common common;
  common.mode = "outdoor";
  cli::Parser p(kApp, "--mode outdoor --out DIR [options]", kOutdoorAbout);
  declare_common(p, common, o.c);
  declare_outdoor_dataset(p, o);
  declare_outdoor_scene(p, o);
  declare_outdoor_drive(p, o);
  declare_outdoor_lidar(p, o);
  p.epilog("exit codes: 0 ok, 2 bad input or arguments, 1 internal error.\n");
  if (!p.parse(argc, argv, std::cout)) return 0;
  p.write_config_if_requested();
  if (common.merge) return run_merge(p, o.c.out_dir);
  finish_outdoor(p, o);
  set_part(p, common, o.c);
  set_threads(common);
  OutdoorProgressFn progress;
  if (!common.quiet) progress = [](const std::string& s) { std::cerr << s << "\n"; };
  print_outdoor(generate_outdoor_dataset(o.c, progress));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app(kApp,
                      [&] { return outdoor_requested(argc, argv) ? run_outdoor(argc, argv) : run_indoor(argc, argv); });
}
