// SPDX-License-Identifier: BSD-3-Clause
// The --gt 4x4 matrix reader.
#include "fuzz_common.hpp"

#include <spherenet/io/cloud_io.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = spherenet::fuzz::write_file(spherenet::fuzz::scratch() / "T.txt", data, size);
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::load_matrix4(path); });
  return 0;
}
