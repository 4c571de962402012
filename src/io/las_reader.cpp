// SPDX-License-Identifier: BSD-3-Clause
// ASPRS LAS 1.0-1.4 (airborne / mobile LiDAR): a fixed public header, then point records whose first 12 bytes
// are X, Y, Z as int32 in every point data format (0-10); the coordinate is offset + int x scale, per axis,
// read in double (LAS files are usually georeferenced: UTM or national grids). Only the points are read.
#include "field_reader.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

namespace spherenet::io_detail {
namespace {

// Byte offsets of the public header fields used here (LAS 1.4 spec, table 3; 1.0-1.3 share the first 227).
constexpr std::size_t kVersionMajor = 24, kVersionMinor = 25, kHeaderSize = 94, kPointOffset = 96, kPointFormat = 104,
                      kRecordLength = 105, kLegacyCount = 107, kScale = 131, kOffset = 155, kCount14 = 247;
constexpr std::size_t kMinHeader = 227;  // LAS 1.0-1.2
constexpr std::size_t kHeader14 = 375;   // LAS 1.4
constexpr std::uint8_t kLazBit = 0x80;   // laszip marks compressed point formats with the high bits
constexpr std::uint8_t kMaxFormat = 10;

template <class T>
T field(const std::string& bytes, std::size_t at) {
  T v;
  std::memcpy(&v, bytes.data() + at, sizeof(T));  // little-endian on disk and on the host (x86-64)
  return v;
}

}  // namespace

RawCloud read_las(const std::string& path, const std::string& bytes) {
  const MalformedFile fail(path, "LAS");
  if (bytes.size() < kMinHeader || bytes.compare(0, 4, "LASF") != 0)
    fail("no LASF header (" + std::to_string(bytes.size()) + " bytes)");
  const int major = field<std::uint8_t>(bytes, kVersionMajor), minor = field<std::uint8_t>(bytes, kVersionMinor);
  if (major != 1 || minor > 4)
    fail("version " + std::to_string(major) + "." + std::to_string(minor) + " (1.0-1.4 read)");
  const std::size_t header = field<std::uint16_t>(bytes, kHeaderSize);
  const std::size_t first = field<std::uint32_t>(bytes, kPointOffset);
  const std::uint8_t format = field<std::uint8_t>(bytes, kPointFormat);
  const std::size_t record = field<std::uint16_t>(bytes, kRecordLength);
  if (format & kLazBit)
    fail("its points are LAZ-compressed (laszip); decompress them first, e.g. laszip -i in.laz -o out.las");
  if (format > kMaxFormat) fail("point data format " + std::to_string(format) + " (0-10 exist)");
  if (header < kMinHeader || header > bytes.size()) fail("header size " + std::to_string(header));
  if (first < header || first > bytes.size()) fail("offset to point data " + std::to_string(first));
  if (record < 12) fail("point record length " + std::to_string(record) + " (X, Y, Z alone take 12 bytes)");
  std::uint64_t count = field<std::uint32_t>(bytes, kLegacyCount);
  if (count == 0 && minor >= 4 && header >= kHeader14) count = field<std::uint64_t>(bytes, kCount14);
  // The count is checked against the bytes the file really has before anything is allocated.
  const std::uint64_t available = (bytes.size() - first) / record;
  if (count > available)
    fail(std::to_string(count) + " points declared, the file holds " + std::to_string(available) + " (truncated?)");
  double scale[3], offset[3];
  for (int k = 0; k < 3; ++k) {
    scale[k] = field<double>(bytes, kScale + 8 * static_cast<std::size_t>(k));
    offset[k] = field<double>(bytes, kOffset + 8 * static_cast<std::size_t>(k));
    if (!std::isfinite(scale[k]) || scale[k] == 0.0 || !std::isfinite(offset[k]))
      fail("scale / offset of axis " + std::to_string(k) + " is zero or not finite");
  }
  CloudBuilder cloud(static_cast<std::size_t>(count));
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::size_t at = first + static_cast<std::size_t>(i) * record;
    cloud.add(offset[0] + scale[0] * field<std::int32_t>(bytes, at),
              offset[1] + scale[1] * field<std::int32_t>(bytes, at + 4),
              offset[2] + scale[2] * field<std::int32_t>(bytes, at + 8));
  }
  return cloud.finish();  // bytes after the points are waveform data or extended VLRs in 1.3 / 1.4: not read
}

}  // namespace spherenet::io_detail
