// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Text that came from a user or a file, made safe to print in an error message.
#include <cstddef>
#include <string>

namespace spherenet {

/// `text` with control and non-ASCII bytes as \xNN (no raw binary reaches a terminal), cut after
/// `max_chars` characters ("..." marks the cut).
std::string printable(const std::string& text, std::size_t max_chars = 60);

}  // namespace spherenet
