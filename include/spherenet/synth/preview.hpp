// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Top-down picture of a scene's fragments in world coordinates, one colour per fragment, for eyeballing a
// generated scene (layout, coverage, overlap of consecutive fragments).
#include <spherenet/synth/overlap.hpp>

#include <string>
#include <vector>

namespace spherenet::synth {

struct PreviewConfig {
  int max_side = 1200;      ///< pixels of the longer image side
  double max_height = 1e9;  ///< m (world z); points above are skipped, e.g. ceiling - 0.15 to see the floor plan
  void validate() const;    ///< throws InputError
};

/// Writes a PNG (util/png.hpp): fragment i's points are drawn with colour i (highest point per pixel wins),
/// fragment origins (first camera positions) as black squares. Throws InputError if nothing can be drawn.
void write_preview(const std::string& path, const std::vector<Points>& fragments, const Poses& T_world_fragment,
                   const PreviewConfig& config);

}  // namespace spherenet::synth
