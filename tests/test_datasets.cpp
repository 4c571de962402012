// SPDX-License-Identifier: BSD-3-Clause
// Dataset readers: official 3DMatch layout (real 3dmatch-mini + a synthetic tree with a missing
// fragment), keypts.bin, ETH, KITTI odometry pair selection.
#include <spherenet/eval/datasets.hpp>
#include <spherenet/io/cloud_io.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <unistd.h>

using namespace spherenet;
using namespace spherenet::eval;
namespace fs = std::filesystem;

namespace {
fs::path temp_dir(const std::string& name) { return test::temp_dir("datasets", name); }
void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}
const char* kIdentity = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
}  // namespace

TEST(Datasets, ReadsThreeDMatchMini) {
  if (!test::exists(test::mini_dir())) SPHERENET_MISSING_DATA("3dmatch-mini not found at " << test::mini_dir());
  const Dataset ds = load_3dmatch(test::mini_dir(), "3DMatch");
  ASSERT_EQ(ds.pairs.size(), 14u);
  EXPECT_EQ(std::count_if(ds.pairs.begin(), ds.pairs.end(), [](const GtPair& p) { return !p.consecutive(); }), 10);
  EXPECT_TRUE(ds.missing_pairs().empty());
  const GtPair& p0 = ds.pairs[0];  // "0 1 60", first row 9.96926560e-01 6.68735757e-02 ...
  EXPECT_EQ(p0.target, 0);
  EXPECT_EQ(p0.source, 1);
  EXPECT_EQ(p0.num_fragments, 60);
  EXPECT_NEAR(p0.T_gt(0, 0), 0.99692656, 1e-8);
  EXPECT_NEAR(p0.T_gt(0, 3), -0.115576939, 1e-9);
  ASSERT_TRUE(p0.has_info);
  EXPECT_DOUBLE_EQ(p0.info(0, 0), 5000.0);
  EXPECT_NEAR(p0.info(0, 4), 10843.6729, 1e-3);
  for (const auto& p : ds.pairs) EXPECT_TRUE(p.has_info);

  const Dataset lo = load_3dmatch(test::mini_dir(), "3DLoMatch");
  EXPECT_EQ(lo.pairs.size(), 7u);
  EXPECT_THROW(load_3dmatch(test::mini_dir(), "KITTI"), InputError);
  EXPECT_THROW(load_3dmatch("/nonexistent", "3DMatch"), InputError);
}

TEST(Datasets, GtLogMapsSourceJIntoTargetI) {
  // Numerical check of the convention on real data: T_gt * cloud_bin_1 lands on cloud_bin_0.
  if (!test::exists(test::mini_fragment(0))) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  const Dataset ds = load_3dmatch(test::mini_dir(), "3DMatch");
  const GtPair& p = ds.pairs[0];
  const Points target = load_cloud(ds.fragments[ds.fragment_index(p.scene, p.target)].path).points;
  const Points source = load_cloud(ds.fragments[ds.fragment_index(p.scene, p.source)].path).points;
  auto median_nn = [&](const Eigen::Matrix4d& T) {
    std::vector<float> d;
    const Eigen::Matrix4f Tf = T.cast<float>();
    for (std::size_t k = 0; k < source.size(); k += source.size() / 150) {
      const Point q = Tf.topLeftCorner<3, 3>() * source[k] + Tf.topRightCorner<3, 1>();
      float best = 1e30f;
      for (std::size_t m = 0; m < target.size(); m += 4) best = std::min(best, (target[m] - q).squaredNorm());
      d.push_back(std::sqrt(best));
    }
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  };
  EXPECT_LT(median_nn(p.T_gt), 0.03f);
  EXPECT_GT(median_nn(p.T_gt.inverse()), 0.05f);
}

