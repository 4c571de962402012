// SPDX-License-Identifier: BSD-3-Clause
#include "cli_args.hpp"

#include <spherenet/registration/registrar.hpp>

#include <spherenet/util/paths.hpp>
#include <spherenet/util/text.hpp>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>

#include <unistd.h>

namespace spherenet::cli {
namespace {

std::string number_text(double v) {
  std::ostringstream os;
  os << std::setprecision(6) << v;
  return os.str();
}

std::string bounds_text(const Bounds& b) {
  std::string s = (b.lo_exclusive ? "(" : "[") + number_text(b.lo) + ", " + number_text(b.hi) + "]";
  return b.zero_allowed ? "0 or " + s : s;
}

bool within(double v, const Bounds& b) {
  if (b.zero_allowed && v == 0.0) return true;
  return (b.lo_exclusive ? v > b.lo : v >= b.lo) && v <= b.hi;
}

// A user's value in quotes, safe to print (control and non-ASCII bytes escaped, long values cut).
std::string printable(const std::string& text) { return "'" + spherenet::printable(text, 80) + "'"; }

}  // namespace

long long parse_integer(const std::string& what, const std::string& text, long long lo, long long hi) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end == text.c_str() || *end != '\0')
    throw InputError(what + ": " + printable(text) + " is not an integer");
  if (errno == ERANGE || v < lo || v > hi)
    throw InputError(what + ": " + printable(text) + " is out of range [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  return v;
}

std::uint64_t parse_unsigned(const std::string& what, const std::string& text) {
  errno = 0;
  char* end = nullptr;
  // strtoull accepts "-1" (as 2^64 - 1) and leading spaces: only plain digits are a non-negative integer.
  const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
  const unsigned long long v = digits ? std::strtoull(text.c_str(), &end, 10) : 0;
  if (!digits || *end != '\0') throw InputError(what + ": " + printable(text) + " is not a non-negative integer");
  if (errno == ERANGE) throw InputError(what + ": " + printable(text) + " does not fit in 64 bits");
  return static_cast<std::uint64_t>(v);
}

