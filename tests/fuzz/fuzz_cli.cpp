// SPDX-License-Identifier: BSD-3-Clause
// The apps' command-line layer: NUL-separated arguments against a parser with every kind of flag.
#include "fuzz_cli_flags.hpp"
#include "fuzz_common.hpp"

#include <sstream>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> words = {"app"};
  std::string word;
  for (std::size_t i = 0; i < size; ++i) {
    if (data[i] == 0) {
      words.push_back(word);
      word.clear();
    } else {
      word += static_cast<char>(data[i]);
    }
  }
  words.push_back(word);
  std::vector<const char*> argv;
  for (const auto& w : words) argv.push_back(w.c_str());

  spherenet::fuzz::CliTargets targets;
  spherenet::cli::Parser p("app", "[options]", "fuzz");
  spherenet::fuzz::declare_every_kind(p, targets);
  std::ostringstream out;
  spherenet::fuzz::expect_only_input_errors([&] {
    p.parse(static_cast<int>(argv.size()), argv.data(), out);
    (void)p.help(true);
  });
  return 0;
}
