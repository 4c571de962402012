// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/util/npy.hpp>
#include <spherenet/types.hpp>

#include <fstream>
#include <functional>
#include <numeric>

namespace spherenet {
namespace {

std::string header(const std::string& dtype, const std::vector<std::size_t>& shape) {
  std::string dims;
  for (std::size_t i = 0; i < shape.size(); ++i)
    dims += std::to_string(shape[i]) + (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
  std::string h = "{'descr': '" + dtype + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Magic (6) + version (2) + length (2) + header + '\n' must be a multiple of 64.
  const std::size_t total = 10 + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h += '\n';
  return h;
}

void write_raw(const std::string& path, const std::string& dtype, const std::vector<std::size_t>& shape,
               const void* bytes, std::size_t size) {
  std::ofstream os(path, std::ios::binary);
  if (!os) throw InputError("cannot write '" + path + "'");
  const std::string h = header(dtype, shape);
  const char magic[8] = {'\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0};
  os.write(magic, 8);
  const std::uint16_t len = static_cast<std::uint16_t>(h.size());
  os.write(reinterpret_cast<const char*>(&len), 2);
  os << h;
  os.write(static_cast<const char*>(bytes), static_cast<std::streamsize>(size));
  if (!os) throw InputError("failed writing '" + path + "'");
}

std::size_t count(const std::vector<std::size_t>& shape) {
  return std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>());
}

}  // namespace

void write_npy(const std::string& path, const std::vector<float>& data, const std::vector<std::size_t>& shape,
               bool float16) {
  if (count(shape) != data.size()) throw InputError("write_npy: shape does not match data for '" + path + "'");
  if (!float16) {
    write_raw(path, "<f4", shape, data.data(), data.size() * sizeof(float));
    return;
  }
  std::vector<Eigen::half> half(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) half[i] = Eigen::half(data[i]);
  write_raw(path, "<f2", shape, half.data(), half.size() * sizeof(Eigen::half));
}

void write_npy_int32(const std::string& path, const std::vector<std::int32_t>& data,
                     const std::vector<std::size_t>& shape) {
  if (count(shape) != data.size()) throw InputError("write_npy: shape does not match data for '" + path + "'");
  write_raw(path, "<i4", shape, data.data(), data.size() * sizeof(std::int32_t));
}

}  // namespace spherenet
