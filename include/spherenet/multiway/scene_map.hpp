// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Pictures of a registered scene: the merged map as a coloured PLY and a top-down PNG of the map with its
// pose graph.
#include <spherenet/multiway/scene_registrar.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace spherenet {

/// The map's points (scans of component 0 in the map frame), voxel-downsampled per scan, with one colour per scan.
struct SceneMap {
  PointsD points;
  std::vector<std::array<std::uint8_t, 3>> colours;
  PointsD scan_centres;  ///< per scan, its points' centroid in the map frame (unregistered scans: their own)
};

/// A colour per scan index, far apart for neighbours (golden-ratio hues).
std::array<std::uint8_t, 3> scan_colour(int scan);

/// `scans[s]` holds scan s's points in its own frame; `voxel` (m) thins each scan before merging.
SceneMap build_scene_map(const SceneResult& result, const std::vector<ScanInput>& scans, double voxel);

/// Binary little-endian PLY with double x, y, z and uchar red, green, blue.
void write_map_ply(const std::string& path, const SceneMap& map);

/// Top-down picture (the two axes of widest extent) of the map: points in their scan's colour; kept edges of
/// the map as black lines between scan centres, dropped (inconsistent) ones red.
void write_map_png(const std::string& path, const SceneResult& result, const SceneMap& map, int width = 1000);

}  // namespace spherenet
