// SPDX-License-Identifier: BSD-3-Clause
// The model metadata (spherenet.json inside a model file): flat JSON reader + validation.
#include "fuzz_common.hpp"

#include <spherenet/features/scnn_model.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string json(reinterpret_cast<const char*>(data), size);
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::parse_model_info(json, "fuzz.pt"); });
  return 0;
}