TEST(Datasets, MissingFragmentsAreListedNotDropped) {
  const fs::path root = temp_dir("3dm");
  const std::string scene = "toy-scene";
  write(root / "gt_result/3DMatch" / scene / "gt.log",
        std::string("0 1 3\n") + kIdentity + "0 2 3\n" + kIdentity + "1 2 3\n" + kIdentity);
  std::string info_block = "10 0 0 0 0 0\n0 10 0 0 0 0\n0 0 10 0 0 0\n0 0 0 1 0 0\n0 0 0 0 1 0\n0 0 0 0 0 1\n";
  write(root / "gt_result/3DMatch" / scene / "gt.info", "0 1 3\n" + info_block + "0 2 3\n" + info_block);
  write(root / "gt_result/3DMatch" / scene / "gt_overlap.log", "0,1,0.8\n0,2,0.35\n1,2,0.4\n");
  fs::create_directories(root / "fragments" / scene);
  save_ply((root / "fragments" / scene / "cloud_bin_0.ply").string(), Points{{0, 0, 0}, {1, 0, 0}});
  save_ply((root / "fragments" / scene / "cloud_bin_1.ply").string(), Points{{0, 0, 0}, {1, 0, 0}});
  // cloud_bin_2 is missing.
  const Dataset ds = load_3dmatch(root.string(), "3DMatch");
  ASSERT_EQ(ds.pairs.size(), 3u);
  ASSERT_EQ(ds.fragments.size(), 3u);
  const auto missing = ds.missing_pairs();
  ASSERT_EQ(missing.size(), 2u);
  EXPECT_EQ(missing[0]->source, 2);
  EXPECT_EQ(missing[1]->source, 2);
  EXPECT_TRUE(std::any_of(ds.notes.begin(), ds.notes.end(),
                          [](const std::string& n) { return n.find("cloud_bin_2.ply") != std::string::npos; }));
  EXPECT_TRUE(ds.pairs[0].has_info);
  EXPECT_FALSE(ds.pairs[2].has_info);  // no gt.info block for 1 2
  EXPECT_DOUBLE_EQ(ds.pairs[1].overlap, 0.35);
  EXPECT_TRUE(ds.pairs[0].consecutive());
  EXPECT_FALSE(ds.pairs[1].consecutive());

  write(root / "gt_result/3DMatch" / scene / "gt.log", "0 1 3\n1 0 0 0\n0 1 0\n");
  EXPECT_THROW(load_3dmatch(root.string(), "3DMatch"), InputError);
  fs::remove_all(root);
}

TEST(Datasets, KeyptsBin) {
  const fs::path root = temp_dir("kp");
  const fs::path f = root / "cloud_bin_0.keypts.bin";
  {
    std::ofstream out(f, std::ios::binary);
    const float data[] = {2.f, 1.f, 2.f, 3.f, -4.f, 5.f, 6.5f};
    out.write(reinterpret_cast<const char*>(data), sizeof(data));
  }
  const Points kp = read_keypts_bin(f.string());
  ASSERT_EQ(kp.size(), 2u);
  EXPECT_FLOAT_EQ(kp[1].x(), -4.f);
  EXPECT_FLOAT_EQ(kp[1].z(), 6.5f);
  {
    std::ofstream out(f, std::ios::binary);
    const float data[] = {5.f, 1.f, 2.f};
    out.write(reinterpret_cast<const char*>(data), sizeof(data));
  }
  EXPECT_THROW(read_keypts_bin(f.string()), InputError);
  fs::remove_all(root);
}

TEST(Datasets, EthLayout) {
  const fs::path root = temp_dir("eth");
  write(root / "gazebo_summer/gt.log", std::string("0 1 2\n") + kIdentity);
  save_ply((root / "gazebo_summer/Hokuyo_0.ply").string(), Points{{0, 0, 0}});
  save_ply((root / "gazebo_summer/Hokuyo_1.ply").string(), Points{{0, 0, 0}});
  const Dataset ds = load_eth(root.string());
  ASSERT_EQ(ds.pairs.size(), 1u);
  EXPECT_EQ(ds.pairs[0].benchmark, "ETH");
  EXPECT_FALSE(ds.pairs[0].has_info);
  EXPECT_TRUE(ds.missing_pairs().empty());
  fs::remove_all(root);
}

