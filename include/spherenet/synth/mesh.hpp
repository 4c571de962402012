// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Triangle meshes for the synthetic scan generator: the real meshes in ../shared/data (OFF / COFF, and
// PLY ascii + binary through the library's read_mesh) and normalisation to a unit size.
#include <Eigen/Core>
#include <Eigen/StdVector>

#include <string>
#include <vector>

namespace spherenet::synth {

struct TriangleMesh {
  std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>> vertices;
  std::vector<Eigen::Vector3i> faces;  ///< triangles (polygons are fanned), indices into vertices
  std::string name;                    ///< file stem, for the manifest
};

/// Reads .off / .ply (by extension). Polygons with more than 3 vertices are fanned into triangles; degenerate
/// and out-of-range faces are an error. Throws InputError naming the file if it is missing, malformed or has no faces.
TriangleMesh load_mesh(const std::string& path);

/// Moves the mesh so that its bounding box is centred on the origin and scales it so that the largest bounding
/// box side is 1. Placement then scales it to object size.
void normalize_mesh(TriangleMesh& mesh);

/// Meshes usable as objects in `data_dir` (a ../shared/data folder): libcgal-demo/meshes/*.off (those with faces)
/// and stanford_bunny/reconstruction/bun_zipper.ply. Missing folders are skipped; returns sorted paths.
std::vector<std::string> find_object_meshes(const std::string& data_dir);

}  // namespace spherenet::synth
