// SPDX-License-Identifier: BSD-3-Clause
// The SCNN plugin (libspherenet_scnn.so, src/features/scnn_plugin.hpp): an FPFH registration, reading a
// model's metadata and a model on the native engine map no libtorch into the process; the first model on
// the libtorch engine opens the plugin, and a missing plugin is an InputError that says what to do.
#include <spherenet/spherenet.hpp>
#include <spherenet/features/scnn_model.hpp>

#include "test_helpers.hpp"

#include <link.h>

#include <cstdlib>
#include <string>
#include <vector>

using namespace spherenet;

namespace {

// Whether any object mapped into this process has `part` in its file name.
bool mapped(const std::string& part) {
  struct Search {
    const std::string* part;
    bool found;
  } search{&part, false};
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        auto* s = static_cast<Search*>(data);
        if (info->dlpi_name != nullptr && std::string(info->dlpi_name).find(*s->part) != std::string::npos)
          s->found = true;
        return 0;
      },
      &search);
  return search.found;
}

}  // namespace

// One test, in this order: the plugin is process-wide and, once open, stays open.
TEST(ScnnPlugin, OpenedOnlyOnFirstScnnUse) {
  const std::string ex = test::source_dir() + "/examples/redkitchen/";
  RegistrarConfig config;
  config.descriptor = DescriptorKind::Fpfh;
  const Registrar registrar(config);
  const RegistrationResult r =
      registrar.align(read_cloud(ex + "cloud_bin_6.ply").points, read_cloud(ex + "cloud_bin_5.ply").points);
  EXPECT_TRUE(r.converged);
#ifndef SPHERENET_TEST_TORCH_AT_START
  EXPECT_FALSE(mapped("libtorch")) << "an FPFH registration mapped libtorch";
#endif
  EXPECT_FALSE(mapped("spherenet_scnn")) << "an FPFH registration opened the SCNN plugin";

  const std::string model = test::fixture_dir() + "/tiny_scnn.pt";
  InferenceConfig native;
  native.engine = NetworkEngine::Native;
  const ScnnModel m_native(model, native);
  EXPECT_EQ(read_model_info(model).name, m_native.info().name);
  const std::vector<float> grid(static_cast<std::size_t>(m_native.info().spheroid.voxel.grid_size()), 1.f);
  EXPECT_EQ(m_native.describe(grid.data(), 1).cols(), m_native.info().descriptor_dim);
#ifndef SPHERENET_TEST_TORCH_AT_START
  EXPECT_FALSE(mapped("libtorch")) << "the native engine mapped libtorch";
#endif
  EXPECT_FALSE(mapped("spherenet_scnn")) << "the native engine opened the SCNN plugin";

#ifdef SPHERENET_TEST_HAS_SCNN_PLUGIN
  InferenceConfig torch;
  torch.engine = NetworkEngine::Libtorch;
  ASSERT_EQ(setenv("SPHERENET_SCNN_PLUGIN", "/nonexistent/libspherenet_scnn.so", 1), 0);
  try {
    const ScnnModel missing(model, torch);
    ADD_FAILURE() << "a missing plugin loaded a model";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("needs libspherenet_scnn.so"), std::string::npos) << what;
    EXPECT_NE(what.find("/nonexistent/libspherenet_scnn.so"), std::string::npos) << what;
    EXPECT_NE(what.find("use --descriptor fpfh"), std::string::npos) << what;
  }
  ASSERT_EQ(unsetenv("SPHERENET_SCNN_PLUGIN"), 0);
  EXPECT_FALSE(mapped("libspherenet_scnn.so"));

  // The failed open is not remembered: the plugin beside libspherenet opens now.
  const ScnnModel m(model, torch);
  EXPECT_GT(m.info().descriptor_dim, 0);
  EXPECT_EQ(read_model_info(model).name, m.info().name);
  EXPECT_TRUE(mapped("libspherenet_scnn.so"));
  EXPECT_TRUE(mapped("libtorch"));
#endif
}
