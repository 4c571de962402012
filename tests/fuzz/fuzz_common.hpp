#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// Shared by the libFuzzer targets: bytes into temporary files (the readers under test take paths), and
// the rule every target checks: a parser may reject input only with InputError, never crash, hang,
// read out of bounds or throw anything else (libFuzzer reports an escaping exception as a crash).
#include <spherenet/types.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace spherenet::fuzz {

/// A per-process scratch folder (in /dev/shm when available: no disk traffic per input).
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path base =
        std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("spherenet_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::string write_file(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path.string();
}

/// Splits the input at the first "\n====\n" into two files' contents (e.g. gt.log and gt.info).
inline std::pair<std::string, std::string> split_two(const std::uint8_t* data, std::size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const std::string mark = "\n====\n";
  const auto at = all.find(mark);
  if (at == std::string::npos) return {all, ""};
  return {all.substr(0, at), all.substr(at + mark.size())};
}

template <typename Body>
void expect_only_input_errors(Body&& body) {
  try {
    body();
  } catch (const InputError&) {
  }
}

}  // namespace spherenet::fuzz
