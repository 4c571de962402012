// SPDX-License-Identifier: BSD-3-Clause
// spherenet_register: rigid registration of two point clouds (SphereNet descriptor or FPFH).
#include "cli_args.hpp"

#include <spherenet/eval/metrics.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/result_json.hpp>
#include <spherenet/registration/scale.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/timer.hpp>

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

using namespace spherenet;

namespace {

enum ExitCode { kOk = 0, kInternal = 1, kBadInput = 2, kUntrusted = 3, kNoTransform = 4 };

struct Options {
  RegistrarConfig config;
  std::string descriptor = "scnn";
  std::string estimator = to_string(RegistrarConfig{}.estimator), sc2_input = "mutual";
  std::string front_end = cli::front_end_name(kDefaultFrontEnd);
  bool bf16 = false, fp32 = false, no_mutual = false, strict = false, quiet = false;
  std::string radius = "auto", preset;
  float radius_value = 0.f;  // --radius as a number (0: auto or --preset)
  std::string gt, output, aligned;
  std::vector<std::string> clouds;  // SOURCE TARGET
};

// Every flag once, bound to where it goes; ranges reject what would wrap, overflow or mean nothing.
void declare(cli::Parser& p, Options& o) {
  RegistrarConfig& c = o.config;
  p.positionals(o.clouds, 2, 2, "SOURCE and TARGET");
  p.section("scale (one number sets every distance default)");
  p.option("--radius", o.radius, "R|auto",
           "support radius R of the descriptor (m); the inlier threshold, FPFH and keypoint voxels, ICP and trust "
           "distances follow it (R/6, R/6, R/6, R/12 and R/6, R/6 and R/3: 0.05 m etc. at R = 0.30 m) unless given "
           "explicitly. auto: from the smaller cloud's extent, the model's own R unless the data is more than 2x off "
           "[auto]");
  p.choice("--preset", o.preset, {"object", "indoor", "outdoor"},
           "a known scale instead of auto: object R = the auto estimate kept within 0.02-0.10 m, indoor 0.30 m, "
           "outdoor (LiDAR) 2.0 m");
  p.section("descriptor");
  p.choice("--descriptor", o.descriptor, {"scnn", "fpfh"}, "scnn: the SphereNet model; fpfh: the classic baseline");
  p.option("--model", c.model_path, "FILE",
           "SphereNet TorchScript model (default: the bundled model trained nearest the run's scale: "
           "spherenet_default.pt, indoor R 0.30 m, or spherenet_outdoor.pt, street LiDAR R 2.0 m)");
  p.option("--keypoints", c.num_keypoints, 1, 10000000,
           "random keypoints per cloud, drawn from the voxel copy (all of it if fewer)");
  p.option("--voxel", c.keypoint_voxel_size, cli::off_or(1e-4, 1e3),
           "scnn: sample keypoints on a copy downsampled to this voxel (m) [R/6]; 0 = on the full cloud");
  p.option("--voxel-min-points", c.keypoint_voxel_min_points, 0, 1000000,
           "scnn: a voxel of that copy needs this many points (0: from the cloud's density, up to 3, so stray "
           "points are not keypoints; 1: every voxel)");
  p.option("--fpfh-voxel", c.fpfh.voxel_size, cli::between(1e-4, 1e3),
           "fpfh: voxel of the surface (m); radii are 2x (normals) and 5x (FPFH) this");
  p.option("--fpfh-voxel-min-points", c.fpfh.surface_min_points, 0, 1000000,
           "fpfh: a voxel of the surface needs this many points (1: every voxel, the classic baseline; 0: from the "
           "cloud's density, so stray points are left out)");
  p.option("--batch", c.inference.batch_size, 1, 65536, "network batch size");
  p.flag("--bf16", o.bf16, "network in bfloat16 (default where the CPU has native bf16: AVX-512 BF16 or AMX)");
  p.flag("--fp32", o.fp32, "network in float32");
  p.section("matching and estimation");
  p.flag("--no-mutual", o.no_mutual, "keep every nearest neighbour, not only mutual ones");
  cli::declare_estimator_flags(p, c, o.estimator, o.sc2_input);
  cli::declare_front_end_flag(p, o.front_end);
  p.option("--iterations", c.ransac.max_iterations, 1, 100000000, "RANSAC iterations cap (RANSAC, or the fallback)");
  p.option("--threshold", c.ransac.inlier_threshold, cli::between(1e-4, 1e3),
           "inlier threshold (m) of the estimators' verification (RANSAC, SC2, MAC)");
  p.flag("--icp", c.refine_icp, "refine with point-to-plane ICP on the full clouds");
  p.option("--min-inliers", c.trust.min_inliers, 3, 100000000,
           "trust rule: at least N matches within --trust-distance of the estimate");
  p.option("--min-inlier-ratio", c.trust.min_inlier_ratio, cli::between(0.0, 1.0),
           "trust rule: those matches / all correspondences at least this");
  p.option("--trust-distance", c.trust.inlier_distance, cli::between(1e-4, 1e3),
           "trust rule: the match distance it counts at (m; independent of --threshold)");
  p.option("--min-spread", c.trust.min_spread, cli::between(0.0, 1e3),
           "trust rule: smallest principal std of the matches (m; collinear/coplanar sets fail)");
  p.option("--max-free-space-share", c.trust.max_free_space_share, cli::between(0.0, 1.0),
           "trust rule (opt-in; 1 = off): where the free-space re-ranking ran, the pose's share in the other "
           "sensor's free space at most this");
  p.section("general");
  p.option("--seed", c.seed, "seed for keypoints, patches and RANSAC");
  p.option("--threads", c.num_threads, 0, 4096, "CPU threads (0: OMP_NUM_THREADS or all cores)");
  p.section("output");
  p.option("--gt", o.gt, "FILE", "ground-truth 4x4 T_target_source (16 numbers): also print RRE (deg), RTE (m)");
  p.option("--output", o.output, "FILE.json", "write the result as JSON");
  p.option("--aligned", o.aligned, "FILE.ply", "write SOURCE transformed into TARGET's frame");
  p.flag("--strict", o.strict, "exit 3 when the result is not trusted");
  p.flag("--quiet", o.quiet, "print only the 4x4 matrix");
  p.epilog(
      R"(Clouds: .pcd (ascii/binary/binary_compressed), .ply (ascii/binary), .las (1.0-1.4), .xyz/.txt/.csv (x y z per line,
separated by spaces, ',' or ';'; a first line of column names is skipped), .bin (KITTI float32 x y z intensity).
Units: metres.

exit codes: 0 result, 2 bad input or arguments, 3 untrusted result (--strict), 4 no transform found,
1 internal error.
)");
}

