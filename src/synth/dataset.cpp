// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/synth/dataset.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include "dataset_output.hpp"
#include "voxel_hash.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace spherenet::synth {

void IndoorDatasetConfig::validate() const {
  if (out_dir.empty()) throw InputError("dataset: an output directory is required");
  if (scenes < 1 || scenes > 10000) throw InputError("dataset: scenes must be in [1, 10000]");
  if (fragments_per_scene < 2 || fragments_per_scene > 100000)
    throw InputError("dataset: fragments per scene must be >= 2");
  if (scene_prefix.empty() || scene_prefix.find('/') != std::string::npos)
    throw InputError("dataset: scene prefix must be a non-empty name without '/'");
  scene.validate();
  trajectory.validate();
  camera.validate();
  sensor.validate();
  fusion.validate();
  overlap.validate();
  preview.validate();
  part.validate("dataset");
}

namespace {

namespace fs = std::filesystem;

void write_matrix_rows(std::ofstream& os, const double* data, int rows, int cols) {  // row-major data
  char buf[64];
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      std::snprintf(buf, sizeof buf, "%s%.8e\t", c ? " " : "", data[r * cols + c]);
      os << buf;
    }
    os << "\n";
  }
}

std::string header(int i, int j, int n) {
  return std::to_string(i) + "\t " + std::to_string(j) + "\t " + std::to_string(n) + "\t\n";
}

// Mean nearest-neighbour distance over a strided sample (grid search within 5 cm, as a density measure).
double mean_spacing(const Points& pts) {
  if (pts.size() < 2) return 0;
  const float cell = 0.05f, inv = 1.f / cell;
  VoxelMap<std::vector<int>> grid(pts.size() / 8 + 16);
  for (std::size_t i = 0; i < pts.size(); ++i) grid[voxel_key(pts[i], inv)].push_back(static_cast<int>(i));
  double sum = 0;
  int n = 0;
  const std::size_t step = std::max<std::size_t>(1, pts.size() / 2000);
  for (std::size_t i = 0; i < pts.size(); i += step) {
    const Point& p = pts[i];
    float best = 1e30f;
    const int bx = static_cast<int>(std::floor(p.x() * inv)), by = static_cast<int>(std::floor(p.y() * inv)),
              bz = static_cast<int>(std::floor(p.z() * inv));
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto* c = grid.find(voxel_key(bx + dx, by + dy, bz + dz));
          if (!c) continue;
          for (int k : *c)
            if (static_cast<std::size_t>(k) != i) best = std::min(best, (pts[k] - p).squaredNorm());
        }
    if (best < 1e29f) {
      sum += std::sqrt(best);
      ++n;
    }
  }
  return n ? sum / n : 0;
}

