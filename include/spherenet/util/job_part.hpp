// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Part k of N of a job array (e.g. a Slurm array): the one rule spherenet_synth and spherenet_patches split
// their items by, and the folder a part writes to.
#include <cstddef>
#include <string>

namespace spherenet {

/// Which part of a job array a run makes; count 0 (the default) = everything, no part folder.
struct JobPart {
  int index = 0;
  int count = 0;
  bool active() const { return count > 0; }
  /// Whether item `i` (global index) belongs to this part (always, when not active).
  bool contains(std::size_t i) const {
    return !active() || i % static_cast<std::size_t>(count) == static_cast<std::size_t>(index);
  }
  /// Throws InputError ("<who>: part count must be ...") for a count or index out of range.
  void validate(const std::string& who) const;
};

/// `out_dir` itself, or <out_dir>/part-<k>-of-<N> for a part; validates the part first (errors name `who`).
std::string part_folder(const std::string& out_dir, const JobPart& part, const std::string& who);

}  // namespace spherenet
