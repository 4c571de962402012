// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// One number for the scale of a registration: the descriptor's support radius R. Every distance default of
// RegistrarConfig is a fixed ratio of it (set for R = 0.30 m, the 3DMatch setting of the paper and of the
// default model), so objects, rooms and streets differ by R alone:
//
//   distance                         ratio    at R = 0.30 m
//   estimators' inlier threshold     R / 6    0.05 m   (RANSAC, MAC)
//   FPFH surface voxel               R / 6    0.05 m   (normal radius 2x, feature radius 5x the voxel)
//   SCNN keypoint voxel              R / 6    0.05 m   (keypoints are drawn from this voxel copy)
//   ICP voxel                        R / 12   0.025 m
//   ICP correspondence distance      R / 6    0.05 m
//   trust rule inlier distance       R / 6    0.05 m
//   trust rule minimum spread        R / 3    0.10 m
//   verification: poses one apart    R / 3    0.10 m   (the other verification distances are ratios of the
//                                                      inlier threshold)
//
// Every count or ratio (keypoints, RANSAC iterations, trust counts, the keypoint voxels' minimum points) does
// not depend on R.
#include <spherenet/types.hpp>

#include <string>
#include <vector>

namespace spherenet {

struct RegistrarConfig;

/// The radius every distance default of RegistrarConfig is set for.
constexpr float kReferenceRadius = 0.30f;

/// Sets config.radius = radius (> 0) and every distance in the table above to its ratio of it.
void apply_radius(RegistrarConfig& config, float radius);

/// Street scale starts where the outdoor model's R (2.0 m) is nearer than the indoor one's (0.30 m) in log
/// scale: sqrt(0.30 x 2.0) m.
constexpr float kStreetRadius = 0.7746f;
/// Cloud-level verification (VerifyConfig::top_k) at street scale: a LiDAR scan's beam rings on the road are
/// the same in every scan's frame and streets repeat along their axis, so a pose near "no motion" can hold as
/// many correspondence inliers as the true one; re-ranking the best 10 by surface overlap raised the synthetic
/// street validation sequences (seed 301, 37 pairs) from 29 to 34 registered (SCNN outdoor model) and from 31
/// to 34 (FPFH); docs/results/scale.md. Indoors it costs ~0.5 s a pair for mixed results
/// (docs/results/estimator_ablation.md), so it stays off there.
constexpr int kStreetVerifyTopK = 10;

/// apply_radius(), then the defaults of the radius' domain: at street scale (radius >= kStreetRadius)
/// verify.top_k = kStreetVerifyTopK and the estimator is PCL RANSAC, not the default MAC over the top-3
/// candidates: on the street validation sequences (seed 301, 37 pairs, 5000 keypoints, R = 2.0 m, verification
/// of the best 10) RANSAC registered 34 (SCNN outdoor model) / 34 (FPFH) pairs, MAC 31 / 34 (docs/results/scale.md).
/// What the apps call; an explicit flag still wins.
void apply_scale(RegistrarConfig& config, float radius);

/// Named scales for people who know their data: object (tabletop objects, R = 0.05 m nominal), indoor (rooms,
/// 3DMatch, R = 0.30 m), outdoor (street LiDAR, KITTI, R = 2.0 m, the paper's KITTI radius). Objects span a
/// decade of sizes (a 0.25 m bunny wants ~0.03 m, a milk carton in a scene 0.08 m), so the object preset
/// takes the auto estimate kept inside kObjectRadiusRange (preset_scale); preset_radius(Object) is its
/// nominal value.
enum class ScalePreset { Object, Indoor, Outdoor };
ScalePreset parse_scale_preset(const std::string& name);  ///< "object" | "indoor" | "outdoor"; InputError otherwise
std::string to_string(ScalePreset preset);
float preset_radius(ScalePreset preset);
/// R range of --preset object (m).
constexpr float kObjectRadiusMin = 0.02f, kObjectRadiusMax = 0.10f;

/// Size of a cloud that outliers and stray far points do not move: the diagonal of the box spanned by the
/// 5th to 95th percentile of each coordinate (m). 0 for fewer than 2 points.
double robust_extent(const Points& cloud);
double robust_extent(const PointsD& cloud);

/// The radius chosen from the data, and why.
struct ScaleChoice {
  float radius = kReferenceRadius;  ///< the R to use
  float estimate = 0.f;             ///< the data's R before snapping to the model's
  double extent = 0.0;              ///< robust_extent of the cloud that set the scale (the smaller one)
  bool snapped = false;             ///< estimate within 2x of model_radius: the model's own R is used
  std::string reason;               ///< one line for people: "smaller cloud's extent 3.6 m -> ..."
};

/// Auto scale: R grows sub-linearly with the size S (m) of the smaller cloud, R = 0.104 * S^0.8 (a 0.2 m
/// object -> 0.029 m, a 3.8 m room view -> 0.30 m, a 42 m LiDAR scan -> 2.0 m; constants from synthetic
/// data, see scale.cpp). The smaller cloud sets the scale, so an object model against a scene is described
/// at the object's scale. An estimate within a factor 2 of `model_radius` (the radius the network was
/// trained at) snaps to it: a trained scale is used unless the data is clearly of another one.
ScaleChoice choose_radius(const Points& source, const Points& target, float model_radius);
ScaleChoice choose_radius(const PointsD& source, const PointsD& target, float model_radius);
/// Which of several models suits a radius: the index of the trained radius nearest to `radius` in log
/// scale (ties: the first); -1 for an empty list. Used to pick a bundled model (indoor 0.30 m, outdoor
/// 2.0 m) for the run's scale before snapping to it.
int nearest_model_radius(float radius, const std::vector<float>& model_radii);

/// The radius of a preset for these clouds: indoor / outdoor their fixed R; object the auto estimate
/// (choose_radius with no snapping) clamped to kObjectRadiusMin..Max, preset_radius(Object) for clouds
/// with no extent. reason names the preset.
ScaleChoice preset_scale(ScalePreset preset, const PointsD& source, const PointsD& target);

/// The same rule on robust_extent() values (m) already known.
ScaleChoice choose_radius_from_extents(double source_extent, double target_extent, float model_radius);

}  // namespace spherenet