void write_manifest(const IndoorDatasetConfig& c, const std::vector<SceneStats>& stats, const MeshLibrary& lib,
                    const fs::path& root) {
  std::ofstream os = open_output(root / "manifest.json");
  os.precision(10);
  const auto& s = c.scene;
  const auto& t = c.trajectory;
  const auto& k = c.camera;
  const auto& d = c.sensor;
  const auto& f = c.fusion;
  const auto& o = c.overlap;
  os << "{\n  \"generator\": \"spherenet_synth indoor\",\n  \"layout\": \"3DMatch benchmark (fragments/, "
        "gt_result/3DMatch, gt_result/3DLoMatch)\",\n"
     << "  \"seed\": " << c.seed << ",\n  \"scenes\": " << c.scenes
     << ",\n  \"fragments_per_scene\": " << c.fragments_per_scene << ",\n"
     << "  \"scene\": {\"min_rooms\": " << s.min_rooms << ", \"max_rooms\": " << s.max_rooms
     << ", \"min_room_side\": " << s.min_room_side << ", \"max_room_side\": " << s.max_room_side
     << ", \"min_height\": " << s.min_height << ", \"max_height\": " << s.max_height
     << ", \"wall_thickness\": " << s.wall_thickness << ", \"wide_opening_probability\": " << s.wide_opening_probability
     << ", \"window_probability\": " << s.window_probability << ", \"furniture_coverage\": " << s.furniture_coverage
     << ", \"clutter_density\": " << s.clutter_density << ", \"mesh_probability\": " << s.mesh_probability
     << ", \"mesh_min_size\": " << s.mesh_min_size << ", \"mesh_max_size\": " << s.mesh_max_size
     << ", \"max_bevel\": " << s.max_bevel << "},\n"
     << "  \"trajectory\": {\"fps\": " << t.fps << ", \"speed\": " << t.speed << ", \"min_height\": " << t.min_height
     << ", \"max_height\": " << t.max_height << ", \"wall_margin\": " << t.wall_margin
     << ", \"obstacle_margin\": " << t.obstacle_margin << ", \"min_look_distance\": " << t.min_look_distance
     << ", \"max_look_distance\": " << t.max_look_distance
     << ", \"room_change_probability\": " << t.room_change_probability
     << ", \"shake_translation\": " << t.shake_translation << ", \"shake_rotation_deg\": " << t.shake_rotation_deg
     << ", \"max_roll_deg\": " << t.max_roll_deg << "},\n"
     << "  \"camera\": {\"width\": " << k.width << ", \"height\": " << k.height << ", \"fx\": " << k.fx
     << ", \"fy\": " << k.fy << ", \"cx\": " << k.cx << ", \"cy\": " << k.cy << "},\n"
     << "  \"sensor\": {\"min_depth\": " << d.min_depth << ", \"max_depth\": " << d.max_depth
     << ", \"sigma_z_1m\": " << d.sigma_z_1m << ", \"baseline\": " << d.baseline
     << ", \"disparity_subpixel\": " << d.disparity_subpixel << ", \"max_incidence_deg\": " << d.max_incidence_deg
     << ", \"dropout_ramp_deg\": " << d.dropout_ramp_deg << ", \"edge_jump\": " << d.edge_jump
     << ", \"edge_dropout\": " << d.edge_dropout << ", \"random_dropout\": " << d.random_dropout
     << ", \"noise\": " << (d.noise ? "true" : "false") << "},\n"
     << "  \"fusion\": {\"method\": \"inverse-variance weighted voxel average\", \"frames_per_fragment\": "
     << f.frames_per_fragment << ", \"frame_step\": " << f.frame_step << ", \"voxel\": " << f.voxel
     << ", \"min_observations\": " << f.min_observations << "},\n"
     << "  \"overlap\": {\"definition\": \"min over both directions of the fraction of points with a neighbour within "
        "radius in the other fragment\", \"radius\": "
     << o.radius << ", \"min_overlap\": " << o.min_overlap << ", \"match_overlap\": " << o.match_overlap
     << ", \"max_samples\": " << o.max_samples << ", \"info_max_correspondences\": " << o.info_max_correspondences
     << "},\n  \"meshes\": [";
  for (std::size_t i = 0; i < lib.names.size(); ++i) os << (i ? ", " : "") << json_quoted(lib.names[i]);
  os << "],\n  \"scene_stats\": [\n";
  for (std::size_t i = 0; i < stats.size(); ++i) {
    const auto& st = stats[i];
    os << "    {\"name\": " << json_quoted(st.name) << ", \"fragments\": " << st.fragments
       << ", \"min_points\": " << st.min_points << ", \"mean_points\": " << st.mean_points
       << ", \"max_points\": " << st.max_points << ", \"mean_extent_m\": " << st.mean_extent
       << ", \"mean_spacing_m\": " << st.mean_spacing << ", \"pairs_3dmatch\": " << st.pairs_3dmatch
       << ", \"pairs_3dlomatch\": " << st.pairs_3dlomatch << ", \"consecutive_3dmatch\": " << st.consecutive_3dmatch
       << ", \"objects\": {";
    bool first = true;
    for (const auto& kv : st.objects) {
      if (kv.first.rfind("mesh:", 0) == 0) continue;
      os << (first ? "" : ", ") << json_quoted(kv.first) << ": " << kv.second;
      first = false;
    }
    os << "}}" << (i + 1 < stats.size() ? "," : "") << "\n";
  }
  os << "  ]\n}\n";
}

}  // namespace

