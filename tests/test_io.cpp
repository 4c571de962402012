// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/util/png.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

// The reader half of stb, to check the PNG writer (src/util/png.cpp has the writer half).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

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

// A LAS file as LiDAR tools write it: public header of LAS 1.<minor> (227 / 375 bytes), no VLRs, point
// records of `record` bytes starting with X, Y, Z as int32 (coordinate = offset + int x scale).
std::string las_bytes(int minor, int format, int record, double scale, const Eigen::Vector3d& offset,
                      const std::vector<Eigen::Vector3d>& points, std::uint64_t declared, bool legacy_count = true) {
  const std::size_t header = minor == 4 ? 375 : 227;
  std::string b(header, '\0');
  const auto put = [&](std::size_t at, const auto& v) { std::memcpy(&b[at], &v, sizeof(v)); };
  b.replace(0, 4, "LASF");
  b[24] = 1;
  b[25] = static_cast<char>(minor);
  put(94, static_cast<std::uint16_t>(header));
  put(96, static_cast<std::uint32_t>(header));
  b[104] = static_cast<char>(format);
  put(105, static_cast<std::uint16_t>(record));
  put(107, static_cast<std::uint32_t>(legacy_count ? declared : 0));
  for (int k = 0; k < 3; ++k) put(131 + 8 * k, scale), put(155 + 8 * k, offset[k]);
  if (minor == 4) put(247, declared);
  for (const auto& p : points) {
    std::string rec(static_cast<std::size_t>(record), '\0');
    for (int k = 0; k < 3; ++k) {
      const auto q = static_cast<std::int32_t>(std::llround((p[k] - offset[k]) / scale));
      std::memcpy(&rec[4 * static_cast<std::size_t>(k)], &q, 4);
    }
    b += rec;
  }
  return b;
}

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
  if (!test::exists(f)) SPHERENET_MISSING_DATA("3dmatch-mini not found at " << f);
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
  // CSV-style exports: ',' or ';' between values (spaces around them allowed), a first line of column names,
  // '//' comments (CloudCompare's header); x, y or z with a space inside (decimal commas) is refused.
  write("c.txt", "//X,Y,Z,R,G,B\nx, y, z\n1.5,2,3,255,0,0\n4 ; 5 ; 6\n7\t8\t9\n");
  const LoadedCloud c = load_cloud(path("c.txt"));
  ASSERT_EQ(c.points.size(), 3u);
  EXPECT_EQ(c.points[0], Point(1.5f, 2, 3));
  EXPECT_EQ(c.points[1], Point(4, 5, 6));
  EXPECT_EQ(c.points[2], Point(7, 8, 9));
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("line 2: taken as a column header"), std::string::npos);
  write("label.csv", "1,2,3,Ground Points\n");  // columns after z may hold spaces
  EXPECT_EQ(load_cloud(path("label.csv")).points.at(0), Point(1, 2, 3));
  write("decimal_commas.xyz", "1,5 2,5 3,5\n");
  expect_input_error(path("decimal_commas.xyz"), "decimal commas");
  write("late_header.xyz", "0 0 0\nx y z\n");  // only the first line may be names
  expect_input_error(path("late_header.xyz"), "line 2: 'x' is not a number");
  write("short.csv", "1,2\n");  // .csv reads as text too
  expect_input_error(path("short.csv"), "expected x y z");

  const float scan[8] = {1.f, 2.f, 3.f, 0.5f, -1.f, -2.f, -3.f, 0.1f};
  std::ofstream(path("s.bin"), std::ios::binary).write(reinterpret_cast<const char*>(scan), sizeof(scan));
  const LoadedCloud k = load_cloud(path("s.bin"));
  ASSERT_EQ(k.points.size(), 2u);
  EXPECT_EQ(k.points[1], Point(-1, -2, -3));
  std::ofstream(path("t.bin"), std::ios::binary).write(reinterpret_cast<const char*>(scan), 20);
  expect_input_error(path("t.bin"), "truncated");
}

