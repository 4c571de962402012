// SPDX-License-Identifier: BSD-3-Clause
// The KITTI velodyne .bin reader through the public loader.
#include "fuzz_common.hpp"

#include <spherenet/io/cloud_io.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = spherenet::fuzz::write_file(spherenet::fuzz::scratch() / "scan.bin", data, size);
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::load_cloud(path); });
  return 0;
}
