// spherenet_register: rigid registration of two point clouds (SphereNet descriptor or FPFH).
#include "cli_args.hpp"

#include <spherenet/eval/metrics.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/result_json.hpp>
#include <spherenet/util/timer.hpp>

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

using namespace spherenet;

namespace {

enum ExitCode { kOk = 0, kInternal = 1, kBadInput = 2, kUntrusted = 3, kNoTransform = 4 };

const char* kUsage = R"(usage: spherenet_register SOURCE TARGET [options]

Estimates T_target_source, the rigid transform that maps SOURCE points into TARGET's frame.
Clouds: .pcd (ascii/binary/binary_compressed), .ply (ascii/binary), .xyz/.txt (x y z per line),
.bin (KITTI float32 x y z intensity). Units: metres.

descriptor:
  --descriptor NAME     scnn (default: the bundled SphereNet model) or fpfh
  --model FILE          SphereNet TorchScript model (default: models/spherenet_default.pt)
  --keypoints N         random keypoints per cloud (default 5000; all points if fewer)
  --voxel V             scnn: downsample to V metres before sampling keypoints (default 0 = off)
  --fpfh-voxel V        fpfh: voxel of the surface (default 0.05); radii are 2x (normals), 5x (FPFH)
  --batch N             network batch size (default 256)
  --bf16 | --fp32       network precision (default: bf16 where the CPU has native bfloat16, AVX-512 BF16
                        or AMX, about 2x faster; fp32 elsewhere)
matching and estimation:
  --no-mutual           keep every nearest neighbour, not only mutual ones
  --iterations N        RANSAC iterations cap (default 50000)
  --threshold T         RANSAC inlier threshold in metres (default 0.05)
  --icp                 refine with point-to-plane ICP on the full clouds
  --min-inliers N       trust rule: at least N inliers (default 30)
  --min-inlier-ratio R  trust rule: inliers / correspondences >= R (default 0.05)
general:
  --seed S              seed for keypoints, patches and RANSAC (default 42)
  --threads N           CPU threads (default: all cores)
output:
  --gt FILE             ground-truth 4x4 T_target_source (16 numbers): also print RRE (deg), RTE (m)
  --output FILE.json    write the result as JSON
  --aligned FILE.ply    write SOURCE transformed into TARGET's frame
  --strict              exit 3 when the result is not trusted
  --quiet               print only the 4x4 matrix

exit codes: 0 result, 2 bad input or arguments, 3 untrusted result (--strict), 4 no transform found,
1 internal error.
)";

