// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Where the library finds its own data files (the bundled models and examples) without any path compiled
// in, so an install or build tree keeps working after it is moved.
#include <string>

namespace spherenet {

/// The directory of libspherenet itself (empty if it cannot be determined).
std::string library_directory();

/// `relative` (e.g. "models/spherenet_default.pt") under the first data root that has it:
/// $SPHERENET_DATA_DIR, then share/spherenet beside the library (<prefix>/lib -> <prefix>/share/spherenet
/// for an install; <build>/share/spherenet for the build tree). Empty string if none has it.
std::string find_data_file(const std::string& relative);

/// Whether a file can be created at `path` right now: creates it, writes to it, removes it. Permission
/// bits do not tell (root, read-only mounts, /proc): only a write does.
bool can_create_file(const std::string& path);

}  // namespace spherenet
