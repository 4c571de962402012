// spherenet_synth: synthetic RGB-D scan datasets with exact ground truth in the official 3DMatch layout.
// --mode indoor (default): flags -> IndoorDatasetConfig -> generate_indoor_dataset (3DMatch layout).
// --mode outdoor: flags -> OutdoorDatasetConfig -> generate_outdoor_dataset (KITTI odometry layout).
// Exit codes: 0 ok, 2 bad input / arguments, 1 internal error.
#include <spherenet/synth/dataset.hpp>
#include <spherenet/synth/kitti_writer.hpp>
#include <spherenet/synth/mesh.hpp>
#include <spherenet/types.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <string>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

using namespace spherenet;
using namespace spherenet::synth;

namespace {

const char* kUsage = R"(spherenet_synth - synthetic RGB-D scan datasets with exact GT (3DMatch layout)

usage: spherenet_synth --out DIR [options]

output:  DIR/fragments/<scene>/cloud_bin_N.ply, DIR/gt_result/{3DMatch,3DLoMatch}/<scene>/{gt.log,gt.info,gt_overlap.log},
         DIR/poses/<scene>.log, DIR/manifest.json (all parameters + seed + statistics)

general:
  --out DIR                 output directory (required)
  --mode indoor|outdoor     generator mode [indoor]; 'outdoor' = KITTI-like LiDAR (see --mode outdoor --help)
  --scenes N                number of scenes                                  [1]
  --fragments N             fragments per scene                               [50]
  --seed S                  master seed; same seed -> identical files          [0]
  --prefix NAME             scene name prefix (scene k = NAME-kkk)            [synth-indoor]
  --threads N               OpenMP threads (output does not depend on it)     [all]
  --mesh-dir DIR            ../shared/data folder with libcgal-demo/ and stanford_bunny/ [auto]
  --mesh FILE               add one mesh (.off/.ply); repeatable
  --no-meshes               primitives only
  --preview FILE.png        top-down preview of each scene's fragments
  --quiet                   no progress on stderr
scene:
  --rooms MIN,MAX [1,3]  --room-side MIN,MAX [3,6.5]  --ceiling MIN,MAX [2.4,3.0]  --furniture F [0.22]
  --clutter D (items/m^2) [9]  --mesh-prob P [0.3]  --mesh-size MIN,MAX [0.12,0.45]  --bevel B [0.02]
camera / sensor (Kinect v1 / PrimeSense-like):
  --width W [640] --height H [480] --fx [585] --fy [585] --cx [320] --cy [240]
  --min-depth [0.4] --max-depth [4.0]  --sigma-1m [0.0015] (m at 1 m, grows ~z^2)  --baseline [0.075]
  --subpixel [8] (disparity quantisation 1/N px; 0 = off)  --max-incidence [78] --ramp-incidence [60] (deg)
  --edge-jump [0.05] --edge-dropout [0.8] --dropout [0.005]  --no-noise
trajectory:
  --fps [30] --speed [0.3] (m/s) --cam-height MIN,MAX [1.1,1.7] --shake [0.004] (m) --shake-rot [0.6] (deg)
  --roll [6] (deg) --room-change [0.35]
fusion / ground truth:
  --frames K [50] frames per fragment  --frame-step S [5] fuse every S-th of the K frames
  --voxel V [0.01] m  --min-obs N [1]  --overlap-radius R [0.0375]  --min-overlap [0.1]  --match-overlap [0.3]
)";

[[noreturn]] void bad(const std::string& msg) {
  std::cerr << "spherenet_synth: " << msg << "\n(see --help)\n";
  std::exit(2);
}

double num(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(x)) bad(flag + ": '" + v + "' is not a number");
  return x;
}
int integer(const std::string& flag, const std::string& v) {
  const double x = num(flag, v);
  if (x != static_cast<int>(x)) bad(flag + ": '" + v + "' is not an integer");
  return static_cast<int>(x);
}
std::pair<double, double> range(const std::string& flag, const std::string& v) {
  const auto comma = v.find(',');
  if (comma == std::string::npos) bad(flag + ": expected MIN,MAX, got '" + v + "'");
  return {num(flag, v.substr(0, comma)), num(flag, v.substr(comma + 1))};
}

std::string auto_mesh_dir(const char* argv0) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("SPHERENET_SHARED_DIR")) candidates.push_back(fs::path(env) / "data");
  candidates.push_back(fs::path("../shared/data"));
  std::error_code ec;
  const fs::path exe = fs::canonical(fs::path(argv0), ec);
  if (!ec) for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path())
    candidates.push_back(p / ".." / "shared" / "data");
  for (const auto& c : candidates)
    if (fs::is_directory(c / "libcgal-demo", ec) || fs::is_directory(c / "stanford_bunny", ec)) return c.string();
  return "";
}

