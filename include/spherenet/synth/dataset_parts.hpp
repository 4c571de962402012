// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Datasets made in parts by a job array (e.g. a Slurm array) and merged into the layout one run writes.
//
// Part k of N generates the items (indoor scenes / outdoor sequences) with global index i, i % N == k, each
// from the global seed and its global index exactly as an unsharded run does (nothing depends on k or N),
// and writes them in the ordinary layout under <out>/part-<k>-of-<N>/, with a manifest.json that lists only
// its items. merge_dataset_parts(<out>) moves the files of all N parts into <out> and writes the manifest of
// the whole dataset; the result is byte-identical to one unsharded run with the same flags.
#include <spherenet/util/job_part.hpp>

#include <string>

namespace spherenet::synth {

/// Which part of a job array a run makes (util/job_part.hpp).
using DatasetPart = JobPart;

/// Where a run writes: `out_dir` itself, or <out_dir>/part-<k>-of-<N> for a part.
std::string part_root(const std::string& out_dir, const DatasetPart& part);

struct MergeSummary {
  int parts = 0;          ///< N
  int items = 0;          ///< scenes or sequences in the merged manifest
  std::size_t files = 0;  ///< files moved into <out>
  std::string generator;  ///< "spherenet_synth indoor" / "spherenet_synth outdoor"
};

/// Merges <out_dir>/part-<k>-of-<N> for k = 0..N-1 (all must be present, finished and made with the same
/// parameters) into <out_dir> and removes the part folders. Checks everything before moving anything; a
/// file that would overwrite an existing one, a missing or unfinished part, or parts whose manifests
/// disagree are InputErrors.
MergeSummary merge_dataset_parts(const std::string& out_dir);

}  // namespace spherenet::synth
