#pragma once
// Reading and writing point clouds. Formats are chosen by extension:
//   .pcd (ascii, binary, binary_compressed) and .ply (ascii, binary) through PCL,
//   .xyz / .txt (whitespace separated x y z [extra columns ignored]),
//   .bin (KITTI velodyne: float32 x, y, z, intensity).
// Every failure is an InputError that names the file and the reason.
#include <spherenet/types.hpp>

#include <cstddef>
#include <string>

namespace spherenet {

struct LoadedCloud {
  Points points;                  ///< finite points only, in file order
  std::size_t dropped_nonfinite = 0;  ///< NaN / Inf points removed while loading
};

/// Loads a cloud; throws InputError if the file is missing, empty, truncated, malformed, has an unknown
/// extension, or holds fewer than `min_points` finite points.
LoadedCloud load_cloud(const std::string& path, std::size_t min_points = 1);

/// Writes a binary little-endian PLY with float x, y, z. Throws InputError if the file cannot be written.
void save_ply(const std::string& path, const Points& points);

/// Reads a 4x4 matrix (16 whitespace separated numbers, row-major; a gt.log style header line with fewer
/// than 16 numbers before them is not allowed). Throws InputError on anything else.
Eigen::Matrix4d load_matrix4(const std::string& path);

}  // namespace spherenet