const char* kOutdoorUsage = R"(spherenet_synth --mode outdoor - synthetic LiDAR sequences with exact poses (KITTI odometry layout)

usage: spherenet_synth --mode outdoor --out DIR [options]

output:  DIR/sequences/SS/velodyne/NNNNNN.bin (float32 x y z reflectance, velodyne frame), DIR/sequences/SS/calib.txt
         (P0..P3, Tr), DIR/sequences/SS/times.txt, DIR/sequences/SS/pairs.txt (10 m test pairs: a b distance),
         DIR/poses/SS.txt (3x4 camera-0 poses, world = first camera 0), DIR/manifest.json
         Read it back with: spherenet_benchmark --dataset DIR --dataset-type kitti --kitti-sequences 0

general:
  --out DIR                 output directory (required)
  --sequences N             number of sequences (independent scenes)       [1]
  --first-sequence S        number of the first sequence (SS = %02d)        [0]
  --scans N                 scans per sequence                              [200]
  --seed S                  master seed; same seed -> identical files        [0]
  --threads N               OpenMP threads (output does not depend on it)   [all]
  --pair-distance D         m, test-pair rule (as spherenet_benchmark's KITTI reader) [10]
  --preview FILE.png        top-down height map of each sequence with the driven path
  --quiet                   no progress on stderr
scene (Manhattan grid of streets on gentle terrain):
  --block MIN,MAX [70,110] (m, grid pitch)  --road-width [12]  --sidewalk [3]  --curb [0.12]  --slope [0.03]
  --turn-prob [0.35]  --building-prob [0.8]  --building-height MIN,MAX [5,24]  --car-density [0.55]
  --tree-spacing [12]  --pole-spacing [30]  --ground-res [2] (m, terrain mesh cell)
drive:
  --speed [8] (m/s)  --speed-variation [0.25]  --scan-rate [10] (Hz)  --lane-offset [1.75]  --sensor-height [1.73]
  --turn-radius [9]
lidar (HDL-64E-like; default beam table: 32 beams +2.0..-8.33 deg, 32 beams -8.83..-24.8 deg):
  --beams N (N beams evenly spaced in --fov-up..--fov-down instead of the table)  --fov-up [2]  --fov-down [-24.8]
  --azimuth-steps [2048] (HDL-64E: ~2000)  --min-range [2]  --max-range [80]  --range-sigma [0.02] (m)
  --max-incidence [88] (deg)  --reference-range [30]  --signal-min [0.001]  --signal-full [0.01]  --dropout [0.01]
  --intensity-sigma [0.02]  --no-noise
)";

