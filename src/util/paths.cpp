// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/util/paths.hpp>

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

namespace spherenet {

std::string library_directory() {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&library_directory), &info) == 0 || info.dli_fname == nullptr) return "";
  std::error_code ec;
  const std::filesystem::path lib = std::filesystem::absolute(std::filesystem::path(info.dli_fname), ec);
  return ec ? "" : lib.lexically_normal().parent_path().string();
}

std::string find_data_file(const std::string& relative) {
  namespace fs = std::filesystem;
  std::vector<fs::path> roots;
  if (const char* env = std::getenv("SPHERENET_DATA_DIR"); env != nullptr && *env != '\0') roots.emplace_back(env);
  const std::string lib = library_directory();
  if (!lib.empty()) {
    roots.push_back(fs::path(lib).parent_path() / "share" / "spherenet");
    roots.push_back(fs::path(lib) / "share" / "spherenet");
  }
  std::error_code ec;
  for (const fs::path& root : roots)
    if (fs::is_regular_file(root / relative, ec)) return (root / relative).string();
  return "";
}

bool can_create_file(const std::string& path) {
  bool written = false;
  {
    std::ofstream out(path, std::ios::binary);
    written = static_cast<bool>(out << "probe\n") && static_cast<bool>(out.flush());
  }
  std::error_code ec;
  std::filesystem::remove(path, ec);
  return written;
}

}  // namespace spherenet