double parse_real(const std::string& what, const std::string& text, const Bounds& bounds) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == text.c_str() || *end != '\0')
    throw InputError(what + ": " + printable(text) + " is not a number");
  if (!std::isfinite(v)) throw InputError(what + ": " + printable(text) + " is not a finite number");
  if (!within(v, bounds)) throw InputError(what + ": " + printable(text) + " is out of range " + bounds_text(bounds));
  return v;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream is(text);
  while (std::getline(is, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

Parser::Parser(std::string app, std::string synopsis, std::string about)
    : app_(std::move(app)), synopsis_(std::move(synopsis)), about_(std::move(about)) {
  sections_.emplace_back("", std::vector<std::string>{});
}

void Parser::section(const std::string& title) { sections_.emplace_back(title, std::vector<std::string>{}); }

void Parser::add(Flag flag) {
  if (flags_.count(flag.name)) throw std::logic_error("flag " + flag.name + " declared twice");
  sections_.back().second.push_back(flag.name);
  flags_[flag.name] = std::move(flag);
}

void Parser::flag(const std::string& name, bool& target, const std::string& help) {
  add({name, "", help, "", "", false, [&target](const std::string&) { target = true; }});
}

void Parser::option(const std::string& name, std::string& target, const std::string& metavar, const std::string& help) {
  add({name, metavar, help, target, "", true, [&target](const std::string& v) { target = v; }});
}

void Parser::option(const std::string& name, int& target, long long lo, long long hi, const std::string& help) {
  add({name, "N", help, std::to_string(target), "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]", true,
       [&target, name, lo, hi](const std::string& v) { target = static_cast<int>(parse_integer(name, v, lo, hi)); }});
}

void Parser::option(const std::string& name, std::uint64_t& target, const std::string& help) {
  add({name, "N", help, std::to_string(target), "", true,
       [&target, name](const std::string& v) { target = parse_unsigned(name, v); }});
}

void Parser::option(const std::string& name, double& target, const Bounds& bounds, const std::string& help) {
  add({name, "X", help, number_text(target), bounds_text(bounds), true,
       [&target, name, bounds](const std::string& v) { target = parse_real(name, v, bounds); }});
}

void Parser::option(const std::string& name, float& target, const Bounds& bounds, const std::string& help) {
  add({name, "X", help, number_text(target), bounds_text(bounds), true,
       [&target, name, bounds](const std::string& v) { target = static_cast<float>(parse_real(name, v, bounds)); }});
}

void Parser::option(const std::string& name, std::pair<double, double>& target, const Bounds& bounds,
                    const std::string& help) {
  add({name, "MIN,MAX", help, number_text(target.first) + "," + number_text(target.second), bounds_text(bounds), true,
       [&target, name, bounds](const std::string& v) {
         const auto comma = v.find(',');
         if (comma == std::string::npos) throw InputError(name + ": expected MIN,MAX, got " + printable(v));
         const double lo = parse_real(name, v.substr(0, comma), bounds);
         const double hi = parse_real(name, v.substr(comma + 1), bounds);
         if (lo > hi) throw InputError(name + ": MIN " + number_text(lo) + " is above MAX " + number_text(hi));
         target = {lo, hi};
       }});
}

void Parser::choice(const std::string& name, std::string& target, const std::vector<std::string>& choices,
                    const std::string& help) {
  std::string names;
  for (const auto& c : choices) names += (names.empty() ? "" : "|") + c;
  add({name, names, help, target, "", true, [&target, name, choices, names](const std::string& v) {
         for (const auto& c : choices)
           if (v == c) {
             target = v;
             return;
           }
         throw InputError(name + ": " + printable(v) + " is not one of " + names);
       }});
}

void Parser::list(const std::string& name, std::vector<int>& target, long long lo, long long hi,
                  const std::string& help) {
  std::string def;
  for (int v : target) def += (def.empty() ? "" : ",") + std::to_string(v);
  add({name, "N,N,...", help, def, "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]", true,
       [&target, name, lo, hi](const std::string& v) {
         target.clear();
         for (const auto& item : split_list(v)) target.push_back(static_cast<int>(parse_integer(name, item, lo, hi)));
         if (target.empty()) throw InputError(name + ": empty list");
       }});
}

void Parser::list(const std::string& name, std::vector<double>& target, const Bounds& bounds, const std::string& help) {
  std::string def;
  for (double v : target) def += (def.empty() ? "" : ",") + number_text(v);
  add({name, "X,X,...", help, def, bounds_text(bounds), true, [&target, name, bounds](const std::string& v) {
         target.clear();
         for (const auto& item : split_list(v)) target.push_back(parse_real(name, item, bounds));
         if (target.empty()) throw InputError(name + ": empty list");
       }});
}

void Parser::list(const std::string& name, std::vector<std::string>& target, const std::string& metavar,
                  const std::string& help) {
  std::string def;
  for (const auto& v : target) def += (def.empty() ? "" : ",") + v;
  add({name, metavar, help, def, "", true, [&target, name](const std::string& v) {
         target = split_list(v);
         if (target.empty()) throw InputError(name + ": empty list");
       }});
}

void Parser::repeated(const std::string& name, std::vector<std::string>& target, const std::string& metavar,
                      const std::string& help) {
  add({name, metavar, help, "", "", true, [&target](const std::string& v) { target.push_back(v); }, true});
}

void Parser::reserved(const std::string& name, const std::string& metavar, const std::string& help) {
  add({name, metavar, help, "", "", true, [](const std::string&) {}});
}

void Parser::positionals(std::vector<std::string>& target, std::size_t min, std::size_t max,
                         const std::string& metavar) {
  positional_ = &target;
  min_positional_ = min;
  max_positional_ = max;
  positional_metavar_ = metavar;
}

bool Parser::parse(int argc, const char* const* argv, std::ostream& out) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "-h" || std::string(argv[i]) == "--help") {
      out << help();
      return false;
    }
  }
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.size() > 1 && a[0] == '-' &&
        !(a.size() > 1 && (std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.'))) {
      const auto it = flags_.find(a);
      if (it == flags_.end()) throw InputError("unknown flag " + printable(a) + " (see --help)");
      const Flag& f = it->second;
      if (f.takes_value && given_.count(a) && !f.repeatable) throw InputError("flag " + a + " given twice");
      ++given_[a];
      if (!f.takes_value) {
        f.set("");
        continue;
      }
      if (i + 1 >= argc) throw InputError("flag " + a + " needs a value (" + f.metavar + ")");
      f.set(argv[++i]);
    } else {
      positional.push_back(a);
    }
  }
  if (positional_ == nullptr && !positional.empty())
    throw InputError("unexpected argument " + printable(positional.front()) + " (see --help)");
  if (positional_ != nullptr) {
    if (positional.size() < min_positional_ || positional.size() > max_positional_)
      throw InputError("expected " + positional_metavar_ + " (see --help)");
    *positional_ = positional;
  }
  return true;
}

