// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// NumPy .npy writer (format 1.0, little endian, C order) for training shards.
#include <cstdint>
#include <string>
#include <vector>

namespace spherenet {

/// Writes `data` (row-major, product(shape) floats) as float16 ('<f2') or float32 ('<f4').
/// Throws InputError if the file cannot be written or the shape does not match the data.
void write_npy(const std::string& path, const std::vector<float>& data, const std::vector<std::size_t>& shape,
               bool float16);

/// Writes int32 data ('<i4').
void write_npy_int32(const std::string& path, const std::vector<std::int32_t>& data,
                     const std::vector<std::size_t>& shape);

}  // namespace spherenet
