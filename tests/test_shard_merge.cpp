// SPDX-License-Identifier: BSD-3-Clause
// Training-shard export in parts (job arrays) and merge_patch_parts: parts written with ShardWriter +
// write_shard_index re-pack into exactly the files one writer over all pairs writes, also with values that
// float16 rounds, flushes to subnormals or overflows, with pairs of 0 samples, and when the merge closes every
// part's files after each read (many parts).
#include <spherenet/training/shard_export.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <filesystem>
#include <random>

using namespace spherenet;
namespace fs = std::filesystem;

namespace {

const std::vector<std::size_t> kGrid = {1, 2, 2, 3};  // 12 cells
const std::string kHead = "{\n  \"format\": 1,\n  \"dataset\": \"synthetic\",\n";

PatchPairs pair_samples(int id) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(id) + 1);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  PatchPairs p;
  p.count = id % 4 == 3 ? 0 : 1 + id % 3;  // 1..3 samples, some pairs none (too little overlap)
  p.grid_size = 12;
  for (int i = 0; i < p.count * 12; ++i) {
    const float scale = i % 5 == 0 ? 1e-6f : (i % 7 == 0 ? 1e5f : 30.f);  // subnormal / overflow in float16
    p.anchors.push_back(scale * u(rng));
    p.positives.push_back(scale * u(rng));
  }
  for (int i = 0; i < p.count; ++i) p.anchor_points.emplace_back(u(rng), u(rng), u(rng));
  return p;
}

// One writer over pairs 0..n-1 with id % part.count == part.index (all when not a part).
void export_pairs(const fs::path& out, int n, const ExportPart& part) {
  const fs::path dir = export_root(out.string(), part);
  fs::create_directories(dir);
  ShardWriter w(dir.string(), 5, kGrid);
  ExportTotals t;
  for (int id = 0; id < n; ++id) {
    if (!part.contains(static_cast<std::size_t>(id))) continue;
    const PatchPairs p = pair_samples(id);
    w.add(p, id);
    t.samples += static_cast<std::size_t>(p.count);
    ++t.pairs_used;
  }
  w.flush();
  write_shard_index((dir / "index.json").string(), kHead, part, 5, t, w.shards());
}

}  // namespace

TEST(ShardMerge, PartsMergeIntoTheFilesOfOneExport) {
  const fs::path root = test::temp_dir("shard_merge", "parts");
  const int pairs = 23;
  export_pairs(root / "whole", pairs, ExportPart{});
  for (std::size_t max_open : {std::size_t{128}, std::size_t{1}}) {
    const fs::path merged = root / ("merged" + std::to_string(max_open));
    for (int k = 0; k < 4; ++k) export_pairs(merged, pairs, ExportPart{k, 4});
    const PatchMergeSummary s = merge_patch_parts(merged.string(), max_open);
    EXPECT_EQ(s.parts, 4);
    EXPECT_EQ(s.totals.pairs_used, static_cast<std::size_t>(pairs));
    EXPECT_GE(s.shards, 5u);
    EXPECT_GE(test::expect_identical_trees(root / "whole", merged), 4 * 5 + 1);
    EXPECT_EQ(test::expect_identical_trees(merged, root / "whole"),
              test::expect_identical_trees(root / "whole", merged));
    EXPECT_FALSE(fs::exists(merged / "part-0-of-4"));
  }
  fs::remove_all(root);
}

TEST(ShardMerge, IncompleteOrMixedPartsAreRefusedBeforeWriting) {
  const fs::path root = test::temp_dir("shard_merge", "refused");
  const fs::path out = root / "out";
  export_pairs(out, 9, ExportPart{0, 3});
  export_pairs(out, 9, ExportPart{2, 3});
  EXPECT_THROW(merge_patch_parts(out.string()), InputError);  // part 1 missing
  export_pairs(out, 9, ExportPart{1, 2});
  EXPECT_THROW(merge_patch_parts(out.string()), InputError);  // parts of 3 and of 2
  fs::remove_all(out / "part-1-of-2");
  fs::create_directories(out / "part-1-of-3");
  EXPECT_THROW(merge_patch_parts(out.string()), InputError);  // part 1 has no index.json (unfinished)
  EXPECT_FALSE(fs::exists(out / "index.json"));
  EXPECT_FALSE(fs::exists(out / "shard_00000_anchor.npy"));
  EXPECT_THROW(merge_patch_parts((root / "nowhere").string()), InputError);
  fs::remove_all(root);
}