TEST(Datasets, KittiPairsAtLeastTenMetresApart) {
  // 30 frames moving 1 m per frame along camera z; Tr = identity. From frame 0 the first frame farther than
  // 10 m is 11, so the pair is (0, 10); then (11, 21); from 22 on nothing is 10 m away.
  const fs::path root = temp_dir("kitti");
  std::string poses;
  for (int k = 0; k < 30; ++k) poses += "1 0 0 0 0 1 0 0 0 0 1 " + std::to_string(k) + "\n";
  write(root / "poses/08.txt", poses);
  write(root / "sequences/08/calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  const Dataset ds = load_kitti(root.string(), {8});
  ASSERT_EQ(ds.pairs.size(), 2u);
  EXPECT_EQ(ds.pairs[0].target, 0);
  EXPECT_EQ(ds.pairs[0].source, 10);
  EXPECT_EQ(ds.pairs[1].target, 11);
  EXPECT_EQ(ds.pairs[1].source, 21);
  EXPECT_NEAR(ds.pairs[0].T_gt(2, 3), 10.0, 1e-12);  // scan 10 seen from scan 0: 10 m ahead
  EXPECT_EQ(ds.fragments.size(), 4u);
  EXPECT_EQ(ds.missing_pairs().size(), 2u);  // no velodyne files written
  EXPECT_TRUE(ds.fragments[0].path.find("sequences/08/velodyne/000000.bin") != std::string::npos);
  EXPECT_THROW(load_kitti(root.string(), {9}), InputError);
  fs::remove_all(root);
}

TEST(Datasets, KittiSpanPairsEveryScanWithinTheDistanceRange) {
  // 12 frames 1 m apart along z. Span 2..3 m, stride 4: first scans 0, 4, 8; each with the later scans 2
  // or 3 m away: (0,2) (0,3) (4,6) (4,7) (8,10) (8,11).
  const fs::path root = temp_dir("kitti_span");
  std::string poses;
  for (int k = 0; k < 12; ++k) poses += "1 0 0 0 0 1 0 0 0 0 1 " + std::to_string(k) + "\n";
  for (const char* seq : {"03", "07"}) {
    write(root / "poses" / (std::string(seq) + ".txt"), poses);
    write(root / "sequences" / seq / "calib.txt", "Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  }
  write(root / "poses/notes.txt", "not a sequence\n");
  write(root / "poses/05.txt", poses);  // no sequences/05: not listed
  EXPECT_EQ(kitti_sequences_in(root.string()), (std::vector<int>{3, 7}));
  EXPECT_TRUE(kitti_sequences_in((root / "nothing").string()).empty());
  const Dataset ds = load_kitti_span(root.string(), {7}, 2.0, 3.0, 4);
  std::vector<std::pair<int, int>> got;
  for (const auto& p : ds.pairs) got.emplace_back(p.target, p.source);
  EXPECT_EQ(got, (std::vector<std::pair<int, int>>{{0, 2}, {0, 3}, {4, 6}, {4, 7}, {8, 10}, {8, 11}}));
  EXPECT_NEAR(ds.pairs[1].T_gt(2, 3), 3.0, 1e-12);  // scan 3 seen from scan 0
  EXPECT_EQ(ds.pairs[0].scene, "07");
  EXPECT_EQ(ds.fragments.size(), 9u);  // 0 2 3 4 6 7 8 10 11
  EXPECT_EQ(load_kitti_span(root.string(), {3, 7}, 0.0, 100.0, 1).pairs.size(), 2u * 66u);
  EXPECT_THROW(load_kitti_span(root.string(), {7}, 3.0, 2.0, 1), InputError);
  EXPECT_THROW(load_kitti_span(root.string(), {7}, 0.0, 1.0, 0), InputError);
  EXPECT_THROW(load_kitti_span(root.string(), {9}, 0.0, 1.0, 1), InputError);
  fs::remove_all(root);
}

TEST(Datasets, SeparateGtRootWithOverlap) {
  // Fragments from 3dmatch-mini, GT of the whole redkitchen scene from the shared GT folder: the pairs
  // whose fragments are not in mini are listed as missing, the 14 mini pairs are complete.
  const std::string gt = test::shared_dir() + "/data/3dmatch_benchmark_gt";
  if (!test::exists(test::mini_dir()) || !test::exists(gt))
    SPHERENET_MISSING_DATA("3dmatch-mini or shared GT not found");
  const Dataset ds = load_3dmatch(test::mini_dir(), "3DMatch", {"7-scenes-redkitchen"}, gt);
  ASSERT_EQ(ds.pairs.size(), 506u);
  EXPECT_EQ(ds.missing_pairs().size(), 506u - 14u);
  EXPECT_DOUBLE_EQ(ds.pairs[0].overlap, 0.8017);  // gt_overlap.log "0,1,0.8017"
  EXPECT_THROW(load_3dmatch(test::mini_dir(), "3DMatch", {"no-such-scene"}, gt), InputError);
}

TEST(Datasets, KeypointIndexFilesAndLookup) {
  const fs::path root = temp_dir("kpidx");
  write(root / "scene-a/cloud_bin_3_keypoints.txt", "2\n0\n");
  write(root / "cloud_bin_4Keypoints.txt", "1\n");
  write(root / "bad.txt", "0\n7\n");
  const Points cloud{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_EQ(find_keypoint_file(root.string(), "scene-a", 3), (root / "scene-a/cloud_bin_3_keypoints.txt").string());
  EXPECT_EQ(find_keypoint_file(root.string(), "scene-a", 4), (root / "cloud_bin_4Keypoints.txt").string());
  EXPECT_EQ(find_keypoint_file(root.string(), "scene-a", 5), "");
  const Points kp = read_keypoint_file((root / "scene-a/cloud_bin_3_keypoints.txt").string(), cloud);
  ASSERT_EQ(kp.size(), 2u);
  EXPECT_FLOAT_EQ(kp[0].x(), 2.f);
  EXPECT_FLOAT_EQ(kp[1].x(), 0.f);
  EXPECT_THROW(read_keypoint_file((root / "bad.txt").string(), cloud), InputError);  // index 7 of 3 points
  write(root / "junk.txt", "0\nabc\n");
  EXPECT_THROW(read_keypoint_file((root / "junk.txt").string(), cloud), InputError);
  fs::remove_all(root);
}

// An empty gt.log gave "0/0 pairs" with no word; a transposed matrix in it was accepted.
TEST(Datasets, EmptyGtLogIsNotedAndNonRigidMatricesAreRejected) {
  const fs::path root = temp_dir("gtcheck");
  const fs::path gt = root / "gt_result" / "3DMatch" / "scene";
  fs::create_directories(gt);
  fs::create_directories(root / "fragments" / "scene");
  std::ofstream(gt / "gt.log") << "";
  const Dataset empty = load_3dmatch(root.string(), "3DMatch");
  EXPECT_TRUE(empty.pairs.empty());
  bool noted = false;
  for (const auto& n : empty.notes) noted = noted || n.find("lists no pairs") != std::string::npos;
  EXPECT_TRUE(noted);
  std::ofstream(gt / "gt.log") << "0 2 3\n0 1 0 0\n-1 0 0 0\n0 0 1 0\n0.5 0 0 1\n";
  try {
    load_3dmatch(root.string(), "3DMatch");
    FAIL() << "a transposed gt.log matrix was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gt.log:5: pair 0 2"), std::string::npos) << e.what();
  }
  fs::remove_all(root);
}
