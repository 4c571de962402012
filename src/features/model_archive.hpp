// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Reads the extra files of a TorchScript archive without libtorch. The archive is a zip file whose
// entries torch.jit.save stores uncompressed; its extra files sit at "<archive name>/extra/<file>".
// Reading them here lets a model's metadata and its native form load in milliseconds, where opening
// libtorch costs most of a second.
#include <optional>
#include <string>

namespace spherenet {

/// The contents of extra file `name` of archive `path`, or nullopt when the archive has no such file.
/// Throws InputError naming `path` for a file that cannot be read or is not an archive of stored entries.
std::optional<std::string> read_archive_extra(const std::string& path, const std::string& name);

}  // namespace spherenet
