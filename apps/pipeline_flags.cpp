// SPDX-License-Identifier: BSD-3-Clause
#include "pipeline_flags.hpp"

#include <spherenet/registration/registrar.hpp>

#include <iomanip>
#include <sstream>

namespace spherenet::cli {
namespace {

void declare_mac_flags(Parser& p, MacConfig& m, int& verify_candidates) {
  p.option("--mac-max-candidates", m.max_candidates, 3, 20000,
           "mac: at most this many correspondences in the graph (best first)");
  p.option("--mac-tau-ratio", m.compatibility_ratio, between(0.1, 20.0),
           "mac: pair compatibility threshold = this x the inlier threshold");
  p.option("--mac-min-common", m.min_common, 0, 100000,
           "mac: an edge needs at least this many candidates compatible with both ends (0: first-order graph)");
  p.option("--mac-max-calls", m.max_calls_per_node, 1, 100000000,
           "mac: Bron-Kerbosch calls per outer vertex (bounds the clique enumeration)");
  p.option("--mac-max-work", m.max_work_per_node, 0, 2000000000,
           "mac: also stop an outer vertex's search once its pivot scans compared this many 64-bit words (bounds "
           "the cost on dense graphs; 0: no bound)");
  p.option("--mac-prescreen-share", m.prescreen_share, between(0.0, 1.0),
           "mac --mac-verify-candidates: count a clique fit over the candidates only if its mutual-match count is at "
           "least this x the best fit's (0: every fit)");
  p.option("--mac-max-verified", m.max_verified, 0, 1000000,
           "mac --mac-verify-candidates: count at most this many clique fits (the best by their mutual-match count) "
           "over the candidates (0: every fit above the prescreen share)");
  p.option("--mac-max-hypotheses", m.max_hypotheses, 1, 1000000,
           "mac: node-guided cliques fitted and verified, heaviest first");
  p.option("--mac-verify-candidates", verify_candidates, 0, 64,
           "mac: verify its clique fits over the top-K candidates of both directions (K <= 3: taken from the "
           "mutual matching's own pass, more: one more pass; 0: over the mutual matches, plain MAC)");
}

void declare_verify_flags(Parser& p, VerifyConfig& v) {
  p.option("--verify-top-k", v.top_k, 0, 10000,
           "surface-overlap verification: the estimator's best K distinct hypotheses (and its result), refit, "
           "compete by surface overlap x inliers (0: off; default 0, and 10 at street scale R >= 0.78 m)");
  p.option("--verify-distance-ratio", v.distance_ratio, between(0.1, 20.0),
           "verification: overlap distance = this x the inlier threshold");
  p.option("--verify-voxel-ratio", v.voxel_ratio, between(0.0, 20.0),
           "verification: surfaces voxel-downsampled at this x the inlier threshold (0: full clouds)");
  p.option("--verify-min-variation", v.min_variation, between(0.0, 1.0),
           "verification: only points whose surface variation is at least this score (0: all; planes ~0)");
  p.option("--verify-min-inlier-share", v.min_inlier_share, between(0.0, 1.0),
           "verification: a hypothesis needs at least this x the best one's inlier count");
  p.option("--verify-max-points", v.max_source_points, 1, 1000000,
           "verification: source surface samples scored per hypothesis");
}

void declare_free_space_flags(Parser& p, FreeSpaceConfig& f) {
  p.option("--free-space-top-k", f.top_k, 0, 10000,
           "free-space re-ranking, wherever --verify-top-k is 0: the estimator's best K distinct hypotheses (and "
           "its result), refit, compete by support x (1 - share laid into the other sensor's seen-through space)^"
           "power; each cloud's sensor is taken at its file's origin (0: off, the inlier count decides)");
  p.option("--free-space-margin", f.margin_ratio, between(0.01, 100.0),
           "free space: a point is in it when nearer to the sensor than the surface by this x the inlier threshold");
  p.option("--free-space-bin", f.bin_deg, between(0.01, 90.0),
           "free space: direction bins of each cloud's range image (degrees)");
  p.option("--free-space-min-keypoints", f.min_keypoints, 0, 100000000,
           "free space: each cloud needs at least this many keypoints, else the count decides");
  p.option("--free-space-power", f.power, between(0.0, 100.0),
           "free space: score = support x (1 - violating share)^this");
}

void declare_describe_flags(Parser& p, PipelineOptions& o) {
  RegistrarConfig& c = o.config;
  p.option("--voxel", c.keypoint_voxel_size, off_or(1e-4, 1e3),
           "scnn: sample keypoints on a copy downsampled to this voxel (m; R / 6 unless given); 0 = on the full cloud");
  p.option("--voxel-min-points", c.keypoint_voxel_min_points, 0, 1000000,
           "scnn: a voxel of that copy needs this many points (0: from the cloud's density, up to 3, so stray "
           "points are not keypoints; 1: every voxel)");
  p.option("--fpfh-voxel", c.fpfh.voxel_size, between(1e-4, 1e3),
           "fpfh: voxel of the surface (m; R / 6 unless given); radii are 2x (normals) and 5x (FPFH) this");
  p.option("--fpfh-voxel-min-points", c.fpfh.surface_min_points, 0, 1000000,
           "fpfh: a voxel of the surface needs this many points (1: every voxel, the classic baseline; 0: from the "
           "cloud's density, so stray points are left out)");
  p.list("--keypoint-rounds", c.keypoint_rounds, 1, 10000000,
         "effort that adapts: keypoint counts tried before --keypoints, each round only while the result is not "
         "trusted, keeping the descriptors of the round before (--keypoints given without this flag: no rounds)");
  p.option("--batch", c.inference.batch_size, 1, 65536, "scnn: libtorch network batch size");
  p.flag("--bf16", o.bf16, "scnn: network in bfloat16 on libtorch (default: float32 on the native engine)");
  p.flag("--fp32", o.fp32, "scnn: network in float32 (the default; overrides a settings file's bf16)");
  p.choice("--engine", o.engine, {"auto", "native", "libtorch"},
           "scnn: who runs the network: native = spherenet's fp32 kernels (AVX2 + FMA, AVX-512 where the CPU has "
           "them), "
           "no libtorch loaded; libtorch = the TorchScript graph; auto = native unless bf16");
  declare_front_end_flag(p, o.front_end);
}

void declare_estimate_detail_flags(Parser& p, PipelineOptions& o) {
  RegistrarConfig& c = o.config;
  p.flag("--no-mutual", o.no_mutual, "keep every nearest neighbour, not only mutual ones");
  p.option("--iterations", c.ransac.max_iterations, 1, 100000000, "RANSAC iterations cap (RANSAC, or the fallback)");
  p.option("--ransac-min-sample-distance", c.ransac.min_sample_distance, off_or(1e-4, 1e3),
           "RANSAC degenerate-sample rule: sample points at least this far apart in source and target (m); 0 = "
           "PCL's rule (farther than the correspondences' mean principal std)");
  declare_mac_flags(p, c.mac, c.mac_verify_candidates);
  declare_verify_flags(p, c.verify);
  declare_free_space_flags(p, c.free_space);
}

void declare_trust_flags(Parser& p, TrustRule& t) {
  p.option("--min-confidence", t.min_confidence, between(-1.0, 1.0),
           "trusted when the confidence is at least this (-1: the bundled model's threshold, chosen for >= 99.5% "
           "precision)");
  p.option("--trust-distance", t.inlier_distance, between(1e-4, 1e3),
           "the match distance the confidence's evidence is counted at (m; R / 6 unless given); independent of "
           "--threshold");
}

}  // namespace

void declare_estimate_choice_flags(Parser& p, PipelineOptions& o) {
  p.choice("--estimator", o.estimator, {"mac", "ransac"},
           "mac: maximal cliques verified over the top-3 candidates, RANSAC as fallback; ransac: PCL RANSAC "
           "(default mac, ransac at street scale)");
  p.option("--threshold", o.config.ransac.inlier_threshold, between(1e-4, 1e3),
           "inlier threshold (m) of the estimators and verifiers (R / 6 unless given)");
}

void declare_pipeline_flags(Parser& p, PipelineOptions& o) {
  RegistrarConfig& c = o.config;
  p.section("registration");
  p.choice("--preset", o.preset, {"object", "indoor", "outdoor"},
           "a known scale instead of auto: object R = the auto estimate kept within 0.02-0.10 m, indoor 0.30 m, "
           "outdoor (LiDAR) 2.0 m");
  p.option("--radius", o.radius, "R|auto",
           "support radius R of the descriptor (m); every distance default follows it unless given explicitly. "
           "auto: from the smaller cloud's extent, the model's own R unless the data is more than 2x off");
  p.choice("--descriptor", o.descriptor, {"scnn", "fpfh"}, "scnn: the SphereNet model; fpfh: the classic baseline");
  p.option("--model", c.model_path, "FILE",
           "SphereNet TorchScript model (default: the bundled model trained nearest the run's scale)");
  p.option("--keypoints", c.num_keypoints, 1, 10000000,
           "random keypoints per cloud, the most a pair gets; given, every pair gets exactly this many (default: "
           "500, 1000, 2500, then 5000 while the result is not trusted; --keypoint-rounds)");
  declare_estimate_choice_flags(p, o);
  p.flag("--icp", c.refine_icp, "refine with point-to-plane ICP on the full clouds");
  p.option("--seed", c.seed, "seed for keypoints, patches and RANSAC");
  p.option("--threads", c.num_threads, 0, 4096, "CPU threads (0: OMP_NUM_THREADS or all cores)");
  declare_expert_flags(p, o);
}

void declare_expert_flags(Parser& p, PipelineOptions& o) {
  p.expert_section("describe");
  declare_describe_flags(p, o);
  p.expert_section("match and estimate");
  declare_estimate_detail_flags(p, o);
  p.expert_section("trust rule");
  declare_trust_flags(p, o.config.trust);
}

void finish_pipeline(PipelineOptions& o) {
  RegistrarConfig& c = o.config;
  c.descriptor = parse_descriptor_kind(o.descriptor);
  c.estimator = parse_estimator_kind(o.estimator);
  c.front_end = front_end_of(o.front_end);
  if (o.bf16 && o.fp32) throw InputError("--bf16 and --fp32 exclude each other");
  if (o.bf16) c.inference.bf16 = true;
  if (o.fp32) c.inference.bf16 = false;
  c.inference.engine = parse_network_engine(o.engine);
  c.matcher.mutual = !o.no_mutual;
}

ExplicitSettings explicit_settings(const Parser& p) {
  ExplicitSettings g;
  g.inlier_threshold = p.given("--threshold");
  g.fpfh_voxel = p.given("--fpfh-voxel");
  g.keypoint_voxel = p.given("--voxel");
  g.trust_distance = p.given("--trust-distance");
  g.estimator = p.given("--estimator");
  g.verify_top_k = p.given("--verify-top-k");
  return g;
}

namespace {

// A float as text that reads back to the same float.
std::string exact_text(float value) {
  std::ostringstream os;
  os << std::setprecision(9) << value;
  return os.str();
}

}  // namespace

void adopt_config(const RegistrarConfig& c, PipelineOptions& o) {
  o.config = c;
  o.descriptor = to_string(c.descriptor);
  o.estimator = to_string(c.estimator);
  o.front_end = front_end_name(c.front_end);
  o.bf16 = c.inference.bf16;
  o.fp32 = !c.inference.bf16;
  o.engine = to_string(c.inference.engine);
  o.no_mutual = !c.matcher.mutual;
}

void adopt_resolved(const RunSetup& setup, PipelineOptions& o) {
  adopt_config(setup.config, o);
  o.radius = exact_text(setup.scale.radius);
  o.preset.clear();
}

RegistrationOptions registration_options(const Parser& p, PipelineOptions& o) {
  finish_pipeline(o);
  RegistrationOptions r;
  const RegistrarConfig& c = o.config;
  r.descriptor = c.descriptor;
  r.preset = o.preset;
  if (o.radius != "auto") r.radius = static_cast<float>(parse_real("--radius", o.radius, between(1e-4, 1e3)));
  check_scale_request({r.radius, r.preset});  // the library's rule, before any file is read
  r.model_path = c.model_path;
  r.num_keypoints = c.num_keypoints;
  r.adaptive_keypoints = !p.given("--keypoints") || p.given("--keypoint-rounds");
  if (p.given("--estimator")) r.estimator = c.estimator;
  if (p.given("--threshold")) r.inlier_threshold = c.ransac.inlier_threshold;
  r.refine_icp = c.refine_icp;
  r.seed = c.seed;
  r.num_threads = c.num_threads;
  r.advanced = c;
  r.given = explicit_settings(p);
  return r;
}

}  // namespace spherenet::cli