// Cross-flag rules the per-flag ranges cannot express.
void finish(Options& o) {
  RegistrarConfig& c = o.config;
  c.descriptor = parse_descriptor_kind(o.descriptor);
  c.estimator = parse_estimator_kind(o.estimator);
  c.front_end = cli::front_end_of(o.front_end);
  c.compat_input = parse_compat_input(o.sc2_input);
  if (o.bf16 && o.fp32) throw InputError("--bf16 and --fp32 exclude each other");
  if (o.bf16) c.inference.bf16 = true;
  if (o.fp32) c.inference.bf16 = false;
  c.matcher.mutual = !o.no_mutual;
  if (o.radius != "auto") {
    if (!o.preset.empty()) throw InputError("--preset and --radius exclude each other");
    o.radius_value = static_cast<float>(cli::parse_real("--radius", o.radius, cli::between(1e-4, 1e3)));
  }
}

// The scale of this run: --radius R, else --preset, else auto from the clouds. Every distance default
// follows it (apply_radius); a distance flag given explicitly keeps its value.
ScaleChoice resolve_scale(const Options& o, const PointsD& source, const PointsD& target, float model_radius) {
  ScaleChoice c;
  if (o.radius_value > 0.f) {
    c.radius = o.radius_value;
    c.reason = "--radius";
  } else if (!o.preset.empty()) {
    c = preset_scale(parse_scale_preset(o.preset), source, target);
  } else {
    c = choose_radius(source, target, model_radius);
    c.reason = "auto: " + c.reason;
  }
  return c;
}

// With no --model, the bundled model trained nearest the run's scale (auto: the data's R estimate; the
// indoor default or the outdoor model); the scale is then resolved against that model's R.
std::string choose_bundled_model(const Options& o, const PointsD& source, const PointsD& target) {
  const std::vector<std::string> paths = bundled_model_paths();
  if (paths.size() < 2) return "";  // only the default (or none: loading says so)
  std::vector<float> radii;
  for (const auto& path : paths) radii.push_back(read_model_info(path).spheroid.radius);
  float wanted = o.radius_value;
  if (!(wanted > 0.f) && !o.preset.empty()) wanted = preset_scale(parse_scale_preset(o.preset), source, target).radius;
  if (!(wanted > 0.f)) {
    const ScaleChoice c = choose_radius(source, target, radii.front());
    wanted = c.extent > 0.0 ? c.estimate : radii.front();
  }
  return paths[static_cast<std::size_t>(nearest_model_radius(wanted, radii))];
}

