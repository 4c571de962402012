// SPDX-License-Identifier: BSD-3-Clause
// spherenet_register: rigid registration of two point clouds (SphereNet descriptor or FPFH).
#include "cli_args.hpp"
#include "pipeline_flags.hpp"

#include <spherenet/features/scnn_model.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/registration/pose_error.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/result_json.hpp>
#include <spherenet/registration/setup.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/timer.hpp>

#include <iomanip>
#include <iostream>
#include <sstream>

using namespace spherenet;

namespace {

enum ExitCode { kOk = 0, kInternal = 1, kBadInput = 2, kUntrusted = 3, kNoTransform = 4 };

struct Options {
  cli::PipelineOptions pipeline;
  bool strict = false, quiet = false;
  std::string gt, output, aligned;
  std::vector<std::string> clouds;  // SOURCE TARGET
};

void declare(cli::Parser& p, Options& o) {
  p.positionals(o.clouds, 2, 2, "SOURCE and TARGET");
  cli::declare_pipeline_flags(p, o.pipeline);
  p.section("output");
  p.option("--gt", o.gt, "FILE", "ground-truth 4x4 T_target_source (16 numbers): also print RRE (deg), RTE (m)");
  p.option("--output", o.output, "FILE.json", "write the result as JSON (fields: docs/cli.md)");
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

RawCloud read_input(const std::string& path) {
  RawCloud cloud = read_cloud(path, 10);
  for (const auto& w : cloud.warnings) std::cerr << "spherenet_register: warning: " << path << ": " << w << "\n";
  return cloud;
}

// Errors in the frame the pair was registered in (origin at the rounded target centroid): the same pair gives
// the same RTE wherever its coordinates' origin is (e.g. UTM), which a translation difference taken about a far
// origin would not (it would grow with rotation error x distance).
struct GroundTruthError {
  double rre_deg = 0.0, rte_m = 0.0;
};
GroundTruthError gt_error(const Eigen::Matrix4d& T_gt, const RegistrationResult& r) {
  const Eigen::Matrix4d gt = in_registration_frame(T_gt, r), est = in_registration_frame(r.T_target_source, r);
  return {rotation_error_deg(gt.topLeftCorner<3, 3>(), est.topLeftCorner<3, 3>()),
          translation_error(gt.topRightCorner<3, 1>(), est.topRightCorner<3, 1>())};
}

// Everything one run produced, for the report and the output files.
struct Run {
  std::string source_path, target_path;
  RawCloud source, target;
  RunSetup setup;
  RegistrationResult result;
  bool have_gt = false;
  GroundTruthError error;
  double load_seconds = 0.0;
  Stopwatch total;
};

void print_inputs(const Run& run, const Registrar& registrar) {
  const RegistrarConfig& c = run.setup.config;
  for (const auto* cloud : {&run.source, &run.target}) {
    std::cout << (cloud == &run.source ? "source: " : "target: ")
              << (cloud == &run.source ? run.source_path : run.target_path) << " (" << cloud->points.size()
              << " points";
    if (cloud->dropped_nonfinite) std::cout << ", " << cloud->dropped_nonfinite << " non-finite dropped";
    std::cout << ")\n";
  }
  std::cout << "descriptor: " << to_string(c.descriptor);
  if (registrar.model())
    std::cout << " (" << registrar.model()->info().name << ", " << registrar.model()->path() << ", "
              << registrar.model()->engine() << ")";
  std::cout << "\nscale: R = " << std::fixed << std::setprecision(3) << run.setup.scale.radius << " m ("
            << run.setup.scale.reason << "); inlier threshold " << c.ransac.inlier_threshold << " m";
  if (c.descriptor == DescriptorKind::Fpfh)
    std::cout << ", FPFH voxel " << c.fpfh.voxel_size << " m"
              << (c.fpfh.surface_min_points != 1 ? " without stray-point voxels" : "");
  else if (c.keypoint_voxel_size > 0.f)
    std::cout << ", keypoints from a " << c.keypoint_voxel_size << " m voxel copy";
  else
    std::cout << ", keypoints from the full cloud";
  const VerifyReport& v = run.result.diagnostics.verification;
  if (c.verify.top_k > 0)
    std::cout << "; verification of the best " << c.verify.top_k << " poses";
  else if (c.free_space.top_k > 0)
    std::cout << "; free-space check of the best " << c.free_space.top_k << " poses"
              << (v.candidates > 0 ? ""
                                   : " (not run: under " + std::to_string(c.free_space.min_keypoints) +
                                         " keypoints, a sensor far from its file's origin, or no hypothesis)");
  std::cout << std::defaultfloat << "\n";
}

void print_verdict(const Run& run) {
  const RegistrationResult& r = run.result;
  const TrustEvidence& e = r.diagnostics.trust;
  std::cout << "trusted: " << (r.trusted ? "yes" : "no") << " (confidence " << std::fixed << std::setprecision(3)
            << r.confidence << (r.trusted ? " >= " : " < ") << r.diagnostics.confidence_threshold << "; " << e.inliers
            << " matches within " << std::defaultfloat << run.setup.config.trust.inlier_distance
            << " m = " << std::fixed << std::setprecision(1) << 100.0 * e.inlier_ratio << "%, spread "
            << std::setprecision(3) << e.spread << " m";
  if (e.far_rival_inliers > 0) std::cout << ", another pose with " << e.far_rival_inliers;
  if (e.surface.on >= 0.0)
    std::cout << ", " << std::setprecision(0) << 100.0 * e.surface.on << "% of the surface on the other";
  std::cout << std::defaultfloat << ")\n";
  if (run.have_gt)
    std::cout << std::setprecision(3) << "RRE: " << run.error.rre_deg << " deg   RTE: " << run.error.rte_m << " m\n";
}

void print_result(const Run& run) {
  const RegistrationResult& r = run.result;
  const RegistrationDiagnostics& d = r.diagnostics;
  std::cout << "keypoints: " << d.num_source_keypoints << " / " << d.num_target_keypoints
            << (d.keypoint_rounds > 1 ? " (round " + std::to_string(d.keypoint_rounds) + ")" : "")
            << "   correspondences: " << r.num_correspondences << "   inliers: " << r.num_inliers << " (" << std::fixed
            << std::setprecision(1) << 100.0 * r.inlier_ratio << "%)\n"
            << std::defaultfloat;
  std::cout << "estimator: " << d.estimator
            << (d.estimator_fallback ? " (" + d.estimator_requested + " found no hypothesis: RANSAC fallback)" : "")
            << "\n";
  if (r.converged) {
    std::cout << "T_target_source"
              << (r.icp_refined ? " (ICP refined)"
                  : d.polished  ? " (refit on the matches within the trust distance)"
                                : "")
              << ":\n"
              << matrix_text(r.T_target_source);
    print_verdict(run);
  } else {
    std::cout << "no transform found (" << d.estimator_requested
              << (d.estimator_fallback ? " and its RANSAC fallback" : "") << " found no consistent model)\n";
  }
  std::cout << std::setprecision(3) << "times (s): load " << run.load_seconds;
  for (const auto& [name, s] : stage_time_list(r.times)) std::cout << ", " << name << " " << s;
  std::cout << ", total " << run.total.seconds() << "\n";
}

std::string json_extra(const Run& run) {
  std::ostringstream extra;
  extra << std::setprecision(8) << "{";
  if (run.have_gt && run.result.converged)
    extra << "\"rre_deg\": " << run.error.rre_deg << ", \"rte_m\": " << run.error.rte_m << ", ";
  extra << "\"radius_m\": " << run.setup.scale.radius << ", \"scale_reason\": " << json_quoted(run.setup.scale.reason)
        << ", \"inlier_threshold_m\": " << run.setup.config.ransac.inlier_threshold << "}";
  return extra.str();
}

void write_outputs(const Options& o, const Run& run) {
  const RegistrationResult& r = run.result;
  if (!o.output.empty()) cli::write_file(o.output, to_json(r, json_extra(run)));
  if (o.aligned.empty() || !r.converged) return;
  // The source in the target's frame, relative to the target's offset (float keeps millimetres there).
  const Eigen::Matrix3d R = r.T_target_source.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = r.T_target_source.topRightCorner<3, 1>() - r.target_offset;
  Points aligned(run.source.points.size());
  for (std::size_t i = 0; i < aligned.size(); ++i) aligned[i] = (R * run.source.points[i] + t).cast<float>();
  cli::write_file_with(o.aligned, [&](const std::string& file) { save_ply(file, aligned, r.target_offset); });
}

int run(int argc, char** argv) {
  Options o;
  cli::Parser parser("spherenet_register", "SOURCE TARGET [options]",
                     "Estimates T_target_source, the rigid transform that maps SOURCE points into TARGET's frame.");
  declare(parser, o);
  if (!parser.parse(argc, argv, std::cout)) return kOk;
  const RegistrationOptions options = cli::registration_options(parser, o.pipeline);
  // Read everything the run needs before the slow part, so a typo fails fast.
  Run run;
  run.have_gt = !o.gt.empty();
  const Eigen::Matrix4d T_gt = run.have_gt ? load_matrix4(o.gt) : Eigen::Matrix4d::Identity();
  if (!o.output.empty()) cli::check_writable(o.output, "--output");
  if (!o.aligned.empty()) cli::check_writable(o.aligned, "--aligned");
  if (parser.given("--model") && options.descriptor == DescriptorKind::Fpfh)
    std::cerr << "spherenet_register: warning: --model is ignored with --descriptor fpfh\n";
  run.source_path = o.clouds[0];
  run.target_path = o.clouds[1];
  run.source = read_input(run.source_path);
  run.target = read_input(run.target_path);
  run.load_seconds = run.total.seconds();
  run.setup = prepare_run(options, run.source.points, run.target.points);
  cli::adopt_resolved(run.setup, o.pipeline);
  parser.write_config_if_requested();
  const Registrar registrar(run.setup.config, run.setup.model);
  run.result = registrar.align(run.source.points, run.target.points);
  if (run.have_gt && run.result.converged) run.error = gt_error(T_gt, run.result);
  if (o.quiet) {
    if (run.result.converged) std::cout << matrix_text(run.result.T_target_source);
  } else {
    print_inputs(run, registrar);
    print_result(run);
  }
  write_outputs(o, run);
  if (!run.result.converged) return kNoTransform;
  if (o.strict && !run.result.trusted) return kUntrusted;
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_app("spherenet_register", [&] { return run(argc, argv); });
}
