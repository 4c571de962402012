#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// One parser with every kind of flag, shared by the command-line and the config-file fuzzers.
#include "cli_args.hpp"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace spherenet::fuzz {

struct CliTargets {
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
};

inline void declare_every_kind(cli::Parser& p, CliTargets& t) {
  using namespace spherenet::cli;
  p.positionals(t.positional, 0, 3, "up to three files");
  p.flag("--flag", t.flag, "a switch");
  p.option("--text", t.text, "S", "a string");
  p.option("--count", t.count, 1, 1000, "an integer");
  p.option("--seed", t.seed, "an unsigned");
  p.expert_section("expert");
  p.option("--ratio", t.ratio, between(0.0, 1.0), "a real");
  p.option("--voxel", t.voxel, off_or(1e-4, 1e3), "a float");
  p.option("--range", t.range, between(-10, 10), "a pair");
  p.section("more");
  p.choice("--mode", t.mode, {"a", "b"}, "a choice");
  p.list("--ints", t.ints, -5, 5, "ints");
  p.list("--reals", t.reals, positive(1e6), "reals");
  p.list("--names", t.names, "A,B", "names");
  p.repeated("--add", t.repeated, "X", "repeatable");
}

}  // namespace spherenet::fuzz
