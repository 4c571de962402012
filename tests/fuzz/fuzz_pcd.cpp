// SPDX-License-Identifier: BSD-3-Clause
// The PCD reader (ascii, binary, binary_compressed) on arbitrary bytes.
#include "fuzz_common.hpp"
#include "io/field_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::io_detail::read_pcd("fuzz.pcd", bytes); });
  return 0;
}
