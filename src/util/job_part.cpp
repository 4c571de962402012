// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/types.hpp>
#include <spherenet/util/job_part.hpp>

#include <filesystem>

namespace spherenet {

void JobPart::validate(const std::string& who) const {
  if (count < 0 || count > 1000000) throw InputError(who + ": part count must be in [0, 1000000]");
  if (active() && (index < 0 || index >= count))
    throw InputError(who + ": part index must be in [0, " + std::to_string(count - 1) + "]");
}

std::string part_folder(const std::string& out_dir, const JobPart& part, const std::string& who) {
  part.validate(who);
  if (!part.active()) return out_dir;
  return (std::filesystem::path(out_dir) / ("part-" + std::to_string(part.index) + "-of-" + std::to_string(part.count)))
      .string();
}

}  // namespace spherenet