// Clouds handed over in memory (the Python module's arrays) follow the readers' rule and message.
TEST_F(IoTest, CheckedCloudDropsWhatTheReadersDrop) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const RawCloud c = checked_cloud({{1, 2, 3}, {nan, 0, 0}, {0, 0, 2e9}, {4, 5, 6}}, "source");
  ASSERT_EQ(c.points.size(), 2u);
  EXPECT_EQ(c.points[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(c.dropped_nonfinite, 2u);
  try {
    checked_cloud({{nan, nan, nan}}, "target", 1);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "target: 0 finite points (1 non-finite dropped), need at least 1");
  }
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

// ---------------------------------------------------------------- reliability regressions (issue 9)

namespace {

std::string error_of(const std::string& file) {
  try {
    load_cloud(file);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Headers that are no PCD header crashed PCL 1.13's reader (SIGSEGV on empty FIELDS): each is now an
// InputError naming the file.
TEST_F(IoTest, NonPcdHeadersAreInputErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"hello.pcd", "hello"},
      {"data_only.pcd", "DATA ascii\n1 2 3\n"},
      {"ply_renamed.pcd", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n"},
      {"random.pcd", std::string("\x7f\x01\xfe\x00\x13garbage\xff\n\x02\0", 16)},
      {"empty_fields.pcd", "VERSION .7\nFIELDS\nSIZE\nTYPE\nCOUNT\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"},
      {"no_z.pcd",
       "VERSION .7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n"},
      {"bad_type.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"},
      {"points_mismatch.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 5\nDATA ascii\n1 2 3\n"},
  };
  for (const auto& [name, text] : cases) {
    write(name, text);
    const std::string msg = error_of(path(name));
    EXPECT_NE(msg.find(path(name)), std::string::npos) << name << ": " << msg;
    EXPECT_NE(msg.find("PCD"), std::string::npos) << name << ": " << msg;
  }
}

// x/y/z stored as double (and as integers) loaded as zeros through PCL's PointXYZ conversion.
TEST_F(IoTest, DoubleAndIntegerCoordinatesLoadExactly) {
  write("d.pcd",
        "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
        "1.5 -2.25 3.125\n500000.125 4000000.5 7\n");
  const RawCloud d = read_cloud(path("d.pcd"));
  ASSERT_EQ(d.points.size(), 2u);
  EXPECT_EQ(d.points[1], Eigen::Vector3d(500000.125, 4000000.5, 7));
  {
    std::ofstream os(path("d.ply"), std::ios::binary);
    os << "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
          "property double z\nproperty uchar red\nend_header\n";
    const double v[6] = {1.5, -2.25, 3.125, 500000.125, 4000000.5, 7};
    for (int i = 0; i < 2; ++i) {
      os.write(reinterpret_cast<const char*>(v + 3 * std::ptrdiff_t{i}), 24);
      os.put('\x7f');
    }
  }
  const RawCloud p = read_cloud(path("d.ply"));
  ASSERT_EQ(p.points.size(), 2u);
  EXPECT_EQ(p.points[0], Eigen::Vector3d(1.5, -2.25, 3.125));
  EXPECT_EQ(p.points[1], Eigen::Vector3d(500000.125, 4000000.5, 7));
  write("i.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty short y\nproperty uchar z\n"
        "end_header\n-7 300 255\n");
  EXPECT_EQ(read_cloud(path("i.ply")).points[0], Eigen::Vector3d(-7, 300, 255));
}

// The same cloud written by PCL as float and as double gives the same points.
TEST_F(IoTest, FloatAndDoubleCopiesAgree) {
  pcl::PointCloud<pcl::PointXYZ> c = sample_cloud();
  pcl::io::savePCDFileBinary(path("f.pcd"), c);
  std::ostringstream body;
  body << std::setprecision(17);
  std::size_t n = 0;
  for (const auto& p : c.points)
    if (std::isfinite(p.x)) {
      body << double(p.x) << " " << double(p.y) << " " << double(p.z) << "\n";
      ++n;
    }
  write("dbl.pcd", "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH " + std::to_string(n) + "\nHEIGHT 1\nPOINTS " +
                       std::to_string(n) + "\nDATA ascii\n" + body.str());
  const LoadedCloud a = load_cloud(path("f.pcd")), b = load_cloud(path("dbl.pcd"));
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) EXPECT_EQ(a.points[i], b.points[i]) << i;
}

// Our readers give exactly PCL's points on a real fragment and on PCL's own files in every encoding.
TEST_F(IoTest, ReadersAgreeWithPcl) {
  const std::string f = test::mini_fragment(0);
  if (!test::exists(f)) SPHERENET_MISSING_DATA("3dmatch-mini not found at " << f);
  pcl::PointCloud<pcl::PointXYZ> ref;
  for (const auto& entry : fs::directory_iterator(fs::path(f).parent_path())) {
    if (entry.path().extension() != ".ply") continue;
    pcl::PointCloud<pcl::PointXYZ> pcl_cloud;
    ASSERT_EQ(pcl::io::loadPLYFile(entry.path().string(), pcl_cloud), 0);
    const LoadedCloud ours = load_cloud(entry.path().string());
    ASSERT_EQ(ours.points.size(), pcl_cloud.size()) << entry.path();
    std::size_t differ = 0;
    for (std::size_t i = 0; i < pcl_cloud.size(); ++i)
      differ += ours.points[i] != Point(pcl_cloud[i].x, pcl_cloud[i].y, pcl_cloud[i].z);
    EXPECT_EQ(differ, 0u) << entry.path();
    if (entry.path() == fs::path(f)) ref = pcl_cloud;
  }
  pcl::PointCloud<pcl::PointXYZ> small;
  for (std::size_t i = 0; i < ref.size(); i += 50) small.push_back(ref[i]);
  pcl::io::savePCDFileBinaryCompressed(path("real.pcd"), small);
  const LoadedCloud c = load_cloud(path("real.pcd"));
  ASSERT_EQ(c.points.size(), small.size());
  for (std::size_t i = 0; i < small.size(); ++i) EXPECT_EQ(c.points[i], Point(small[i].x, small[i].y, small[i].z));
}

// Headers that claim a billion points must fail at once, without allocating for them.
TEST_F(IoTest, CountsAreCheckedAgainstTheFileSize) {
  write("bomb.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n");
  EXPECT_NE(error_of(path("bomb.ply")).find("cannot fit"), std::string::npos) << error_of(path("bomb.ply"));
  write("bomb_ascii.ply",
        "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n1 2 3\n");
  EXPECT_NE(error_of(path("bomb_ascii.ply")).find("cannot fit"), std::string::npos);
  write("bomb.pcd",
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000\nHEIGHT 1\nPOINTS 1000000000\nDATA binary\n");
  EXPECT_NE(error_of(path("bomb.pcd")).find("truncated"), std::string::npos) << error_of(path("bomb.pcd"));
  write("bomb_ascii.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000\nHEIGHT 1\nDATA ascii\n1 2 3\n");
  EXPECT_NE(error_of(path("bomb_ascii.pcd")).find("truncated"), std::string::npos);
  {
    std::ofstream os(path("bomb_lzf.pcd"), std::ios::binary);
    os << "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 357913940\nHEIGHT 1\nPOINTS 357913940\nDATA binary_compressed\n";
    const std::uint32_t sizes[2] = {16, 0xFFFFFFF0u};
    os.write(reinterpret_cast<const char*>(sizes), 8);
    os << std::string(16, '\0');
  }
  EXPECT_NE(error_of(path("bomb_lzf.pcd")).find("impossible"), std::string::npos) << error_of(path("bomb_lzf.pcd"));
}

// A PCD whose body holds more than POINTS says so instead of dropping points silently.
TEST_F(IoTest, ExtraDataAfterPointsIsAWarning) {
  write("extra.pcd",
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n7 8 9\n");
  const RawCloud c = read_cloud(path("extra.pcd"));
  EXPECT_EQ(c.points.size(), 2u);
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_NE(c.warnings[0].find("ignored"), std::string::npos);
}

// Error messages never echo raw bytes of a binary file to the terminal.
TEST_F(IoTest, ParseErrorsArePrintable) {
  write("bin.xyz", std::string("1 2 \x01\x9b[31m\n", 11));
  const std::string msg = error_of(path("bin.xyz"));
  EXPECT_NE(msg.find("\\x01"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\x01'), std::string::npos);
  EXPECT_EQ(msg.find('\x9b'), std::string::npos);
}

// Georeferenced clouds come back relative to a whole-metre offset, with millimetres intact.
TEST_F(IoTest, FarCloudsAreRecentred) {
  write("utm.xyz", "500000.001 4000000.002 10\n500010.5 4000020.25 12\n");
  const LoadedCloud c = load_cloud(path("utm.xyz"));
  EXPECT_EQ(c.offset, Eigen::Vector3d(500005, 4000010, 11));
  EXPECT_NEAR(c.points[0].x(), -4.999f, 1e-5);
  EXPECT_NEAR(c.points[0].y(), -9.998f, 1e-5);
  write("near.xyz", "1 2 3\n4 5 6\n");
  EXPECT_TRUE(load_cloud(path("near.xyz")).offset.isZero());
  write("huge.xyz", "1 2 3\n1e38 0 0\n");  // beyond any real coordinate: dropped like NaN
  const LoadedCloud h = load_cloud(path("huge.xyz"));
  EXPECT_EQ(h.points.size(), 1u);
  EXPECT_EQ(h.dropped_nonfinite, 1u);
}

// LAS 1.2 (format 1, local) and 1.4 (format 6, UTM-sized coordinates, 64-bit count only): the scaled
// integers come back in double, relative to the offset load_cloud picks; broken files fail with the reason.
TEST_F(IoTest, LasPointsInEveryVersionAndTheirErrors) {
  const std::vector<Eigen::Vector3d> local = {{1.001, -2.002, 3.003}, {4, 5, 6}, {-7.5, 8.25, -9}};
  std::ofstream(path("a.las"), std::ios::binary) << las_bytes(2, 1, 28, 0.001, {0, 0, 0}, local, 3);
  const LoadedCloud a = load_cloud(path("a.las"));
  ASSERT_EQ(a.points.size(), 3u);
  EXPECT_TRUE(a.points[0].isApprox(Point(1.001f, -2.002f, 3.003f)));
  EXPECT_TRUE(a.points[2].isApprox(Point(-7.5f, 8.25f, -9.f)));
  std::vector<Eigen::Vector3d> utm;
  utm.reserve(local.size());
  for (const auto& p : local) utm.push_back(p + Eigen::Vector3d(500000, 4000000, 100));
  std::ofstream(path("utm.las"), std::ios::binary)
      << las_bytes(4, 6, 30, 0.0001, {500000, 4000000, 0}, utm, 3, /*legacy_count=*/false);
  const RawCloud raw = read_cloud(path("utm.las"));
  ASSERT_EQ(raw.points.size(), 3u);
  EXPECT_NEAR(raw.points[0].x(), 500001.001, 1e-6);
  EXPECT_NEAR(raw.points[0].y(), 3999997.998, 1e-6);
  const LoadedCloud u = load_cloud(path("utm.las"));
  EXPECT_FALSE(u.offset.isZero());
  EXPECT_NEAR(u.points[1].x() + u.offset.x(), 500004.0, 1e-3);

  std::ofstream(path("c.laz"), std::ios::binary) << las_bytes(2, 0x80 | 1, 28, 0.001, {0, 0, 0}, local, 3);
  expect_input_error(path("c.laz"), "LAZ-compressed");
  std::ofstream(path("bomb.las"), std::ios::binary) << las_bytes(2, 0, 20, 0.001, {0, 0, 0}, local, 1000000000);
  expect_input_error(path("bomb.las"), "1000000000 points declared, the file holds 3");
  std::ofstream(path("scale.las"), std::ios::binary) << las_bytes(2, 0, 20, 0.0, {0, 0, 0}, {}, 0);
  expect_input_error(path("scale.las"), "scale / offset");
  std::ofstream(path("short.las"), std::ios::binary) << las_bytes(2, 0, 8, 0.001, {0, 0, 0}, {}, 0);
  expect_input_error(path("short.las"), "point record length 8");
  std::ofstream(path("v2.las"), std::ios::binary)
      << las_bytes(2, 0, 20, 0.001, {0, 0, 0}, local, 3).replace(24, 1, 1, '\2');
  expect_input_error(path("v2.las"), "version 2.2");
  write("text.las", "x y z\n1 2 3\n");
  expect_input_error(path("text.las"), "no LASF header");
  std::ofstream(path("empty.las"), std::ios::binary) << las_bytes(2, 0, 20, 0.001, {0, 0, 0}, {}, 0);
  expect_input_error(path("empty.las"), "0 finite points");
}

// gt/--gt matrices must be rigid: a transposed or scaled matrix gave meaningless RRE/RTE.
TEST_F(IoTest, NonRigidMatricesAreRejected) {
  write("T.txt", "0 -1 0 0.5\n1 0 0 1\n0 0 1 2\n0 0 0 1\n");
  EXPECT_NO_THROW(load_matrix4(path("T.txt")));
  write("Tt.txt", "0 1 0 0\n-1 0 0 0\n0 0 1 0\n0.5 1 2 1\n");  // the one above, transposed
  EXPECT_THROW(load_matrix4(path("Tt.txt")), InputError);
  write("Ts.txt", "1.1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_THROW(load_matrix4(path("Ts.txt")), InputError);
  write("Tr.txt", "-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");  // a reflection
  EXPECT_THROW(load_matrix4(path("Tr.txt")), InputError);
}

// A corrupt list in an element the reader skips is still an error that names the file.
TEST_F(IoTest, CorruptListInASkippedElementNamesTheFile) {
  write("list.ply",
        "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
        "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
        "9999999 1 2 3\n1 2 3\n");
  const std::string msg = error_of(path("list.ply"));
  EXPECT_NE(msg.find(path("list.ply")), std::string::npos) << msg;
  EXPECT_NE(msg.find("list length"), std::string::npos) << msg;
}

// The PNG writer: what stb_image reads back is the image, pixel for pixel (odd sizes: no row padding).
TEST_F(IoTest, PngReadsBackPixelForPixel) {
  Image image(37, 11);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      image.set(x, y, static_cast<std::uint8_t>(7 * x), static_cast<std::uint8_t>(23 * y),
                static_cast<std::uint8_t>((x * y) % 256));
  write_png(path("image.png"), image);
  int w = 0, h = 0, channels = 0;
  stbi_uc* pixels = stbi_load(path("image.png").c_str(), &w, &h, &channels, 3);
  ASSERT_NE(pixels, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, image.width);
  EXPECT_EQ(h, image.height);
  EXPECT_EQ(channels, 3);
  EXPECT_EQ(std::memcmp(pixels, image.rgb.data(), image.rgb.size()), 0);
  stbi_image_free(pixels);
  EXPECT_THROW(write_png(path("no/such/dir/image.png"), image), InputError);
  EXPECT_THROW(write_png(path("empty.png"), Image()), InputError);
}

namespace {

std::string mesh_error_of(const std::string& file) {
  try {
    read_mesh(file);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const char* const kSquareHeader =
    "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
    "element face 2\nproperty list uchar int vertex_indices\n";

// The unit square plus a triangle on its diagonal: a quad is fanned into (0 1 2), (0 2 3).
void expect_square(const RawMesh& m) {
  ASSERT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.vertices[2], Eigen::Vector3d(1, 1, 0.5));
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[0], (std::array<int, 3>{0, 1, 2}));
  EXPECT_EQ(m.triangles[1], (std::array<int, 3>{0, 2, 3}));
  EXPECT_EQ(m.triangles[2], (std::array<int, 3>{3, 1, 0}));
}

}  // namespace

TEST_F(IoTest, MeshAsciiQuadIsFanned) {
  write("square.ply", std::string("ply\nformat ascii 1.0\ncomment a square\n") + kSquareHeader +
                          "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
                          "0 0 0.5 9\n1 0 0.5 9\n1 1 0.5 9\n0 1 0.5 9\n4 0 1 2 3\n3 3 1 0\n0 1\n");
  expect_square(read_mesh(path("square.ply")));
}

TEST_F(IoTest, MeshBinaryBothEndiannesses) {
  for (const bool big : {false, true}) {
    std::string body;
    auto put = [&](const void* p, std::size_t n) {
      std::string b(static_cast<const char*>(p), n);
      if (big) std::reverse(b.begin(), b.end());
      body += b;
    };
    const float xyz[4][3] = {{0, 0, 0.5f}, {1, 0, 0.5f}, {1, 1, 0.5f}, {0, 1, 0.5f}};
    for (const auto& v : xyz) {
      for (const float c : v) put(&c, 4);
      body += '\x09';  // red
    }
    for (const std::vector<int>& face : {std::vector<int>{0, 1, 2, 3}, std::vector<int>{3, 1, 0}}) {
      body += static_cast<char>(face.size());
      for (const int i : face) put(&i, 4);
    }
    const std::string format = big ? "binary_big_endian" : "binary_little_endian";
    write("square.ply", "ply\nformat " + format + " 1.0\n" + kSquareHeader + "end_header\n" + body);
    expect_square(read_mesh(path("square.ply")));
  }
}

TEST_F(IoTest, MeshErrorsNameTheFile) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"3 0 1 3\n", "out of range"},       // index beyond the vertices
      {"2 0 1\n", "fewer than 3"},         // not a polygon
      {"3 0 -1 2\n", "is not an index"},   // negative
      {"3 0 1.5 2\n", "is not an index"},  // fractional
      {"3 0 1\n", "truncated"}};           // body ends early
  for (const auto& [faces, why] : cases) {
    write("bad.ply", head + faces);
    const std::string msg = mesh_error_of(path("bad.ply"));
    EXPECT_NE(msg.find(path("bad.ply")), std::string::npos) << faces << msg;
    EXPECT_NE(msg.find(why), std::string::npos) << faces << msg;
  }
  // Counts are checked against the file size before anything is allocated.
  write("bomb.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n0123456789ab");
  EXPECT_NE(mesh_error_of(path("bomb.ply")).find("cannot fit"), std::string::npos);
  write("nofaces.xyz", "0 0 0\n");
  EXPECT_NE(mesh_error_of(path("nofaces.xyz")).find("unknown mesh extension"), std::string::npos);
  EXPECT_NE(mesh_error_of(path("missing.ply")).find("no such file"), std::string::npos);
}