void write_gt_log(const std::string& path, const std::vector<PairGt>& pairs, int n) {
  std::ofstream os = open_output(path);
  for (const auto& p : pairs) {
    os << header(p.i, p.j, n);
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = p.T_i_j;
    write_matrix_rows(os, T.data(), 4, 4);
  }
}

void write_gt_info(const std::string& path, const std::vector<PairGt>& pairs, int n) {
  std::ofstream os = open_output(path);
  for (const auto& p : pairs) {
    os << header(p.i, p.j, n);
    const Eigen::Matrix<double, 6, 6, Eigen::RowMajor> I = p.info;
    write_matrix_rows(os, I.data(), 6, 6);
  }
}

void write_gt_overlap(const std::string& path, const std::vector<PairGt>& pairs) {
  std::ofstream os = open_output(path);
  char buf[64];
  for (const auto& p : pairs) {
    std::snprintf(buf, sizeof buf, "%d,%d,%.4f\n", p.i, p.j, p.overlap);
    os << buf;
  }
}

namespace {

// Fragments in parallel, each one sequential inside: deterministic and no nested parallelism.
std::vector<Points> render_fragments(const IndoorDatasetConfig& c, const IndoorScene& scene, const Poses& frames,
                                     std::uint64_t scene_seed, const std::string& name, const DatasetOutput& out) {
  const int N = c.fragments_per_scene, K = c.fusion.frames_per_fragment;
  Stopwatch sw;
  std::vector<Points> fragments(N);
  int done = 0;
#pragma omp parallel for schedule(dynamic, 1)
  for (int f = 0; f < N; ++f) {
    fragments[f] = fuse_fragment(scene.geometry, frames, f * K, c.camera, c.sensor, c.fusion, mix_seed(scene_seed, 2));
#pragma omp critical(synth_progress)
    {
      ++done;
      out.say("  " + name + " fragment " + std::to_string(f) + ": " + std::to_string(fragments[f].size()) +
              " points (" + std::to_string(done) + "/" + std::to_string(N) + ", " +
              std::to_string(static_cast<int>(sw.seconds())) + " s)");
    }
  }
  return fragments;
}

// gt_result/{3DMatch,3DLoMatch}/<scene>/ and poses/<scene>.log; counts the pairs into st.
void write_ground_truth(const IndoorDatasetConfig& c, const std::vector<Points>& fragments,
                        const Poses& T_world_fragment, const DatasetOutput& out, SceneStats& st) {
  const int N = c.fragments_per_scene;
  const std::vector<PairGt> pairs = compute_pair_gt(fragments, T_world_fragment, c.overlap);
  std::vector<PairGt> hi, lo;
  for (const auto& p : pairs) (p.overlap >= c.overlap.match_overlap ? hi : lo).push_back(p);
  for (const auto& [bench, set] :
       {std::make_pair(std::string("3DMatch"), &hi), std::make_pair(std::string("3DLoMatch"), &lo)}) {
    const fs::path dir = out.folder(fs::path("gt_result") / bench / st.name);
    write_gt_log((dir / "gt.log").string(), *set, N);
    write_gt_info((dir / "gt.info").string(), *set, N);
    write_gt_overlap((dir / "gt_overlap.log").string(), *set);
  }
  std::ofstream os = open_output(out.folder("poses") / (st.name + ".log"));
  for (int f = 0; f < N; ++f) {
    os << header(f, f, N);
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = T_world_fragment[f].matrix();
    write_matrix_rows(os, T.data(), 4, 4);
  }
  st.pairs_3dmatch = static_cast<int>(hi.size());
  st.pairs_3dlomatch = static_cast<int>(lo.size());
  for (const auto& p : hi) st.consecutive_3dmatch += p.j == p.i + 1;
}

void add_fragment_stats(const std::vector<Points>& fragments, SceneStats& st) {
  const int N = static_cast<int>(fragments.size());
  st.min_points = ~std::size_t{0};
  for (const auto& fr : fragments) {
    st.min_points = std::min(st.min_points, fr.size());
    st.max_points = std::max(st.max_points, fr.size());
    st.mean_points += static_cast<double>(fr.size()) / N;
    Eigen::Vector3f lo_b = Eigen::Vector3f::Constant(1e30f), hi_b = Eigen::Vector3f::Constant(-1e30f);
    for (const auto& p : fr) {
      lo_b = lo_b.cwiseMin(p);
      hi_b = hi_b.cwiseMax(p);
    }
    if (!fr.empty()) st.mean_extent += (hi_b - lo_b).maxCoeff() / N;
  }
  for (int f = 0; f < N; f += std::max(1, N / 10))
    st.mean_spacing += mean_spacing(fragments[f]) / ((N - 1) / std::max(1, N / 10) + 1);
}

SceneStats generate_scene(const IndoorDatasetConfig& c, const MeshLibrary& lib, int s, const DatasetOutput& out) {
  const int N = c.fragments_per_scene, K = c.fusion.frames_per_fragment;
  char name_buf[32];
  std::snprintf(name_buf, sizeof name_buf, "-%03d", s);
  SceneStats st;
  st.name = c.scene_prefix + name_buf;
  st.fragments = N;
  const std::uint64_t scene_seed = mix_seed(c.seed, static_cast<std::uint64_t>(s));
  const IndoorScene scene = generate_indoor_scene(c.scene, lib, scene_seed);
  st.objects = scene.counts;
  const Poses frames = generate_trajectory(scene.plan, c.trajectory, N * K, mix_seed(scene_seed, 1));
  out.say(st.name + ": " + std::to_string(scene.plan.rooms.size()) + " rooms, " +
          std::to_string(scene.geometry.size()) + " shapes, " + std::to_string(N) + " fragments x " +
          std::to_string(K) + " frames");
  const fs::path frag_dir = out.folder(fs::path("fragments") / st.name);

  Stopwatch sw;
  const std::vector<Points> fragments = render_fragments(c, scene, frames, scene_seed, st.name, out);
  Poses T_world_fragment(N);
  for (int f = 0; f < N; ++f) T_world_fragment[f] = frames[f * K];
  for (int f = 0; f < N; ++f) save_ply((frag_dir / ("cloud_bin_" + std::to_string(f) + ".ply")).string(), fragments[f]);
  st.seconds_render = sw.seconds();

  sw.reset();
  write_ground_truth(c, fragments, T_world_fragment, out, st);
  st.seconds_gt = sw.seconds();
  add_fragment_stats(fragments, st);
  out.say(st.name + ": " + std::to_string(st.pairs_3dmatch) + " 3DMatch pairs, " + std::to_string(st.pairs_3dlomatch) +
          " 3DLoMatch pairs; render " + std::to_string(static_cast<int>(st.seconds_render)) + " s, gt " +
          std::to_string(static_cast<int>(st.seconds_gt)) + " s");
  if (!c.preview_png.empty()) {
    const std::string path = DatasetOutput::preview_path(c.preview_png, c.scenes, st.name);
    PreviewConfig pc = c.preview;
    pc.max_height = std::min(pc.max_height, scene.plan.ceiling - 0.15);  // leave the ceiling out: see the floor plan
    write_preview(path, fragments, T_world_fragment, pc);
    out.say(st.name + ": preview " + path);
  }
  return st;
}

}  // namespace

std::vector<SceneStats> generate_indoor_dataset(const IndoorDatasetConfig& c, const ProgressFn& progress) {
  c.validate();
  const DatasetOutput out(part_root(c.out_dir, c.part), progress);
  Stopwatch total;
  const MeshLibrary lib = load_mesh_library(c.mesh_paths);
  out.say("loaded " + std::to_string(lib.meshes.size()) + " meshes (" + std::to_string(lib.total_triangles) +
          " triangles)");
  std::vector<SceneStats> all;
  for (int s = 0; s < c.scenes; ++s)
    if (c.part.contains(s)) all.push_back(generate_scene(c, lib, s, out));  // scene s: seed and name from s alone
  out.folder("");  // a part without scenes has made no folder yet (nothing is created before the work)
  write_manifest(c, all, lib, out.root());
  out.say("done in " + std::to_string(static_cast<int>(total.seconds())) + " s");
  return all;
}

}  // namespace spherenet::synth
