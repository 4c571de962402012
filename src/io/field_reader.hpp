#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// Private to src/io: what the PCD and PLY readers share. Both formats describe a point as a list of
// typed scalar fields; the readers find x, y, z among them, read them in double whatever their type
// (float, double, integers), and hand the points to a CloudBuilder.
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/util/text.hpp>

#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace spherenet::io_detail {

enum class ScalarType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64 };

inline std::size_t scalar_size(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
    case ScalarType::UInt8: return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16: return 2;
    case ScalarType::Int32:
    case ScalarType::UInt32:
    case ScalarType::Float32: return 4;
    case ScalarType::Int64:
    case ScalarType::UInt64:
    case ScalarType::Float64: return 8;
  }
  return 0;
}

/// One scalar of type `t` at `p` (unaligned; `big_endian` byte order) as a double.
inline double read_scalar(const unsigned char* p, ScalarType t, bool big_endian) {
  unsigned char b[8];
  const std::size_t n = scalar_size(t);
  for (std::size_t i = 0; i < n; ++i) b[i] = big_endian ? p[n - 1 - i] : p[i];  // hosts are little-endian (x86-64)
  switch (t) {
    case ScalarType::Int8: {
      std::int8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case ScalarType::UInt8: {
      std::uint8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case ScalarType::Int16: {
      std::int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case ScalarType::UInt16: {
      std::uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case ScalarType::Int32: {
      std::int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ScalarType::UInt32: {
      std::uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ScalarType::Int64: {
      std::int64_t v;
      std::memcpy(&v, b, 8);
      return static_cast<double>(v);
    }
    case ScalarType::UInt64: {
      std::uint64_t v;
      std::memcpy(&v, b, 8);
      return static_cast<double>(v);
    }
    case ScalarType::Float32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ScalarType::Float64: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
  }
  return 0.0;
}

/// The readers' one error: InputError "cannot load '<path>': malformed <format> file: <why>".
class MalformedFile {
 public:
  MalformedFile(std::string path, std::string format) : path_(std::move(path)), format_(std::move(format)) {}
  [[noreturn]] void operator()(const std::string& why) const {
    throw InputError("cannot load '" + path_ + "': malformed " + format_ + " file: " + why);
  }

 private:
  std::string path_, format_;
};

/// The whole file in memory (its size was checked by the caller; clouds are read whole anyway).
std::string read_file_bytes(const std::string& path);

/// The readers' rule for a point worth keeping: finite and within 1e9 m of the origin on every axis.
bool is_valid_point(double x, double y, double z);

/// Collects points in double and converts them once, relative to an offset chosen from the data.
class CloudBuilder {
 public:
  explicit CloudBuilder(std::size_t expected) { cloud_.points.reserve(expected); }
  void add(double x, double y, double z);
  RawCloud finish();

 private:
  RawCloud cloud_;
};

/// Strict text-to-number conversion ("1e3", "nan", "-inf" accepted; "1x" not). False on failure.
bool parse_number(const char* begin, const char* end, double& out);

using spherenet::printable;  // util/text.hpp: bytes from the file, safe to print in a message

RawCloud read_pcd(const std::string& path, const std::string& bytes);
RawCloud read_ply(const std::string& path, const std::string& bytes);
RawCloud read_las(const std::string& path, const std::string& bytes);
RawMesh read_ply_mesh(const std::string& path, const std::string& bytes);

}  // namespace spherenet::io_detail
