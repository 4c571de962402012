// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Reading and writing point clouds. Formats are chosen by extension:
//   .pcd (ascii, binary, binary_compressed) and .ply (ascii, binary little/big endian): our own readers
//   (validated headers, counts checked against the file size before allocating), x/y/z of any numeric
//   type (float, double, integers),
//   .xyz / .txt / .csv (x y z [extra columns ignored], separated by whitespace or by ',' / ';'; '#' and '//' lines
//   are comments, a first line of column names is skipped with a warning),
//   .las (ASPRS LAS 1.0-1.4, any point format: the scaled int32 X, Y, Z; .laz is refused with the reason),
//   .bin (KITTI velodyne: float32 x, y, z, intensity).
// Coordinates are read in double. A cloud far from the origin (georeferenced, e.g. UTM) is returned
// relative to `offset` so that float32 keeps millimetres; the original point is offset + point.
// Every failure is an InputError that names the file and the reason.
#include <spherenet/types.hpp>

#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace spherenet {

/// A cloud exactly as the file gives it, in double.
struct RawCloud {
  PointsD points;                     ///< valid points only, in file order
  std::size_t dropped_nonfinite = 0;  ///< NaN / Inf (or beyond 1e9 m) points removed while loading
  std::vector<std::string> warnings;  ///< oddities that did not stop the load (e.g. bytes after the points)
};

/// Reads a cloud in double; the same checks and errors as load_cloud().
RawCloud read_cloud(const std::string& path, std::size_t min_points = 1);

/// A cloud handed over in memory (e.g. a numpy array) under the readers' rule: NaN / Inf (or beyond 1e9 m)
/// points dropped and counted, in order; InputError "<name>: N finite points (M non-finite dropped), need at
/// least K" when fewer than `min_points` remain.
RawCloud checked_cloud(PointsD points, const std::string& name, std::size_t min_points = 1);

/// A triangle mesh exactly as the file gives it, in double.
struct RawMesh {
  PointsD vertices;                           ///< every vertex in file order (non-finite ones too: faces index them)
  std::vector<std::array<int, 3>> triangles;  ///< indices into vertices; polygons fanned into (0 k k+1)
};

/// Reads a .ply mesh (ascii, binary little / big endian): the vertex element's x, y, z and the face
/// element's "vertex_indices" (or "vertex_index") lists, with the checks of read_cloud (counts against
/// the file size before allocating). A face with fewer than 3 vertices, or an index that is negative,
/// fractional or beyond the vertices, is an InputError naming the file.
RawMesh read_mesh(const std::string& path);

/// float32 points relative to `offset` (original = offset + point).
Points to_float(const PointsD& points, const Eigen::Vector3d& offset);

struct LoadedCloud {
  Points points;                                     ///< finite points only, in file order, relative to `offset`
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< zero unless a coordinate exceeds 1 km: then the
                                                     ///< bounding-box centre in whole metres
  std::size_t dropped_nonfinite = 0;                 ///< NaN / Inf (or beyond 1e9 m) points removed while loading
  std::vector<std::string> warnings;  ///< oddities that did not stop the load (e.g. bytes after the points)
};

/// Loads a cloud as float32 (read_cloud, then relative to an offset when it is far from the origin);
/// throws InputError if the file is missing, empty, truncated, malformed, has an unknown extension, or
/// holds fewer than `min_points` finite points.
LoadedCloud load_cloud(const std::string& path, std::size_t min_points = 1);

/// Writes a binary little-endian PLY of offset + points: float x, y, z when the offset is zero, double
/// otherwise (so georeferenced coordinates survive). Throws InputError if the file cannot be written.
void save_ply(const std::string& path, const Points& points, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero());

/// Why T is not a rigid transform (rotation block orthonormal within 1e-3 with det > 0, last row
/// 0 0 0 1, finite), or an empty string if it is one. A transposed matrix fails the last-row test.
std::string rigid_transform_problem(const Eigen::Matrix4d& T);

/// Reads a 4x4 rigid transform (16 whitespace separated numbers, row-major; a gt.log style header line with fewer
/// than 16 numbers before them is not allowed). Throws InputError on anything else, including a matrix
/// that is not rigid (rigid_transform_problem).
Eigen::Matrix4d load_matrix4(const std::string& path);

}  // namespace spherenet
