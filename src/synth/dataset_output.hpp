#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// The output side the indoor and outdoor dataset writers share (private to src/synth): folders and files under
// the output directory that fail with an InputError naming the path, progress lines, preview file names.
#include <spherenet/types.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <utility>

namespace spherenet::synth {

class DatasetOutput {
 public:
  using Progress = std::function<void(const std::string&)>;
  DatasetOutput(const std::string& out_dir, Progress progress) : root_(out_dir), progress_(std::move(progress)) {}

  const std::filesystem::path& root() const { return root_; }

  /// root/relative, created with its parents if missing.
  std::filesystem::path folder(const std::filesystem::path& relative) const {
    const std::filesystem::path dir = root_ / relative;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw InputError("cannot create '" + dir.string() + "': " + ec.message());
    return dir;
  }

  /// One progress line (nothing without a progress callback).
  void say(const std::string& line) const {
    if (progress_) progress_(line);
  }

  /// Where the preview of scene / sequence `name` goes: `png` itself for a single one, <stem>-<name><ext>
  /// beside it when there are several.
  static std::string preview_path(const std::string& png, int count, const std::string& name) {
    if (count <= 1) return png;
    const std::filesystem::path p(png);
    return (p.parent_path() / (p.stem().string() + "-" + name + p.extension().string())).string();
  }

 private:
  std::filesystem::path root_;
  Progress progress_;
};

/// A text file for writing; throws InputError naming the path if it cannot be created.
inline std::ofstream open_output(const std::filesystem::path& path) {
  std::ofstream os(path);
  if (!os) throw InputError("cannot write '" + path.string() + "'");
  return os;
}

}  // namespace spherenet::synth