RegistrarConfig config_from(const cli::Args& a) {
  RegistrarConfig c;
  c.descriptor = parse_descriptor_kind(a.get("--descriptor", "scnn"));
  c.model_path = a.get("--model", "");
  c.num_keypoints = static_cast<int>(a.get_int("--keypoints", c.num_keypoints));
  if (c.num_keypoints <= 0) throw InputError("--keypoints must be positive");
  c.voxel_size = static_cast<float>(a.get_double("--voxel", c.voxel_size));
  if (c.voxel_size < 0.f) throw InputError("--voxel must be >= 0");
  c.fpfh.voxel_size = static_cast<float>(a.get_double("--fpfh-voxel", c.fpfh.voxel_size));
  if (!(c.fpfh.voxel_size > 0.f)) throw InputError("--fpfh-voxel must be positive");
  c.inference.batch_size = static_cast<int>(a.get_int("--batch", c.inference.batch_size));
  if (c.inference.batch_size <= 0) throw InputError("--batch must be positive");
  if (a.has("--bf16") && a.has("--fp32")) throw InputError("--bf16 and --fp32 exclude each other");
  if (a.has("--bf16")) c.inference.bf16 = true;
  if (a.has("--fp32")) c.inference.bf16 = false;
  c.matcher.mutual = !a.has("--no-mutual");
  c.ransac.max_iterations = static_cast<int>(a.get_int("--iterations", c.ransac.max_iterations));
  c.ransac.inlier_threshold = static_cast<float>(a.get_double("--threshold", c.ransac.inlier_threshold));
  c.icp = a.has("--icp");
  c.trust.min_inliers = static_cast<int>(a.get_int("--min-inliers", c.trust.min_inliers));
  c.trust.min_inlier_ratio = a.get_double("--min-inlier-ratio", c.trust.min_inlier_ratio);
  const long seed = a.get_int("--seed", 42);
  if (seed < 0) throw InputError("--seed must be >= 0");
  c.seed = static_cast<std::uint64_t>(seed);
  c.num_threads = static_cast<int>(a.get_int("--threads", 0));
  if (c.num_threads < 0) throw InputError("--threads must be >= 0");
  return c;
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
  const cli::Args args(argc, argv,
                       {"--descriptor", "--model", "--keypoints", "--voxel", "--fpfh-voxel", "--batch", "--iterations",
                        "--threshold", "--min-inliers", "--min-inlier-ratio", "--seed", "--threads", "--gt",
                        "--output", "--aligned"},
                       {"--bf16", "--fp32", "--no-mutual", "--icp", "--strict", "--quiet"});
  if (args.help()) {
    std::cout << kUsage;
    return kOk;
  }
  if (args.positional().size() != 2) throw InputError("expected SOURCE and TARGET (see --help)");
  const RegistrarConfig config = config_from(args);
  const bool quiet = args.has("--quiet");
  // Read everything the run needs before the slow part, so a typo fails fast.
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
  const bool have_gt = args.has("--gt");
  if (have_gt) T_gt = load_matrix4(args.get("--gt", ""));

  Stopwatch total;
  const LoadedCloud source = load_cloud(args.positional()[0], 10);
  const LoadedCloud target = load_cloud(args.positional()[1], 10);
  const double load_s = total.seconds();
  const Registrar registrar(config);
  const RegistrationResult result = registrar.align(source.points, target.points);

  std::ostringstream extra;
  double rre = 0.0, rte = 0.0;
  if (have_gt && result.converged) {
    rre = eval::rotation_error_deg(T_gt.topLeftCorner<3, 3>(), result.T_target_source.topLeftCorner<3, 3>());
    rte = eval::translation_error(T_gt.topRightCorner<3, 1>(), result.T_target_source.topRightCorner<3, 1>());
    extra << std::setprecision(8) << "\"rre_deg\": " << rre << ", \"rte_m\": " << rte;
  }
  if (quiet) {
    if (result.converged) std::cout << matrix_text(result.T_target_source);
  } else {
    std::cout << "source: " << args.positional()[0] << " (" << source.points.size() << " points";
    if (source.dropped_nonfinite) std::cout << ", " << source.dropped_nonfinite << " non-finite dropped";
    std::cout << ")\ntarget: " << args.positional()[1] << " (" << target.points.size() << " points";
    if (target.dropped_nonfinite) std::cout << ", " << target.dropped_nonfinite << " non-finite dropped";
    std::cout << ")\ndescriptor: " << to_string(config.descriptor);
    if (registrar.model()) std::cout << " (" << registrar.model()->info().name << ", " << registrar.model()->path() << ")";
    std::cout << "\nkeypoints: " << result.num_source_keypoints << " / " << result.num_target_keypoints
              << "   correspondences: " << result.num_correspondences << "   inliers: " << result.num_inliers << " ("
              << std::fixed << std::setprecision(1) << 100.0 * result.inlier_ratio << "%)\n";
    if (result.converged) {
      std::cout << "T_target_source" << (result.icp_refined ? " (ICP refined)" : "") << ":\n"
                << matrix_text(result.T_target_source);
      std::cout << "trusted: " << (result.trusted ? "yes" : "no") << " (rule: >= " << config.trust.min_inliers
                << " inliers and ratio >= " << std::setprecision(3) << config.trust.min_inlier_ratio << ")\n";
      if (have_gt) std::cout << std::setprecision(3) << "RRE: " << rre << " deg   RTE: " << rte << " m\n";
    } else {
      std::cout << "no transform found (RANSAC found no consistent model)\n";
    }
    std::cout << std::setprecision(3) << "times (s): load " << load_s;
    for (const auto& [name, s] : result.times) std::cout << ", " << name << " " << s;
    std::cout << ", total " << total.seconds() << "\n";
  }
  if (args.has("--output")) {
    const std::string path = args.get("--output", "");
    std::ofstream os(path);
    if (!os) throw InputError("cannot write '" + path + "'");
    os << to_json(result, extra.str());
  }
  if (args.has("--aligned") && result.converged) {
    Points aligned;
    aligned.reserve(source.points.size());
    const Eigen::Matrix4f T = result.T_target_source.cast<float>();
    for (const auto& p : source.points) aligned.push_back(T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>());
    save_ply(args.get("--aligned", ""), aligned);
  }
  if (!result.converged) return kNoTransform;
  if (args.has("--strict") && !result.trusted) return kUntrusted;
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::guarded_main("spherenet_register", [&] { return run(argc, argv); }, kBadInput, kInternal);
}
