// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/synth/fusion.hpp>
#include <spherenet/synth/raycast.hpp>
#include <spherenet/util/random.hpp>

#include "voxel_hash.hpp"

#include <algorithm>
#include <cmath>

namespace spherenet::synth {

void FusionConfig::validate() const {
  if (frames_per_fragment < 1 || frames_per_fragment > 100000) throw InputError("frames_per_fragment must be >= 1");
  if (frame_step < 1 || frame_step > frames_per_fragment)
    throw InputError("frame_step must be in [1, frames_per_fragment]");
  if (!(voxel >= 0.001 && voxel <= 0.5)) throw InputError("voxel size must be in [0.001, 0.5] m");
  if (min_observations < 1) throw InputError("min_observations must be >= 1");
}

namespace {
struct Accum {
  double x = 0, y = 0, z = 0, w = 0;
  int n = 0;
};
}  // namespace

struct VoxelFusion::Impl {
  VoxelMap<Accum> map{1 << 16};
};

VoxelFusion::VoxelFusion(double voxel) : impl_(new Impl), voxel_(voxel) {}
VoxelFusion::~VoxelFusion() { delete impl_; }
std::size_t VoxelFusion::voxels() const { return impl_->map.size(); }

void VoxelFusion::add(const Points& points, const std::vector<float>& weights) {
  const float inv = static_cast<float>(1.0 / voxel_);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    Accum& a = impl_->map[voxel_key(points[i], inv)];
    a.x += w * points[i].x();
    a.y += w * points[i].y();
    a.z += w * points[i].z();
    a.w += w;
    ++a.n;
  }
}

Points VoxelFusion::extract(int min_observations) const {
  std::vector<std::pair<std::uint64_t, Point>> items;
  items.reserve(impl_->map.size());
  impl_->map.for_each([&](std::uint64_t key, const Accum& a) {
    if (a.n >= min_observations && a.w > 0)
      items.emplace_back(
          key, Point(static_cast<float>(a.x / a.w), static_cast<float>(a.y / a.w), static_cast<float>(a.z / a.w)));
  });
  std::sort(items.begin(), items.end(), [](const auto& p, const auto& q) { return p.first < q.first; });
  Points out;
  out.reserve(items.size());
  for (const auto& it : items) out.push_back(it.second);
  return out;
}

Points fuse_fragment(const Geometry& scene,
                     const std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>& poses,
                     int first, const CameraIntrinsics& K, const DepthSensorConfig& sensor, const FusionConfig& fusion,
                     std::uint64_t seed) {
  fusion.validate();
  if (first < 0 || first >= static_cast<int>(poses.size())) throw InputError("fuse_fragment: first frame out of range");
  const int last = std::min(static_cast<int>(poses.size()), first + fusion.frames_per_fragment);
  const Eigen::Isometry3d T_frag_world = poses[first].inverse();
  VoxelFusion acc(fusion.voxel);
  std::vector<float> weights;
  for (int f = first; f < last; f += fusion.frame_step) {
    const DepthImage depth = render_depth(scene, poses[f], K, sensor, mix_seed(seed, static_cast<std::uint64_t>(f)));
    Points pts = depth_to_points(depth, K);
    weights.resize(pts.size());
    const Eigen::Isometry3f T = (T_frag_world * poses[f]).cast<float>();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const float z = pts[i].z();
      weights[i] = 1.f / (z * z * z * z);  // 1 / sigma_z^2 up to a constant, sigma_z ~ z^2
      pts[i] = T * pts[i];
    }
    acc.add(pts, weights);
  }
  return acc.extract(fusion.min_observations);
}

}  // namespace spherenet::synth
