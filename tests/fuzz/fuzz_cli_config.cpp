// SPDX-License-Identifier: BSD-3-Clause
// The --config file reader (CLI11's, then our value checks): the input is the file. What a valid file
// sets is written back with --write-config and read again: the second reading must give the same values.
#include "fuzz_cli_flags.hpp"
#include "fuzz_common.hpp"

#include <sstream>
#include <stdexcept>
#include <vector>

namespace {

bool same(const spherenet::fuzz::CliTargets& a, const spherenet::fuzz::CliTargets& b) {
  return a.flag == b.flag && a.text == b.text && a.mode == b.mode && a.count == b.count && a.seed == b.seed &&
         a.ratio == b.ratio && a.voxel == b.voxel && a.range == b.range && a.ints == b.ints && a.reals == b.reals &&
         a.names == b.names && a.repeated == b.repeated;
}

void parse(const std::vector<std::string>& words, spherenet::fuzz::CliTargets& targets, bool write) {
  std::vector<const char*> argv;
  for (const auto& w : words) argv.push_back(w.c_str());
  spherenet::cli::Parser p("app", "[options]", "fuzz");
  spherenet::fuzz::declare_every_kind(p, targets);
  std::ostringstream out;
  if (p.parse(static_cast<int>(argv.size()), argv.data(), out) && write) p.write_config_if_requested();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using spherenet::fuzz::scratch;
  const std::string file = spherenet::fuzz::write_file(scratch() / "settings.toml", data, size);
  const std::string again = (scratch() / "again.toml").string();
  spherenet::fuzz::CliTargets first, second;
  bool read = false;
  spherenet::fuzz::expect_only_input_errors([&] {
    parse({"app", "--config", file, "--write-config", again}, first, true);
    read = true;
  });
  if (!read) return 0;
  // A value the writer cannot express ('#' in a string) is an InputError above, so a written file reads back.
  parse({"app", "--config", again}, second, false);
  if (!same(first, second)) throw std::logic_error("--write-config did not read back to the same values");
  return 0;
}
