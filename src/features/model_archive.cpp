// SPDX-License-Identifier: BSD-3-Clause
// A zip reader for exactly what torch.jit.save writes: stored (uncompressed) entries, no zip64 for the
// small files asked for here (a record that needs zip64 is reported, not misread).
#include "features/model_archive.hpp"

#include <spherenet/types.hpp>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

namespace spherenet {
namespace {

constexpr std::uint32_t kEndOfDirectory = 0x06054b50;
constexpr std::uint32_t kDirectoryEntry = 0x02014b50;
constexpr std::uint32_t kLocalHeader = 0x04034b50;
constexpr std::size_t kEndRecordSize = 22;
constexpr std::size_t kMaxCommentSize = 0xffff;

std::uint32_t le(const std::string& s, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + static_cast<std::size_t>(i)]);
  return v;
}

[[noreturn]] void not_an_archive(const std::string& path, const std::string& why) {
  throw InputError("model file " + path + " is not a readable TorchScript archive: " + why);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("model file cannot be opened: " + path);
  std::ostringstream data;
  data << in.rdbuf();
  return data.str();
}

// Offset of the end-of-central-directory record, searched backwards over a possible comment.
std::size_t find_end_record(const std::string& zip, const std::string& path) {
  if (zip.size() < kEndRecordSize) not_an_archive(path, "too short for a zip file");
  const std::size_t last = zip.size() - kEndRecordSize;
  const std::size_t first = last > kMaxCommentSize ? last - kMaxCommentSize : 0;
  for (std::size_t at = last + 1; at-- > first;)
    if (le(zip, at, 4) == kEndOfDirectory) return at;
  not_an_archive(path, "no zip directory found");
}

// The bytes of the entry whose directory record starts at `entry`.
std::string entry_data(const std::string& zip, std::size_t entry, const std::string& path) {
  const std::uint32_t method = le(zip, entry + 10, 2), size = le(zip, entry + 20, 4);
  const std::uint32_t local = le(zip, entry + 42, 4);
  if (method != 0) not_an_archive(path, "a compressed entry (torch.jit.save stores them uncompressed)");
  if (size == 0xffffffffu || local == 0xffffffffu) not_an_archive(path, "a zip64 entry where none was expected");
  if (std::size_t{local} + 30 > zip.size() || le(zip, local, 4) != kLocalHeader) not_an_archive(path, "a broken entry");
  const std::size_t data = std::size_t{local} + 30 + le(zip, local + 26, 2) + le(zip, local + 28, 2);
  if (data + size > zip.size()) not_an_archive(path, "an entry runs past the end of the file");
  return zip.substr(data, size);
}

}  // namespace

ModelArchive::ModelArchive(std::string path)
    : path_(std::move(path)), zip_(read_file(path_)), end_record_(find_end_record(zip_, path_)) {}

std::optional<std::string> ModelArchive::extra(const std::string& name) const {
  const std::string& zip = zip_;
  const std::string& path = path_;
  const std::size_t end = end_record_;
  const std::size_t count = le(zip, end + 10, 2);
  std::size_t at = le(zip, end + 16, 4);
  const std::string suffix = "/extra/" + name;
  for (std::size_t i = 0; i < count; ++i) {
    if (at + 46 > zip.size() || le(zip, at, 4) != kDirectoryEntry) not_an_archive(path, "a broken zip directory");
    const std::size_t name_size = le(zip, at + 28, 2);
    if (at + 46 + name_size > zip.size()) not_an_archive(path, "a broken zip directory");
    const std::string entry_name = zip.substr(at + 46, name_size);
    if (entry_name.size() >= suffix.size() &&
        entry_name.compare(entry_name.size() - suffix.size(), suffix.size(), suffix) == 0)
      return entry_data(zip, at, path);
    at += 46 + name_size + le(zip, at + 30, 2) + le(zip, at + 32, 2);
  }
  return std::nullopt;
}

}  // namespace spherenet
