// SPDX-License-Identifier: BSD-3-Clause
// The LAS reader (1.0-1.4 public header, any point format) on arbitrary bytes.
#include "fuzz_common.hpp"
#include "io/field_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::io_detail::read_las("fuzz.las", bytes); });
  return 0;
}
