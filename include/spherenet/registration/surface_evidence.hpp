// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// What the two surfaces say about a pose, apart from the matches that proposed it: a right pose lays the
// source's surface onto the target's (close, not merely near) and nothing into space either sensor saw
// through; a wrong one crosses the other surface, or stacks walls into the other room's open space. The
// verdict's evidence (trust.hpp) and so the confidence model take these as features.
#include <spherenet/types.hpp>

namespace spherenet {

/// Distances are in trust distances (TrustRule::inlier_distance, R / 6).
struct SurfaceEvidence {
  /// share of the source samples the pose lays within one trust distance of the target surface; -1: no
  /// surfaces to compare
  double on = -1.0;
  /// of the source samples within 3 trust distances of the target surface, the share within one: surfaces
  /// that agree are close where they are near; crossing surfaces are near over a band (-1: none near)
  double tight = -1.0;
  /// how firmly the surfaces where they agree hold the pose: the smallest eigenvalue of the point-to-plane
  /// information of the on-surface samples (normals n, lever arms r over R = 6 trust distances: the mean of
  /// [n, r x n][n, r x n]^T). Near 0 when the pose can slide or turn along them (one wall, a floor, a
  /// corridor), whatever the number of matches; -1: not scored
  double constraint = -1.0;
  /// how far the agreement reaches: the smallest principal standard deviation (in trust distances) of the
  /// source samples on the target surface. Matches at low overlap cluster where the descriptors are
  /// distinctive; the surfaces agree over the whole overlap, or over one wall or one object only (-1: not
  /// scored)
  double spread = -1.0;
  /// the pose's violating share of free space on the surfaces, both ways (free_space_share in
  /// pose_verifier.hpp); -1: not scored (no surfaces, or a viewpoint that cannot be the sensor)
  double free_space = -1.0;
};

/// The surface the evidence is scored on: the cloud voxelised at the trust distance.
Points evidence_surface(const Points& cloud, float trust_distance);

/// The evidence for T_target_source over the two evidence surfaces (empty: not scored), each cloud's sensor
/// at its viewpoint.
SurfaceEvidence surface_evidence(const Points& source_surface, const Eigen::Vector3f& source_viewpoint,
                                 const Points& target_surface, const Eigen::Vector3f& target_viewpoint,
                                 const Eigen::Matrix4d& T_target_source, float trust_distance);

}  // namespace spherenet
