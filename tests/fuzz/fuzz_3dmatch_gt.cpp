// SPDX-License-Identifier: BSD-3-Clause
// gt.log and gt.info of a 3DMatch-layout dataset (input: gt.log, then "\n====\n", then gt.info).
#include "fuzz_common.hpp"

#include <spherenet/eval/datasets.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  const fs::path root = spherenet::fuzz::scratch() / "3dmatch";
  const fs::path scene = root / "gt_result" / "3DMatch" / "scene";
  const auto [log, info] = spherenet::fuzz::split_two(data, size);
  spherenet::fuzz::write_file(scene / "gt.log", reinterpret_cast<const std::uint8_t*>(log.data()), log.size());
  spherenet::fuzz::write_file(scene / "gt.info", reinterpret_cast<const std::uint8_t*>(info.data()), info.size());
  fs::create_directories(root / "fragments" / "scene");
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::eval::load_3dmatch(root.string(), "3DMatch"); });
  return 0;
}
