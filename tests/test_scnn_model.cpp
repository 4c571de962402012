// SPDX-License-Identifier: BSD-3-Clause
// ScnnModel: the libtorch runtime on random-weight fixtures made by training/make_fixture_models.py.
#include <spherenet/features/scnn_model.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cstdint>
#include <fstream>
#include <random>
#include <thread>

namespace spherenet {
namespace {

// Exactness checks compare with PyTorch's fp32: pin fp32 (the default, pinned here against a change of it).
InferenceConfig fp32() {
  InferenceConfig c;
  c.bf16 = false;
  return c;
}

std::string fixture(const std::string& name) { return test::fixture_dir() + "/" + name; }

int grid_size(const ScnnModel& m) { return m.info().spheroid.voxel.grid_size(); }

/// Sparse non-negative values, like spherical vote sums.
std::vector<float> random_grids(int n, int size, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> g(static_cast<size_t>(n) * size);
  for (float& v : g) v = u(rng) < 0.3f ? 4.f * u(rng) : 0.f;
  return g;
}

/// Rolls every [.. ][N_phi] row of one patch by k bins along the (last, circular) azimuth axis.
std::vector<float> roll_azimuth(const std::vector<float>& g, int n_phi, int k) {
  std::vector<float> out(g.size());
  for (size_t row = 0; row < g.size() / n_phi; ++row)
    for (int p = 0; p < n_phi; ++p) out[row * n_phi + (p + k) % n_phi] = g[row * n_phi + p];
  return out;
}

float max_abs_diff(const DescriptorMatrix& a, const DescriptorMatrix& b) { return (a - b).cwiseAbs().maxCoeff(); }

void expect_input_error(const std::string& path, const std::string& needle = "") {
  try {
    ScnnModel m(path);
    FAIL() << "no InputError for " << path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << "message does not name the file: " << what;
    if (!needle.empty()) {
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  }
}

// First test of the file on purpose: libtorch starts its thread pool lazily, and that start lowered the
// caller's OpenMP thread count to 1 (every later OpenMP loop of the pipeline ran single-threaded).
TEST(ScnnModel, LoadingAndInferenceKeepTheCallersOpenMpThreads) {
  omp_set_num_threads(3);
  const ScnnModel m(fixture("tiny_scnn.pt"), fp32());
  EXPECT_EQ(omp_get_max_threads(), 3);
  const auto g = random_grids(4, grid_size(m), 1);
  m.describe(g.data(), 4);
  EXPECT_EQ(omp_get_max_threads(), 3);
}

TEST(ScnnModel, ReadsMetadata) {
  const ScnnModel m(fixture("tiny_scnn.pt"), fp32());
  EXPECT_EQ(m.info().name, "tiny-scnn");
  EXPECT_EQ(m.info().descriptor_dim, 32);
  EXPECT_FLOAT_EQ(m.info().spheroid.radius, 0.3f);
  EXPECT_FLOAT_EQ(m.info().spheroid.voxel.radius, 0.3f);
  EXPECT_EQ(m.info().spheroid.points_per_patch, 2048);
  EXPECT_EQ(m.info().spheroid.voxel.n_r, 15);
  EXPECT_EQ(m.info().spheroid.voxel.n_theta, 20);
  EXPECT_EQ(m.info().spheroid.voxel.n_phi, 40);
  EXPECT_FALSE(m.info().spheroid.voxel.msf);
  EXPECT_EQ(grid_size(m), 15 * 20 * 40);
  EXPECT_EQ(m.path(), fixture("tiny_scnn.pt"));
}

TEST(ScnnModel, OutputShapeAndUnitRows) {
  const ScnnModel m(fixture("tiny_scnn.pt"), fp32());
  const auto g = random_grids(9, grid_size(m), 1);
  const DescriptorMatrix d = m.describe(g.data(), 9);
  ASSERT_EQ(d.rows(), 9);
  ASSERT_EQ(d.cols(), 32);
  for (int i = 0; i < d.rows(); ++i) EXPECT_NEAR(d.row(i).norm(), 1.f, 1e-5f);
  // Different inputs give different descriptors (the net is not constant).
  EXPECT_GT((d.row(0) - d.row(1)).norm(), 1e-3f);
  EXPECT_EQ(m.describe(g.data(), 0).rows(), 0);
}

TEST(ScnnModel, BatchSizeDoesNotChangeDescriptors) {
  const int n = 260;        // > 256: one full batch plus a remainder
  const int n_single = 12;  // batch size 1 is slow per patch; a prefix is enough
  std::vector<DescriptorMatrix> out;
  std::vector<float> g;
  for (int batch : {1, 7, 256}) {
    InferenceConfig cfg = fp32();
    cfg.batch_size = batch;
    // One thread: many small forwards; spare a loaded CI machine the OpenMP barriers.
    const ScnnModel m(fixture("tiny_scnn.pt"), cfg, 1);
    if (g.empty()) g = random_grids(n, grid_size(m), 2);
    out.push_back(m.describe(g.data(), batch == 1 ? n_single : n));
  }
  EXPECT_LE(max_abs_diff(out[0], out[2].topRows(n_single)), 1e-5f);
  EXPECT_LE(max_abs_diff(out[1], out[2]), 1e-5f);
}

// Circular padding along azimuth + global max pool: rolling the grid by whole bins along phi must not
// change the descriptor. Zero padding there, or a pool that is not global, would break this.
void check_azimuth_invariance(const std::string& path) {
  const ScnnModel m(fixture(path), fp32());
  const int n_phi = m.info().spheroid.voxel.n_phi;
  const auto g = random_grids(1, grid_size(m), 3);
  const DescriptorMatrix d0 = m.describe(g.data(), 1);
  for (int k : {1, 5, 13, 39}) {
    const auto r = roll_azimuth(g, n_phi, k);
    EXPECT_LT(max_abs_diff(m.describe(r.data(), 1), d0), 1e-4f) << path << " roll " << k;
  }
}
TEST(ScnnModel, InvariantToAzimuthRoll) { check_azimuth_invariance("tiny_scnn.pt"); }
TEST(ScnnModel, MsfInvariantToAzimuthRoll) { check_azimuth_invariance("tiny_scnn_msf.pt"); }

TEST(ScnnModel, MsfFixtureTakesThreeChannelsOfFiveBins) {
  const ScnnModel m(fixture("tiny_scnn_msf.pt"), fp32());
  EXPECT_TRUE(m.info().spheroid.voxel.msf);
  EXPECT_EQ(m.info().spheroid.voxel.channels(), 3);
  EXPECT_EQ(m.info().spheroid.voxel.radial_bins_out(), 5);
  ASSERT_EQ(grid_size(m), 3 * 5 * 20 * 40);
  const auto g = random_grids(4, grid_size(m), 4);
  const DescriptorMatrix d = m.describe(g.data(), 4);
  ASSERT_EQ(d.rows(), 4);
  ASSERT_EQ(d.cols(), 32);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(d.row(i).norm(), 1.f, 1e-5f);
}

// PyTorch's descriptors for fixed grids, written by the fixture script, reproduced by libtorch.
void check_parity(const std::string& model, const std::string& data) {
  std::ifstream f(fixture(data), std::ios::binary);
  ASSERT_TRUE(f) << fixture(data);
  std::int32_t hdr[3];
  f.read(reinterpret_cast<char*>(hdr), sizeof(hdr));
  const int n = hdr[0], size = hdr[1], dim = hdr[2];
  std::vector<float> grids(static_cast<size_t>(n) * size), expected(static_cast<size_t>(n) * dim);
  f.read(reinterpret_cast<char*>(grids.data()), grids.size() * sizeof(float));
  f.read(reinterpret_cast<char*>(expected.data()), expected.size() * sizeof(float));
  ASSERT_TRUE(f) << "short parity file";
  const ScnnModel m(fixture(model), fp32());
  ASSERT_EQ(size, grid_size(m));
  ASSERT_EQ(dim, m.info().descriptor_dim);
  const DescriptorMatrix d = m.describe(grids.data(), n);
  const Eigen::Map<const DescriptorMatrix> ref(expected.data(), n, dim);
  EXPECT_LE(max_abs_diff(d, ref), 1e-5f);
}
TEST(ScnnModel, MatchesPyTorch) { check_parity("tiny_scnn.pt", "tiny_scnn_parity.bin"); }
TEST(ScnnModel, MsfMatchesPyTorch) { check_parity("tiny_scnn_msf.pt", "tiny_scnn_msf_parity.bin"); }

TEST(ScnnModel, Bf16StaysCloseToFp32) {
  InferenceConfig cfg;
  cfg.bf16 = true;
  const ScnnModel full(fixture("tiny_scnn.pt"), fp32());
  const ScnnModel half(fixture("tiny_scnn.pt"), cfg);
  const auto g = random_grids(16, grid_size(full), 5);
  const DescriptorMatrix a = full.describe(g.data(), 16), b = half.describe(g.data(), 16);
  for (int i = 0; i < 16; ++i) {
    EXPECT_NEAR(b.row(i).norm(), 1.f, 1e-5f);
    EXPECT_GT(a.row(i).dot(b.row(i)), 0.99f) << "row " << i;  // bf16 has ~3 significant digits
  }
}

// bf16: the native input normalisation (a table filled by libtorch's own bf16 ops) must hand the network
// exactly the input those ops hand it inside the graph, for both InputNorm modes, over several batches
// and threads, for vote sums of every size (empty cells, tiny, typical, a whole patch in one cell).
TEST(ScnnModel, NativeInputNormalisationIsBitIdenticalToLibtorchOps) {
  for (const char* file : {"tiny_scnn_log1p.pt", "tiny_scnn_linear.pt"}) {
    InferenceConfig native;
    native.bf16 = true;
    native.batch_size = 7;
    InferenceConfig ops = native;
    ops.native_input_norm = false;
    const ScnnModel a(fixture(file), native, 2), b(fixture(file), ops, 2);
    EXPECT_TRUE(a.native_input_norm()) << file;
    EXPECT_FALSE(b.native_input_norm()) << file;
    const int n = 20;
    auto g = random_grids(n, grid_size(a), 11);
    std::mt19937_64 rng(12);
    for (float& v : g) {
      const auto r = rng() % 100;
      if (r == 0)
        v = 2048.f;  // every point of a patch in one cell
      else if (r == 1)
        v = 1e-40f;  // a float (and bf16) denormal
      else if (r == 2)
        v *= 300.f;
    }
    const DescriptorMatrix da = a.describe(g.data(), n), db = b.describe(g.data(), n);
    EXPECT_EQ(max_abs_diff(da, db), 0.f) << file;
    const ScnnModel full(fixture(file), fp32());  // and both are the model's function (bf16-close to fp32)
    const DescriptorMatrix df = full.describe(g.data(), n);
    for (int i = 0; i < n; ++i) EXPECT_GT(df.row(i).dot(da.row(i)), 0.99f) << file << " row " << i;
  }
  InferenceConfig bf16;
  bf16.bf16 = true;
  EXPECT_FALSE(ScnnModel(fixture("tiny_scnn.pt"), bf16).native_input_norm());  // no wrapper: nothing to take
  EXPECT_FALSE(ScnnModel(fixture("tiny_scnn_log1p.pt"), fp32()).native_input_norm());
}

TEST(ScnnModel, ConcurrentCallsAreSerialisedAndCorrect) {
  const ScnnModel m(fixture("tiny_scnn.pt"), fp32());
  const auto g = random_grids(20, grid_size(m), 6);
  const DescriptorMatrix ref = m.describe(g.data(), 20);
  DescriptorMatrix a, b;
  std::thread t1([&] { a = m.describe(g.data(), 20); });
  std::thread t2([&] { b = m.describe(g.data(), 20); });
  t1.join();
  t2.join();
  EXPECT_LE(max_abs_diff(a, ref), 1e-6f);
  EXPECT_LE(max_abs_diff(b, ref), 1e-6f);
}

TEST(ScnnModel, RejectsMissingFile) { expect_input_error(fixture("no_such_model.pt"), "not found"); }

TEST(ScnnModel, RejectsGarbageAndTruncatedFiles) {
  const std::string garbage = test::fixture_dir() + "/garbage_model.pt";
  {
    std::ofstream f(garbage, std::ios::binary);
    std::mt19937 rng(7);
    for (int i = 0; i < 4096; ++i) f.put(static_cast<char>(rng()));
  }
  expect_input_error(garbage, "TorchScript");

  std::ifstream in(fixture("tiny_scnn.pt"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string truncated = test::fixture_dir() + "/truncated_model.pt";
  std::ofstream(truncated, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  expect_input_error(truncated);
}

TEST(ScnnModel, RejectsBadMetadata) {
  expect_input_error(fixture("tiny_scnn_nometa.pt"), "spherenet.json");
  expect_input_error(fixture("tiny_scnn_badjson.pt"), "JSON");
  expect_input_error(fixture("tiny_scnn_badvalue.pt"));
}

TEST(ScnnModel, RejectsMetadataThatDoesNotFitTheNetwork) {
  expect_input_error(fixture("tiny_scnn_baddim.pt"), "descriptor_dim");
  expect_input_error(fixture("tiny_scnn_badbins.pt"), "grid");
  InferenceConfig torch = fp32();
  torch.engine = NetworkEngine::Libtorch;
  for (const char* file : {"tiny_scnn_baddim.pt", "tiny_scnn_badbins.pt"}) {
    try {
      ScnnModel m(fixture(file), torch);
      ADD_FAILURE() << file << ": no InputError on libtorch";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    }
  }
}

InferenceConfig on(NetworkEngine engine) {
  InferenceConfig c = fp32();
  c.engine = engine;
  return c;
}

// The native kernels compute the training-form convolutions; libtorch runs the file's TorchScript graph:
// the same function up to float rounding.
TEST(ScnnModel, NativeEngineMatchesLibtorch) {
  for (const char* file : {"tiny_scnn.pt", "tiny_scnn_msf.pt", "tiny_scnn_log1p.pt", "tiny_scnn_linear.pt"}) {
    const ScnnModel native(fixture(file), on(NetworkEngine::Native));
    const ScnnModel torch(fixture(file), on(NetworkEngine::Libtorch));
    EXPECT_EQ(native.engine().rfind("native ", 0), 0u) << native.engine();
    EXPECT_EQ(torch.engine(), "libtorch fp32");
    const auto g = random_grids(37, grid_size(native), 11);
    EXPECT_LE(max_abs_diff(native.describe(g.data(), 37), torch.describe(g.data(), 37)), 1e-5f) << file;
  }
}

TEST(ScnnModel, BundledModelsRunNativeAsTheyRunOnLibtorch) {
  for (const std::string& path : bundled_model_paths()) {
    const ScnnModel native(path, on(NetworkEngine::Native));
    const ScnnModel torch(path, on(NetworkEngine::Libtorch));
    const auto g = random_grids(64, grid_size(native), 12);
    const DescriptorMatrix a = native.describe(g.data(), 64), b = torch.describe(g.data(), 64);
    for (int i = 0; i < 64; ++i) EXPECT_GT(a.row(i).dot(b.row(i)), 1.f - 1e-5f) << path << " row " << i;
  }
}

TEST(ScnnModel, AutoEngineTakesTheNativeFormWhereThereIsOne) {
  EXPECT_EQ(ScnnModel(fixture("tiny_scnn.pt"), fp32()).engine().rfind("native ", 0), 0u);
  EXPECT_EQ(ScnnModel(fixture("tiny_scnn_torchonly.pt"), fp32()).engine(), "libtorch fp32");
  EXPECT_TRUE(model_has_native_form(fixture("tiny_scnn.pt")));
  EXPECT_FALSE(model_has_native_form(fixture("tiny_scnn_torchonly.pt")));
  EXPECT_THROW(model_has_native_form(fixture("no_such_model.pt")), InputError);
  InferenceConfig bf16 = fp32();
  bf16.bf16 = true;
  EXPECT_EQ(ScnnModel(fixture("tiny_scnn.pt"), bf16).engine(), "libtorch bf16");
}

TEST(ScnnModel, RejectsAMissingOrBrokenNativeForm) {
  try {
    ScnnModel m(fixture("tiny_scnn_torchonly.pt"), on(NetworkEngine::Native));
    ADD_FAILURE() << "no InputError for a model without a native form";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has no native form"), std::string::npos) << e.what();
  }
  expect_input_error(fixture("tiny_scnn_badnative.pt"), "native form");
  EXPECT_THROW(parse_network_engine("cuda"), InputError);
  EXPECT_EQ(parse_network_engine(to_string(NetworkEngine::Libtorch)), NetworkEngine::Libtorch);
}

TEST(ScnnModel, MetadataAloneReadsWithoutLoadingAndRejectsWhatTheLoaderRejects) {
  const ModelInfo info = read_model_info(fixture("tiny_scnn.pt"));
  const ScnnModel m(fixture("tiny_scnn.pt"), fp32());
  EXPECT_EQ(info.name, m.info().name);
  EXPECT_EQ(info.spheroid.radius, m.info().spheroid.radius);
  EXPECT_EQ(info.descriptor_dim, m.info().descriptor_dim);
  EXPECT_TRUE(read_model_info(fixture("tiny_scnn_msf.pt")).spheroid.voxel.msf);
  auto expect_error = [](const std::string& path, const std::string& text) {
    try {
      read_model_info(path);
      ADD_FAILURE() << path << ": no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  expect_error(fixture("no_such_model.pt"), "not found");
  expect_error(fixture("tiny_scnn_nometa.pt"), "spherenet.json");
  expect_error(fixture("tiny_scnn_badjson.pt"), "JSON");
  const std::string garbage = test::fixture_dir() + "/garbage_meta_model.pt";
  std::ofstream(garbage, std::ios::binary) << std::string(3000, 'x');
  expect_error(garbage, "TorchScript");
}

TEST(ScnnModel, BundledModelsAreFilesAndTheDefaultComesFirst) {
  const std::vector<std::string> paths = bundled_model_paths();
  for (const auto& p : paths) EXPECT_TRUE(test::exists(p)) << p;
  if (!default_model_path().empty()) {
    ASSERT_FALSE(paths.empty());
    EXPECT_EQ(paths.front(), default_model_path());
  }
}

TEST(ScnnModel, DefaultModelPathIsEmptyOrAFile) {
  const std::string p = default_model_path();
  if (!p.empty()) {
    EXPECT_TRUE(test::exists(p)) << p;
  }
}

}  // namespace
}  // namespace spherenet
