// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Training shards as spherenet_patches writes them, and their export in parts by a job array.
//
//   <out>/shard_NNNNN_anchor.npy, _positive.npy   float16 [N, C, N_r, N_theta, N_phi]
//   <out>/shard_NNNNN_points.npy                   float32 [N, 3] anchor positions (target frame)
//   <out>/shard_NNNNN_pair.npy                     int32   [N] pair id (samples of a pair are contiguous)
//   <out>/index.json                               parameters, totals, the shard list
//
// Part k of N (ExportPart) exports the gt pairs with global index i, i % N == k, each from the seed and i
// exactly as a whole run does, as an ordinary shard folder <out>/part-<k>-of-<N>/ (its index.json also
// names the part and the shard size). merge_patch_parts(<out>) re-packs the pairs of all parts in global
// order into shards of the same size: byte-identical to one run without parts.
#include <spherenet/training/patch_pairs.hpp>
#include <spherenet/util/job_part.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace spherenet {

/// Collects patch pairs and writes a shard whenever `shard_size` samples are pending (a pair is never split:
/// the shard that the pair fills closes after it, so it may hold a few more).
class ShardWriter {
 public:
  /// grid_shape: C, N_r, N_theta, N_phi of one grid.
  ShardWriter(std::string dir, std::size_t shard_size, std::vector<std::size_t> grid_shape);
  void add(const PatchPairs& pairs, int pair_id);
  void flush();  ///< writes the pending samples as the next shard (nothing if none)
  /// (name, sample count) of the shards written so far.
  const std::vector<std::pair<std::string, std::size_t>>& shards() const { return shards_; }

 private:
  std::string dir_;
  std::size_t shard_size_;
  std::vector<std::size_t> grid_shape_;
  std::vector<float> anchors_, positives_, points_;
  std::vector<std::int32_t> pair_ids_;
  std::vector<std::pair<std::string, std::size_t>> shards_;
};

/// Which part of a job array an export makes (util/job_part.hpp).
using ExportPart = JobPart;

/// `out_dir` itself, or <out_dir>/part-<k>-of-<N> for a part.
std::string export_root(const std::string& out_dir, const ExportPart& part);

struct ExportTotals {
  std::size_t pairs_used = 0, pairs_skipped = 0, samples = 0;
};

/// Writes index.json: `head` (the opening brace and the parameter lines, each ending in ",\n"), for a part
/// the line naming it and the shard size, then the totals and the shard list.
void write_shard_index(const std::string& path, const std::string& head, const ExportPart& part, std::size_t shard_size,
                       const ExportTotals& totals, const std::vector<std::pair<std::string, std::size_t>>& shards);

struct PatchMergeSummary {
  int parts = 0;
  ExportTotals totals;
  std::size_t shards = 0;
};

/// Re-packs <out_dir>/part-<k>-of-<N> (all N present, same parameters) into shards in <out_dir> and removes
/// the parts. Everything is checked before the first shard is written. With more than `max_open_parts`
/// parts, each part's files are closed after every read (3 files per part stay open otherwise).
PatchMergeSummary merge_patch_parts(const std::string& out_dir, std::size_t max_open_parts = 128);

}  // namespace spherenet