// Runs the generation and maps errors to exit codes (2: the user's input, 1: internal).
template <typename Body>
int run_reporting(Body&& body) {
  try {
    body();
  } catch (const InputError& e) {
    std::cerr << "spherenet_synth: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "spherenet_synth: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int outdoor_main(int argc, char** argv) {
  OutdoorDatasetConfig c;
  bool quiet = false;
  int threads = 0, beams = 0;
  double fov_up = 2.0, fov_down = -24.8;
  using Setter = std::function<void(const std::string&)>;
  std::map<std::string, Setter> opt = {
      {"--out", [&](const std::string& v) { c.out_dir = v; }},
      {"--mode", [&](const std::string&) {}},
      {"--sequences", [&](const std::string& v) { c.sequences = integer("--sequences", v); }},
      {"--first-sequence", [&](const std::string& v) { c.first_sequence = integer("--first-sequence", v); }},
      {"--scans", [&](const std::string& v) { c.scans = integer("--scans", v); }},
      {"--seed", [&](const std::string& v) {
         char* end = nullptr;
         c.seed = std::strtoull(v.c_str(), &end, 10);
         if (v.empty() || *end != '\0' || v[0] == '-') bad("--seed: '" + v + "' is not a non-negative integer");
       }},
      {"--threads", [&](const std::string& v) { threads = integer("--threads", v); if (threads < 1) bad("--threads must be >= 1"); }},
      {"--pair-distance", [&](const std::string& v) { c.pair_distance = num("--pair-distance", v); }},
      {"--preview", [&](const std::string& v) { c.preview_png = v; }},
      {"--block", [&](const std::string& v) { auto r = range("--block", v); c.scene.min_block = r.first; c.scene.max_block = r.second; }},
      {"--road-width", [&](const std::string& v) { c.scene.road_width = num("--road-width", v); }},
      {"--sidewalk", [&](const std::string& v) { c.scene.sidewalk_width = num("--sidewalk", v); }},
      {"--curb", [&](const std::string& v) { c.scene.curb_height = num("--curb", v); }},
      {"--slope", [&](const std::string& v) { c.scene.slope = num("--slope", v); }},
      {"--turn-prob", [&](const std::string& v) { c.scene.turn_probability = num("--turn-prob", v); }},
      {"--building-prob", [&](const std::string& v) { c.scene.building_probability = num("--building-prob", v); }},
      {"--building-height", [&](const std::string& v) { auto r = range("--building-height", v); c.scene.min_building_height = r.first; c.scene.max_building_height = r.second; }},
      {"--car-density", [&](const std::string& v) { c.scene.car_density = num("--car-density", v); }},
      {"--tree-spacing", [&](const std::string& v) { c.scene.tree_spacing = num("--tree-spacing", v); }},
      {"--pole-spacing", [&](const std::string& v) { c.scene.pole_spacing = num("--pole-spacing", v); }},
      {"--ground-res", [&](const std::string& v) { c.scene.ground_resolution = num("--ground-res", v); }},
      {"--speed", [&](const std::string& v) { c.drive.speed = num("--speed", v); }},
      {"--speed-variation", [&](const std::string& v) { c.drive.speed_variation = num("--speed-variation", v); }},
      {"--scan-rate", [&](const std::string& v) { c.drive.scan_rate = num("--scan-rate", v); }},
      {"--lane-offset", [&](const std::string& v) { c.drive.lane_offset = num("--lane-offset", v); }},
      {"--sensor-height", [&](const std::string& v) { c.drive.sensor_height = num("--sensor-height", v); }},
      {"--turn-radius", [&](const std::string& v) { c.drive.turn_radius = num("--turn-radius", v); }},
      {"--beams", [&](const std::string& v) { beams = integer("--beams", v); if (beams < 1 || beams > 512) bad("--beams must be in [1, 512]"); }},
      {"--fov-up", [&](const std::string& v) { fov_up = num("--fov-up", v); }},
      {"--fov-down", [&](const std::string& v) { fov_down = num("--fov-down", v); }},
      {"--azimuth-steps", [&](const std::string& v) { c.lidar.azimuth_steps = integer("--azimuth-steps", v); }},
      {"--min-range", [&](const std::string& v) { c.lidar.min_range = num("--min-range", v); }},
      {"--max-range", [&](const std::string& v) { c.lidar.max_range = num("--max-range", v); }},
      {"--range-sigma", [&](const std::string& v) { c.lidar.range_sigma = num("--range-sigma", v); }},
      {"--max-incidence", [&](const std::string& v) { c.lidar.max_incidence_deg = num("--max-incidence", v); }},
      {"--reference-range", [&](const std::string& v) { c.lidar.reference_range = num("--reference-range", v); }},
      {"--signal-min", [&](const std::string& v) { c.lidar.signal_min = num("--signal-min", v); }},
      {"--signal-full", [&](const std::string& v) { c.lidar.signal_full = num("--signal-full", v); }},
      {"--dropout", [&](const std::string& v) { c.lidar.random_dropout = num("--dropout", v); }},
      {"--intensity-sigma", [&](const std::string& v) { c.lidar.intensity_sigma = num("--intensity-sigma", v); }},
  };
  bool fov_set = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") { std::cout << kOutdoorUsage; return 0; }
    if (a == "--quiet") { quiet = true; continue; }
    if (a == "--no-noise") { c.lidar.noise = false; continue; }
    const auto it = opt.find(a);
    if (it == opt.end()) bad("unknown option '" + a + "' for --mode outdoor");
    if (i + 1 >= argc) bad(a + " needs a value");
    if (a == "--fov-up" || a == "--fov-down") fov_set = true;
    it->second(argv[++i]);
  }
  if (fov_set && beams == 0) bad("--fov-up / --fov-down need --beams N");
  if (beams > 0) {
    if (!(fov_up > fov_down)) bad("--fov-up must be above --fov-down");
    c.lidar.elevations_deg.clear();
    for (int b = 0; b < beams; ++b) c.lidar.elevations_deg.push_back(beams == 1 ? fov_up : fov_up - b * (fov_up - fov_down) / (beams - 1));
  }
  if (c.out_dir.empty()) bad("--out DIR is required");
#ifdef _OPENMP
  if (threads > 0) omp_set_num_threads(threads);
#endif
  return run_reporting([&] {
    OutdoorProgressFn progress;
    if (!quiet) progress = [](const std::string& s) { std::cerr << s << "\n"; };
    const auto stats = generate_outdoor_dataset(c, progress);
    for (const auto& s : stats)
      std::printf("sequence %s: %d scans, points min/mean/max %zu/%.0f/%zu, range mean %.1f m max %.1f m, %.0f m driven, "
                  "%d test pairs (mean %.2f m apart), %d shapes, %.1f s\n",
                  s.name.c_str(), s.scans, s.min_points, s.mean_points, s.max_points, s.mean_range, s.max_range,
                  s.route_length, s.pairs, s.mean_pair_distance, s.shapes, s.seconds);
  });
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--mode" && std::string(argv[i + 1]) == "outdoor") return outdoor_main(argc, argv);
  IndoorDatasetConfig c;
  c.fusion.frame_step = 5;  // default trade-off: 10 of the 50 frames per fragment (see docs/SYNTH.md)
  std::string mode = "indoor", mesh_dir;
  bool no_meshes = false, quiet = false;
  std::vector<std::string> extra_meshes;
  int threads = 0;
  using Setter = std::function<void(const std::string&)>;
  std::map<std::string, Setter> opt = {
      {"--out", [&](const std::string& v) { c.out_dir = v; }},
      {"--mode", [&](const std::string& v) { mode = v; }},
      {"--scenes", [&](const std::string& v) { c.scenes = integer("--scenes", v); }},
      {"--fragments", [&](const std::string& v) { c.fragments_per_scene = integer("--fragments", v); }},
      {"--seed", [&](const std::string& v) {
         char* end = nullptr;
         c.seed = std::strtoull(v.c_str(), &end, 10);
         if (v.empty() || *end != '\0' || v[0] == '-') bad("--seed: '" + v + "' is not a non-negative integer");
       }},
      {"--prefix", [&](const std::string& v) { c.scene_prefix = v; }},
      {"--threads", [&](const std::string& v) { threads = integer("--threads", v); if (threads < 1) bad("--threads must be >= 1"); }},
      {"--mesh-dir", [&](const std::string& v) { mesh_dir = v; }},
      {"--mesh", [&](const std::string& v) { extra_meshes.push_back(v); }},
      {"--preview", [&](const std::string& v) { c.preview_png = v; }},
      {"--rooms", [&](const std::string& v) { auto r = range("--rooms", v); c.scene.min_rooms = static_cast<int>(r.first); c.scene.max_rooms = static_cast<int>(r.second); }},
      {"--room-side", [&](const std::string& v) { auto r = range("--room-side", v); c.scene.min_room_side = r.first; c.scene.max_room_side = r.second; }},
      {"--ceiling", [&](const std::string& v) { auto r = range("--ceiling", v); c.scene.min_height = r.first; c.scene.max_height = r.second; }},
      {"--furniture", [&](const std::string& v) { c.scene.furniture_coverage = num("--furniture", v); }},
      {"--clutter", [&](const std::string& v) { c.scene.clutter_density = num("--clutter", v); }},
      {"--mesh-prob", [&](const std::string& v) { c.scene.mesh_probability = num("--mesh-prob", v); }},
      {"--mesh-size", [&](const std::string& v) { auto r = range("--mesh-size", v); c.scene.mesh_min_size = r.first; c.scene.mesh_max_size = r.second; }},
      {"--bevel", [&](const std::string& v) { c.scene.max_bevel = num("--bevel", v); }},
      {"--width", [&](const std::string& v) { c.camera.width = integer("--width", v); }},
      {"--height", [&](const std::string& v) { c.camera.height = integer("--height", v); }},
      {"--fx", [&](const std::string& v) { c.camera.fx = num("--fx", v); }},
      {"--fy", [&](const std::string& v) { c.camera.fy = num("--fy", v); }},
      {"--cx", [&](const std::string& v) { c.camera.cx = num("--cx", v); }},
      {"--cy", [&](const std::string& v) { c.camera.cy = num("--cy", v); }},
      {"--min-depth", [&](const std::string& v) { c.sensor.min_depth = num("--min-depth", v); }},
      {"--max-depth", [&](const std::string& v) { c.sensor.max_depth = num("--max-depth", v); }},
      {"--sigma-1m", [&](const std::string& v) { c.sensor.sigma_z_1m = num("--sigma-1m", v); }},
      {"--baseline", [&](const std::string& v) { c.sensor.baseline = num("--baseline", v); }},
      {"--subpixel", [&](const std::string& v) { c.sensor.disparity_subpixel = num("--subpixel", v); }},
      {"--max-incidence", [&](const std::string& v) { c.sensor.max_incidence_deg = num("--max-incidence", v); }},
      {"--ramp-incidence", [&](const std::string& v) { c.sensor.dropout_ramp_deg = num("--ramp-incidence", v); }},
      {"--edge-jump", [&](const std::string& v) { c.sensor.edge_jump = num("--edge-jump", v); }},
      {"--edge-dropout", [&](const std::string& v) { c.sensor.edge_dropout = num("--edge-dropout", v); }},
      {"--dropout", [&](const std::string& v) { c.sensor.random_dropout = num("--dropout", v); }},
      {"--fps", [&](const std::string& v) { c.trajectory.fps = num("--fps", v); }},
      {"--speed", [&](const std::string& v) { c.trajectory.speed = num("--speed", v); }},
      {"--cam-height", [&](const std::string& v) { auto r = range("--cam-height", v); c.trajectory.min_height = r.first; c.trajectory.max_height = r.second; }},
      {"--shake", [&](const std::string& v) { c.trajectory.shake_translation = num("--shake", v); }},
      {"--shake-rot", [&](const std::string& v) { c.trajectory.shake_rotation_deg = num("--shake-rot", v); }},
      {"--roll", [&](const std::string& v) { c.trajectory.max_roll_deg = num("--roll", v); }},
      {"--room-change", [&](const std::string& v) { c.trajectory.room_change_probability = num("--room-change", v); }},
      {"--frames", [&](const std::string& v) { c.fusion.frames_per_fragment = integer("--frames", v); }},
      {"--frame-step", [&](const std::string& v) { c.fusion.frame_step = integer("--frame-step", v); }},
      {"--voxel", [&](const std::string& v) { c.fusion.voxel = num("--voxel", v); }},
      {"--min-obs", [&](const std::string& v) { c.fusion.min_observations = integer("--min-obs", v); }},
      {"--overlap-radius", [&](const std::string& v) { c.overlap.radius = num("--overlap-radius", v); }},
      {"--min-overlap", [&](const std::string& v) { c.overlap.min_overlap = num("--min-overlap", v); }},
      {"--match-overlap", [&](const std::string& v) { c.overlap.match_overlap = num("--match-overlap", v); }},
  };
  bool frame_step_set = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") { std::cout << kUsage; return 0; }
    if (a == "--no-meshes") { no_meshes = true; continue; }
    if (a == "--quiet") { quiet = true; continue; }
    if (a == "--no-noise") { c.sensor.noise = false; continue; }
    const auto it = opt.find(a);
    if (it == opt.end()) bad("unknown option '" + a + "'");
    if (i + 1 >= argc) bad(a + " needs a value");
    if (a == "--frame-step") frame_step_set = true;
    it->second(argv[++i]);
  }
  if (!frame_step_set) c.fusion.frame_step = std::min(c.fusion.frame_step, std::max(1, c.fusion.frames_per_fragment));
  if (mode != "indoor") bad("--mode must be 'indoor' or 'outdoor', got '" + mode + "'");
  if (c.out_dir.empty()) bad("--out DIR is required");
#ifdef _OPENMP
  if (threads > 0) omp_set_num_threads(threads);
#endif
  return run_reporting([&] {
    if (!no_meshes) {
      if (mesh_dir.empty()) mesh_dir = auto_mesh_dir(argv[0]);
      else if (!std::filesystem::is_directory(mesh_dir)) bad("--mesh-dir '" + mesh_dir + "' is not a directory");
      if (!mesh_dir.empty()) c.mesh_paths = find_object_meshes(mesh_dir);
      if (c.mesh_paths.empty() && !quiet)
        std::cerr << "spherenet_synth: no meshes found (pass --mesh-dir ../shared/data); using primitives only\n";
    }
    for (const auto& m : extra_meshes) c.mesh_paths.push_back(m);
    ProgressFn progress;
    if (!quiet) progress = [](const std::string& s) { std::cerr << s << "\n"; };
    const auto stats = generate_indoor_dataset(c, progress);
    for (const auto& s : stats)
      std::printf("%s: %d fragments, points min/mean/max %zu/%.0f/%zu, extent %.2f m, spacing %.4f m, "
                  "3DMatch pairs %d (%d consecutive), 3DLoMatch pairs %d, render %.1f s, gt %.1f s\n",
                  s.name.c_str(), s.fragments, s.min_points, s.mean_points, s.max_points, s.mean_extent, s.mean_spacing,
                  s.pairs_3dmatch, s.consecutive_3dmatch, s.pairs_3dlomatch, s.seconds_render, s.seconds_gt);
  });
}
