#include <spherenet/io/cloud_io.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

using namespace spherenet;
namespace fs = std::filesystem;

namespace {

class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("spherenet_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(path(name)) << text; }

  static pcl::PointCloud<pcl::PointXYZ> sample_cloud() {
    pcl::PointCloud<pcl::PointXYZ> c;
    for (int i = 0; i < 100; ++i) c.push_back(pcl::PointXYZ(0.01f * i, -0.02f * i, 1.f + 0.001f * i));
    c.push_back(pcl::PointXYZ(std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f));  // dropped
    return c;
  }

  fs::path dir_;
};

// The message must name the file and the reason.
void expect_input_error(const std::string& file, const std::string& reason_part) {
  try {
    load_cloud(file);
    FAIL() << "no error for " << file;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file), std::string::npos) << msg;
    EXPECT_NE(msg.find(reason_part), std::string::npos) << msg;
  }
}

}  // namespace

TEST_F(IoTest, PcdInAllThreeEncodingsDropsNonFinitePoints) {
  const auto c = sample_cloud();
  pcl::io::savePCDFileASCII(path("a.pcd"), c);
  pcl::io::savePCDFileBinary(path("b.pcd"), c);
  pcl::io::savePCDFileBinaryCompressed(path("c.pcd"), c);
  for (const char* name : {"a.pcd", "b.pcd", "c.pcd"}) {
    const LoadedCloud l = load_cloud(path(name));
    ASSERT_EQ(l.points.size(), 100u) << name;
    EXPECT_EQ(l.dropped_nonfinite, 1u) << name;
    EXPECT_NEAR(l.points[42].x(), 0.42f, 1e-6) << name;
    EXPECT_NEAR(l.points[42].z(), 1.042f, 1e-6) << name;
  }
}

TEST_F(IoTest, PlyAsciiAndBinaryRoundTrip) {
  const auto c = sample_cloud();
  pcl::io::savePLYFileASCII(path("a.ply"), c);
  pcl::io::savePLYFileBinary(path("b.ply"), c);
  for (const char* name : {"a.ply", "b.ply"}) {
    const LoadedCloud l = load_cloud(path(name));
    ASSERT_EQ(l.points.size(), 100u) << name;
    EXPECT_NEAR(l.points[7].y(), -0.14f, 1e-5) << name;
  }
  Points pts = {Point(1, 2, 3), Point(4, 5, 6)};
  save_ply(path("ours.ply"), pts);
  const LoadedCloud back = load_cloud(path("ours.ply"));
  ASSERT_EQ(back.points.size(), 2u);
  EXPECT_EQ(back.points[1], Point(4, 5, 6));
}

TEST_F(IoTest, RealFragmentLoads) {
  const std::string f = test::mini_fragment(5);
  if (!test::exists(f)) GTEST_SKIP() << "3dmatch-mini not found at " << f;
  const LoadedCloud l = load_cloud(f);
  EXPECT_GT(l.points.size(), 10000u);
  EXPECT_EQ(l.dropped_nonfinite, 0u);
}

TEST_F(IoTest, XyzTextAndKittiBin) {
  write("p.xyz", "# comment\n0 0 0\n1 2 3 0.5\n\n4 5 6\nnan 1 1\n");
  const LoadedCloud l = load_cloud(path("p.xyz"));
  ASSERT_EQ(l.points.size(), 3u);
  EXPECT_EQ(l.dropped_nonfinite, 1u);
  EXPECT_EQ(l.points[2], Point(4, 5, 6));
  write("bad.xyz", "0 0 0\n1 two 3\n");
  expect_input_error(path("bad.xyz"), "line 2");

  const float scan[8] = {1.f, 2.f, 3.f, 0.5f, -1.f, -2.f, -3.f, 0.1f};
  std::ofstream(path("s.bin"), std::ios::binary).write(reinterpret_cast<const char*>(scan), sizeof(scan));
  const LoadedCloud k = load_cloud(path("s.bin"));
  ASSERT_EQ(k.points.size(), 2u);
  EXPECT_EQ(k.points[1], Point(-1, -2, -3));
  std::ofstream(path("t.bin"), std::ios::binary).write(reinterpret_cast<const char*>(scan), 20);
  expect_input_error(path("t.bin"), "truncated");
}

TEST_F(IoTest, ErrorsNameTheFileAndTheReason) {
  expect_input_error(path("missing.ply"), "no such file");
  write("empty.pcd", "");
  expect_input_error(path("empty.pcd"), "empty file");
  write("cloud.obj", "v 0 0 0\n");
  expect_input_error(path("cloud.obj"), "unknown extension");
  write("garbage.ply", "this is not a ply file\n1 2 3\n");
  expect_input_error(path("garbage.ply"), "malformed");
  write("garbage.pcd", "VERSION .7\nFIELDS x y z\nSIZE 4 4\n");
  expect_input_error(path("garbage.pcd"), "malformed");
  // A binary PLY whose header promises more vertices than the body holds.
  {
    std::ofstream os(path("trunc.ply"), std::ios::binary);
    os << "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nproperty float y\n"
          "property float z\nend_header\n";
    const float xyz[6] = {1, 2, 3, 4, 5, 6};
    os.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
  }
  EXPECT_THROW(load_cloud(path("trunc.ply")), InputError);
  // A PLY without coordinates.
  write("nox.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float intensity\nend_header\n1\n2\n");
  expect_input_error(path("nox.ply"), "'x'");
  // Too few points for the pipeline.
  write("few.xyz", "0 0 0\n1 1 1\n");
  try {
    load_cloud(path("few.xyz"), 10);
    FAIL() << "two points accepted with min_points = 10";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("need at least 10"), std::string::npos) << e.what();
  }
  // An all-NaN cloud is empty after filtering.
  write("nan.xyz", "nan nan nan\ninf 0 0\n");
  expect_input_error(path("nan.xyz"), "2 non-finite dropped");
}

TEST_F(IoTest, Matrix4Files) {
  write("T.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  const Eigen::Matrix4d T = load_matrix4(path("T.txt"));
  EXPECT_DOUBLE_EQ(T(0, 3), 0.5);
  write("T12.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n");
  EXPECT_THROW(load_matrix4(path("T12.txt")), InputError);
  write("Tbad.txt", "1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n");
  EXPECT_THROW(load_matrix4(path("Tbad.txt")), InputError);
  EXPECT_THROW(load_matrix4(path("none.txt")), InputError);
}
