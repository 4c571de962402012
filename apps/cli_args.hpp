#pragma once
// A tiny flag parser shared by the apps: "--name value" and boolean "--name" flags, positional
// arguments, and errors that say which flag was wrong. Header-only; apps are small.
#include <spherenet/types.hpp>

#include <cstdlib>
#include <exception>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace spherenet::cli {

class Args {
 public:
  /// `value_flags` take a value, `bool_flags` do not; anything else starting with "--" is an error.
  Args(int argc, char** argv, const std::set<std::string>& value_flags, const std::set<std::string>& bool_flags) {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "-h" || a == "--help") {
        help_ = true;
      } else if (a.rfind("--", 0) == 0) {
        if (bool_flags.count(a)) {
          flags_.insert(a);
        } else if (value_flags.count(a)) {
          if (i + 1 >= argc) throw InputError("flag " + a + " needs a value");
          values_[a] = argv[++i];
        } else {
          throw InputError("unknown flag " + a + " (see --help)");
        }
      } else {
        positional_.push_back(a);
      }
    }
  }

  bool help() const { return help_; }
  bool has(const std::string& flag) const { return flags_.count(flag) || values_.count(flag); }
  const std::vector<std::string>& positional() const { return positional_; }

  std::string get(const std::string& flag, const std::string& fallback) const {
    const auto it = values_.find(flag);
    return it == values_.end() ? fallback : it->second;
  }
  double get_double(const std::string& flag, double fallback) const {
    const auto it = values_.find(flag);
    if (it == values_.end()) return fallback;
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    if (end == it->second.c_str() || *end != '\0') throw InputError(flag + ": '" + it->second + "' is not a number");
    return v;
  }
  long get_int(const std::string& flag, long fallback) const {
    const auto it = values_.find(flag);
    if (it == values_.end()) return fallback;
    char* end = nullptr;
    const long v = std::strtol(it->second.c_str(), &end, 10);
    if (end == it->second.c_str() || *end != '\0') throw InputError(flag + ": '" + it->second + "' is not an integer");
    return v;
  }

 private:
  bool help_ = false;
  std::set<std::string> flags_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

/// "a,b,,c" -> {"a", "b", "c"}: comma-separated flag values.
inline std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = s.find(',', start);
    const std::string item = s.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!item.empty()) out.push_back(item);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

/// Runs an app's body and maps escaping exceptions to exit codes: InputError (the user's to fix)
/// -> `bad_input`, anything else -> `internal`, each with a one-line message on stderr.
template <typename Body>
int guarded_main(const char* app, Body&& body, int bad_input = 2, int internal = 1) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << app << ": error: " << e.what() << "\n";
    return bad_input;
  } catch (const std::exception& e) {
    std::cerr << app << ": internal error: " << e.what() << "\n";
    return internal;
  }
}

}  // namespace spherenet::cli