std::string Parser::help() const {
  std::ostringstream os;
  os << "usage: " << app_ << " " << synopsis_ << "\n\n" << about_ << "\n";
  for (const auto& [title, names] : sections_) {
    if (names.empty()) continue;
    os << "\n" << (title.empty() ? "options" : title) << ":\n";
    for (const auto& name : names) {
      const Flag& f = flags_.at(name);
      std::string head = "  " + f.name + (f.metavar.empty() ? "" : " " + f.metavar);
      if (head.size() < 28)
        head.resize(28, ' ');
      else
        head += "\n" + std::string(28, ' ');
      std::string tail = f.repeatable ? " (repeatable)" : "";
      if (f.takes_value && !f.default_text.empty()) tail += " [" + f.default_text + "]";
      if (!f.range_text.empty()) tail += " range " + f.range_text;
      os << head << f.help << tail << "\n";
    }
  }
  if (!epilog_.empty()) os << "\n" << epilog_;
  if (epilog_.empty() || epilog_.back() != '\n') os << "\n";
  return os.str();
}

int run_app(const std::string& app, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << app << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << app << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace spherenet::cli

namespace spherenet::cli {

void check_writable(const std::string& path, const std::string& flag) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty()) throw InputError(flag + ": empty path");
  if (fs::is_directory(path, ec)) throw InputError(flag + " '" + path + "' is a directory");
  if (fs::exists(path, ec)) {
    // Appending creates nothing and truncates nothing: the file stays as it is until the result is ready.
    std::ofstream probe(path, std::ios::app | std::ios::binary);
    if (!probe) throw InputError(flag + " '" + path + "' is not writable");
    return;
  }
  // Probe with the temporary that write_file() will use.
  if (!can_create_file(path + ".tmp" + std::to_string(::getpid())))
    throw InputError(flag + " '" + path + "' cannot be created (missing or read-only folder?)");
}

void write_file_with(const std::string& path, const std::function<void(const std::string& temporary)>& write) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool special = fs::exists(path, ec) && !fs::is_regular_file(path, ec);
  if (special) {
    write(path);
    return;
  }
  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  try {
    write(temporary);
  } catch (...) {
    fs::remove(temporary, ec);
    throw;
  }
  fs::rename(temporary, path, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw InputError("cannot write '" + path + "': " + ec.message());
  }
}

void write_file(const std::string& path, const std::string& content) {
  write_file_with(path, [&](const std::string& target) {
    std::ofstream os(target, std::ios::binary);
    if (!os) throw InputError("cannot write '" + target + "'");
    os << content;
    os.close();  // buffered data reaches the disk (or fails: ENOSPC) here
    if (!os) throw InputError("failed writing '" + path + "' (disk full or I/O error)");
  });
}

}  // namespace spherenet::cli

namespace spherenet::cli {

ShardOf parse_shard(const std::string& what, const std::string& text) {
  const auto slash = text.find('/');
  const auto digits = [](const std::string& s) {
    return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
  };
  const std::string k = slash == std::string::npos ? "" : text.substr(0, slash);
  const std::string n = slash == std::string::npos ? "" : text.substr(slash + 1);
  if (!digits(k) || !digits(n))
    throw InputError(what + ": " + printable(text) + " is not K/N (part K of N parts, 0 <= K < N, e.g. 0/4)");
  if (k.size() > 7 || n.size() > 7) throw InputError(what + ": " + printable(text) + ": N must be in [1, 1000000]");
  ShardOf s;
  s.index = std::stoi(k);
  s.count = std::stoi(n);
  if (s.count < 1 || s.count > 1000000) throw InputError(what + ": " + printable(text) + ": N must be in [1, 1000000]");
  if (s.index >= s.count)
    throw InputError(what + ": " + printable(text) + ": K must be below N (parts are numbered 0 to N-1)");
  return s;
}

}  // namespace spherenet::cli

namespace spherenet::cli {

void declare_front_end_flag(Parser& p, std::string& value) {
  p.choice("--front-end", value, {"reference", "fast"},
           "SCNN patch front end: reference = kd-tree search, mt19937 sampling, libm angles (the grids of v0.1); "
           "fast = cell-grid search, SplitMix64 sampling, polynomial angles (same rules, another random sample; "
           "as fast on a quiet machine, 2x faster on a loaded one: README \"Speed\")");
}

FrontEnd front_end_of(const std::string& value) { return value == "fast" ? FrontEnd::Fast : FrontEnd::Reference; }
std::string front_end_name(FrontEnd front_end) { return front_end == FrontEnd::Fast ? "fast" : "reference"; }

}  // namespace spherenet::cli
