// SPDX-License-Identifier: BSD-3-Clause
// KITTI odometry poses and calib.txt (input: poses/00.txt, then "\n====\n", then calib.txt).
#include "fuzz_common.hpp"

#include <spherenet/eval/datasets.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  const fs::path root = spherenet::fuzz::scratch() / "kitti";
  const auto [poses, calib] = spherenet::fuzz::split_two(data, size);
  spherenet::fuzz::write_file(root / "poses" / "00.txt", reinterpret_cast<const std::uint8_t*>(poses.data()),
                              poses.size());
  spherenet::fuzz::write_file(root / "sequences" / "00" / "calib.txt",
                              reinterpret_cast<const std::uint8_t*>(calib.data()), calib.size());
  spherenet::fuzz::expect_only_input_errors([&] { spherenet::eval::load_kitti(root.string(), {0}); });
  return 0;
}
