// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Reads the extra files of a TorchScript archive without libtorch. The archive is a zip file whose
// entries torch.jit.save stores uncompressed; its extra files sit at "<archive name>/extra/<file>".
// Reading them here lets a model's metadata and its native form load in milliseconds, where opening
// libtorch costs most of a second.
#include <cstddef>
#include <optional>
#include <string>

namespace spherenet {

/// One archive, read once; its extra files on demand.
class ModelArchive {
 public:
  /// Throws InputError naming `path` for a file that cannot be read or is not a zip archive.
  explicit ModelArchive(std::string path);
  /// The contents of extra file `name`, or nullopt when the archive has none; InputError for a broken entry.
  std::optional<std::string> extra(const std::string& name) const;

 private:
  std::string path_;
  std::string zip_;
  std::size_t end_record_ = 0;
};

}  // namespace spherenet