RegistrarConfig scaled_config(const Options& o, const cli::Parser& p, float radius) {
  RegistrarConfig c = o.config;
  apply_scale(c, radius);
  if (p.given("--threshold")) c.ransac.inlier_threshold = o.config.ransac.inlier_threshold;
  if (p.given("--verify-top-k")) c.verify.top_k = o.config.verify.top_k;
  if (p.given("--estimator")) c.estimator = o.config.estimator;
  if (p.given("--fpfh-voxel")) c.fpfh.voxel_size = o.config.fpfh.voxel_size;
  if (p.given("--voxel")) c.keypoint_voxel_size = o.config.keypoint_voxel_size;
  if (p.given("--trust-distance")) c.trust.inlier_distance = o.config.trust.inlier_distance;
  if (p.given("--min-spread")) c.trust.min_spread = o.config.trust.min_spread;
  return c;
}

// T re-expressed about the registration offsets: translate(-o_t) T translate(o_s).
Eigen::Matrix4d in_registration_frame(const Eigen::Matrix4d& T, const RegistrationResult& r) {
  Eigen::Matrix4d local = T;
  local.topRightCorner<3, 1>() += T.topLeftCorner<3, 3>() * r.source_offset - r.target_offset;
  return local;
}

std::string matrix_text(const Eigen::Matrix4d& T) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(6);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) os << (j ? " " : "") << std::setw(10) << T(i, j);
    os << "\n";
  }
  return os.str();
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_register", "SOURCE TARGET [options]",
                     "Estimates T_target_source, the rigid transform that maps SOURCE points into TARGET's frame.");
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return kOk;
  finish(o);
  const bool quiet = o.quiet;
  // Read everything the run needs before the slow part, so a typo fails fast.
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
  const bool have_gt = !o.gt.empty();
  if (have_gt) T_gt = load_matrix4(o.gt);
  if (!o.output.empty()) cli::check_writable(o.output, "--output");
  if (!o.aligned.empty()) cli::check_writable(o.aligned, "--aligned");
  if (parser.given("--model") && o.config.descriptor == DescriptorKind::Fpfh)
    std::cerr << "spherenet_register: warning: --model is ignored with --descriptor fpfh\n";

  Stopwatch total;
  const RawCloud source = read_cloud(o.clouds[0], 10);
  const RawCloud target = read_cloud(o.clouds[1], 10);
  for (const auto* cloud : {&source, &target})
    for (const auto& w : cloud->warnings)
      std::cerr << "spherenet_register: warning: " << o.clouds[cloud == &source ? 0 : 1] << ": " << w << "\n";
  const double load_s = total.seconds();
  std::shared_ptr<const ScnnModel> model;
  if (o.config.descriptor == DescriptorKind::Scnn) {
    if (!parser.given("--model")) o.config.model_path = choose_bundled_model(o, source.points, target.points);
    model = Registrar::load_model(o.config);
  }
  const float model_radius = model ? model->info().spheroid.radius : kReferenceRadius;
  const ScaleChoice scale = resolve_scale(o, source.points, target.points, model_radius);
  const RegistrarConfig config = scaled_config(o, parser, scale.radius);
  const Registrar registrar(config, model);
  const RegistrationResult result = registrar.align(source.points, target.points);

  std::ostringstream extra;
  double rre = 0.0, rte = 0.0;
  if (have_gt && result.converged) {
    // Errors in the frame the pair was registered in (origin at the rounded target centroid): the same
    // pair gives the same RTE wherever its coordinates' origin is (e.g. UTM), which a translation
    // difference taken about a far origin would not (it would grow with rotation error x distance).
    const Eigen::Matrix4d gt = in_registration_frame(T_gt, result),
                          est = in_registration_frame(result.T_target_source, result);
    rre = eval::rotation_error_deg(gt.topLeftCorner<3, 3>(), est.topLeftCorner<3, 3>());
    rte = eval::translation_error(gt.topRightCorner<3, 1>(), est.topRightCorner<3, 1>());
    extra << std::setprecision(8) << "\"rre_deg\": " << rre << ", \"rte_m\": " << rte << ", ";
  }
  extra << std::setprecision(8) << "\"radius_m\": " << scale.radius << ", \"scale_reason\": \""
        << json_escape(scale.reason) << "\", \"ransac_threshold_m\": " << config.ransac.inlier_threshold;
  if (quiet) {
    if (result.converged) std::cout << matrix_text(result.T_target_source);
  } else {
    std::cout << "source: " << o.clouds[0] << " (" << source.points.size() << " points";
    if (source.dropped_nonfinite) std::cout << ", " << source.dropped_nonfinite << " non-finite dropped";
    std::cout << ")\ntarget: " << o.clouds[1] << " (" << target.points.size() << " points";
    if (target.dropped_nonfinite) std::cout << ", " << target.dropped_nonfinite << " non-finite dropped";
    std::cout << ")\ndescriptor: " << to_string(config.descriptor);
    if (registrar.model())
      std::cout << " (" << registrar.model()->info().name << ", " << registrar.model()->path() << ")";
    std::cout << "\nscale: R = " << std::fixed << std::setprecision(3) << scale.radius << " m (" << scale.reason
              << "); inlier threshold " << config.ransac.inlier_threshold << " m";
    if (config.descriptor == DescriptorKind::Fpfh)
      std::cout << ", FPFH voxel " << config.fpfh.voxel_size << " m"
                << (config.fpfh.surface_min_points != 1 ? " without stray-point voxels" : "");
    if (config.descriptor == DescriptorKind::Scnn) {
      if (config.keypoint_voxel_size > 0.f)
        std::cout << ", keypoints from a " << config.keypoint_voxel_size << " m voxel copy";
      else
        std::cout << ", keypoints from the full cloud";
    }
    if (config.verify.top_k > 0)
      std::cout << "; verification of the best " << config.verify.top_k << " poses";
    else if (config.free_space.top_k > 0)
      std::cout << "; free-space check of the best " << config.free_space.top_k << " poses"
                << (result.free_space_candidates > 0
                        ? ""
                        : " (not run: under " + std::to_string(config.free_space.min_keypoints) +
                              " keypoints, a sensor far from its file's origin, or no hypothesis)");
    std::cout << std::defaultfloat;
    std::cout << "\nkeypoints: " << result.num_source_keypoints << " / " << result.num_target_keypoints
              << "   correspondences: " << result.num_correspondences << "   inliers: " << result.num_inliers << " ("
              << std::fixed << std::setprecision(1) << 100.0 * result.inlier_ratio << "%)\n";
    std::cout << "estimator: " << to_string(result.estimator)
              << (result.estimator_fallback
                      ? " (" + to_string(config.estimator) + " found no hypothesis: RANSAC fallback)"
                      : std::string());
    if (config.estimator == EstimatorKind::Both)
      std::cout << " (inliers: sc2 " << result.sc2_verified_inliers << ", ransac " << result.ransac_verified_inliers
                << ")";
    if (config.estimator == EstimatorKind::All)
      std::cout << " (inliers: sc2 " << result.sc2_verified_inliers << ", mac " << result.mac_verified_inliers
                << ", ransac " << result.ransac_verified_inliers << ")";
    std::cout << "\n";
    if (result.converged) {
      std::cout << "T_target_source"
                << (result.icp_refined ? " (ICP refined)"
                    : result.polished  ? " (refit on the matches within the trust distance)"
                                       : "")
                << ":\n"
                << matrix_text(result.T_target_source);
      const TrustRule& rule = config.trust;
      std::cout << "trusted: " << (result.trusted ? "yes" : "no") << " (" << result.trust_inliers << " matches within "
                << std::setprecision(3) << rule.inlier_distance << " m = " << std::setprecision(1)
                << 100.0 * result.trust_inlier_ratio << "%, spread " << std::setprecision(3) << result.inlier_spread
                << " m; rule: >= " << rule.min_inliers << ", >= " << std::defaultfloat << 100.0 * rule.min_inlier_ratio
                << "%, >= " << rule.min_spread << " m";
      if (result.free_space_share >= 0.0 && rule.max_free_space_share < 1.0)
        std::cout << "; free space " << std::setprecision(3) << result.free_space_share
                  << " <= " << rule.max_free_space_share;
      std::cout << ")\n";
      if (have_gt) std::cout << std::setprecision(3) << "RRE: " << rre << " deg   RTE: " << rte << " m\n";
    } else {
      std::cout << "no transform found (" << to_string(config.estimator)
                << (result.estimator_fallback ? " and its RANSAC fallback" : "") << " found no consistent model)\n";
    }
    std::cout << std::setprecision(3) << "times (s): load " << load_s;
    for (const auto& [name, s] : stage_time_list(result.times)) std::cout << ", " << name << " " << s;
    std::cout << ", total " << total.seconds() << "\n";
  }
  if (!o.output.empty()) cli::write_file(o.output, to_json(result, extra.str()));
  if (!o.aligned.empty() && result.converged) {
    // The source in the target's frame, relative to the target's offset (float keeps millimetres there).
    const Eigen::Matrix3d R = result.T_target_source.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = result.T_target_source.topRightCorner<3, 1>() - result.target_offset;
    Points aligned(source.points.size());
    for (std::size_t i = 0; i < aligned.size(); ++i) aligned[i] = (R * source.points[i] + t).cast<float>();
    cli::write_file_with(o.aligned, [&](const std::string& file) { save_ply(file, aligned, result.target_offset); });
  }
  if (!result.converged) return kNoTransform;
  if (o.strict && !result.trusted) return kUntrusted;
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_register", [&] { return run(argc, argv); });
}
