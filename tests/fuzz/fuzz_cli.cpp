// SPDX-License-Identifier: BSD-3-Clause
// The apps' command-line layer: NUL-separated arguments against a parser with every kind of flag.
#include "fuzz_common.hpp"
#include "cli_args.hpp"

#include <sstream>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace spherenet::cli;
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

  bool flag = false;
  std::string text = "t", mode = "a";
  int count = 5;
  std::uint64_t seed = 1;
  double ratio = 0.5;
  float voxel = 0.f;
  std::pair<double, double> range{1, 2};
  std::vector<int> ints{1};
  std::vector<double> reals{0.1};
  std::vector<std::string> names, repeated, positional;
  Parser p("app", "[options]", "fuzz");
  p.positionals(positional, 0, 3, "up to three files");
  p.flag("--flag", flag, "a switch");
  p.option("--text", text, "S", "a string");
  p.option("--count", count, 1, 1000, "an integer");
  p.option("--seed", seed, "an unsigned");
  p.option("--ratio", ratio, between(0.0, 1.0), "a real");
  p.option("--voxel", voxel, off_or(1e-4, 1e3), "a float");
  p.option("--range", range, between(-10, 10), "a pair");
  p.choice("--mode", mode, {"a", "b"}, "a choice");
  p.list("--ints", ints, -5, 5, "ints");
  p.list("--reals", reals, positive(1e6), "reals");
  p.list("--names", names, "A,B", "names");
  p.repeated("--add", repeated, "X", "repeatable");
  std::ostringstream out;
  spherenet::fuzz::expect_only_input_errors([&] {
    p.parse(static_cast<int>(argv.size()), argv.data(), out);
    (void)p.help();
  });
  return 0;
}
