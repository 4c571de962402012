// SPDX-License-Identifier: BSD-3-Clause
#include "cli_args.hpp"

#include <spherenet/registration/registrar.hpp>

#include <spherenet/util/paths.hpp>
#include <spherenet/util/text.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

#include <unistd.h>

#ifndef SPHERENET_VERSION
#define SPHERENET_VERSION "unknown"
#endif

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

template <typename T>
bool accepted(T v, const Bounds& b) {
  return std::isfinite(v) && within(static_cast<double>(v), b);
}

// A switch's value: "true" when given bare, or what a config file says (true/false, on/off, 1/0, ...).
bool switch_value(const std::string& name, const std::string& text) {
  try {
    return CLI::detail::to_flag_value(text) > 0;
  } catch (const std::exception&) {
    throw InputError(name + ": " + printable(text) + " is not true or false");
  }
}

// As the parser before CLI11 told them apart: "-5" and "-.5" are values, "-x" and "--x" are flags.
bool looks_like_flag(const std::string& a) {
  return a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) && a[1] != '.';
}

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

namespace {

// The apps' help layout: "usage: APP SYNOPSIS", the about text, the sections, the epilog.
class HelpFormatter : public CLI::Formatter {
 public:
  explicit HelpFormatter(std::string usage) : usage_(std::move(usage)) { column_width(28); }
  std::string make_help(const CLI::App* app, std::string, CLI::AppFormatMode mode) const override {
    std::string text = "usage: " + usage_ + "\n\n" + app->get_description() + "\n\n" + make_groups(app, mode);
    const std::string footer = app->get_footer();
    if (!footer.empty()) text += "\n" + footer;
    if (footer.empty() || footer.back() != '\n') text += "\n";
    return text;
  }
  // make_groups() puts one blank line between groups.
  std::string make_group(std::string group, bool, std::vector<const CLI::Option*> options) const override {
    std::string text = group + ":\n";
    for (const CLI::Option* o : options) text += make_option(o, false);
    return text;
  }

 private:
  std::string usage_;
};

// A text value for the config file, quoted so that CLI11's reader gives it back unchanged.
std::string config_quoted(const std::string& flag, const std::string& value) {
  // The reader cuts a value at '#' (its comment mark), even inside quotes, and reads one line.
  if (value.find_first_of("#\n\r") != std::string::npos)
    throw InputError("--write-config: the value of " + flag + " (" + printable(value) +
                     ") cannot be written to a config file ('#' or a line break)");
  if (value.find('"') == std::string::npos) return "\"" + value + "\"";
  if (value.find('\'') == std::string::npos) return "'" + value + "'";
  throw InputError("--write-config: the value of " + flag + " has both kinds of quotes");
}

// Shortest text that reads back as the same number (the help's 6 digits would round).
template <typename T>
std::string exact_text(T v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, result.ptr);
}

template <typename T>
std::string joined(const std::vector<T>& values, const std::function<std::string(const T&)>& text) {
  std::string out;
  for (const auto& v : values) out += (out.empty() ? "" : ",") + text(v);
  return out;
}

// CLI11's own error texts, in the style of ours where they name something we can name better.
std::string parse_error_text(const CLI::ParseError& e, const std::string& config_file) {
  std::string what = e.what();  // not const: returned by value below
  const std::string extras = "INI was not able to parse ";
  if (what.rfind(extras, 0) == 0) {
    std::string key = what.substr(extras.size());
    // CLI11 reads "[name]" as a section ("name.++"); the apps' settings have none.
    if (key.size() > 3 && key.compare(key.size() - 3, 3, ".++") == 0)
      return "--config " + printable(config_file) + ": unexpected section [" + key.substr(0, key.size() - 3) +
             "] (the settings are plain 'name = value' lines)";
    return "--config " + printable(config_file) + ": unknown key " + printable(key) +
           " (keys are the long flag names without '--', see --help-all)";
  }
  if (dynamic_cast<const CLI::FileError*>(&e) != nullptr) return "--config: " + what;
  return what;
}

}  // namespace

struct Parser::Impl {
  CLI::App app;
  std::string group = "options";
  bool expert = false;                                             // declarations go to the hidden group
  std::vector<std::pair<CLI::Option*, std::string>> expert_flags;  // and the title --help-all shows
  std::map<std::string, CLI::Option*> options;
  CLI::Option* config = nullptr;
  bool finished = false;
};

Parser::Parser(std::string app, std::string synopsis, std::string about)
    : app_(std::move(app)), synopsis_(std::move(synopsis)), about_(std::move(about)), impl_(std::make_unique<Impl>()) {
  CLI::App& a = impl_->app;
  a.name(app_);
  a.description(about_);
  a.set_help_flag();     // declared last, in finish_declarations(), so that the app's own sections come first
  a.allow_extras(true);  // unknown flags and positionals are reported in our words (check_positionals)
  a.allow_config_extras(CLI::config_extras_mode::error);
  a.formatter(std::make_shared<HelpFormatter>(app_ + " " + synopsis_));
}

// An app that has not called write_config_if_requested() yet says so rather than ignore the flag.
Parser::~Parser() {
  if (parsed_ && !write_config_path_.empty() && !config_written_)
    std::cerr << app_ << ": warning: --write-config " << printable(write_config_path_)
              << " was not written (this app does not write its settings yet)\n";
}

void Parser::section(const std::string& title) {
  impl_->group = title;
  impl_->expert = false;
}

void Parser::expert_section(const std::string& title) {
  impl_->group = title;
  impl_->expert = true;
}

void Parser::add(Flag flag) {
  if (impl_->options.count(flag.name)) throw std::logic_error("flag " + flag.name + " declared twice");
  std::string tail = flag.repeatable ? " (repeatable)" : "";
  if (flag.takes_value && !flag.default_text.empty()) tail += " [" + flag.default_text + "]";
  if (!flag.range_text.empty()) tail += " range " + flag.range_text;
  CLI::Option* o = flag.takes_value ? impl_->app.add_option(flag.name) : impl_->app.add_flag(flag.name);
  o->description(flag.help + tail);
  if (flag.takes_value) o->option_text(flag.metavar)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  // An empty group name hides a flag from --help; --help-all gives it its title back.
  o->group(impl_->expert ? "" : impl_->group);
  if (impl_->expert) impl_->expert_flags.emplace_back(o, impl_->group);
  impl_->options[flag.name] = o;
  flags_.push_back(std::move(flag));
}

void Parser::flag(const std::string& name, bool& target, const std::string& help) {
  add({name, "", help, "", "", false, [&target, name](const std::string& v) { target = switch_value(name, v); },
       [&target] { return std::string(target ? "true" : "false"); }});
}

void Parser::option(const std::string& name, std::string& target, const std::string& metavar, const std::string& help) {
  add({name, metavar, help, target, "", true, [&target](const std::string& v) { target = v; },
       // An empty value is written only where it is not the default: an app may treat a given flag as set.
       [&target, name, unset = target.empty()] {
         return target.empty() && unset ? std::string() : config_quoted(name, target);
       }});
}

void Parser::option(const std::string& name, int& target, long long lo, long long hi, const std::string& help) {
  add({name, "N", help, std::to_string(target), "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]", true,
       [&target, name, lo, hi](const std::string& v) { target = static_cast<int>(parse_integer(name, v, lo, hi)); },
       [&target, lo, hi] { return target < lo || target > hi ? std::string() : std::to_string(target); }});
}

void Parser::option(const std::string& name, std::uint64_t& target, const std::string& help) {
  add({name, "N", help, std::to_string(target), "", true,
       [&target, name](const std::string& v) { target = parse_unsigned(name, v); },
       [&target] { return std::to_string(target); }});
}

void Parser::option(const std::string& name, double& target, const Bounds& bounds, const std::string& help) {
  add({name, "X", help, number_text(target), bounds_text(bounds), true,
       [&target, name, bounds](const std::string& v) { target = parse_real(name, v, bounds); },
       [&target, bounds] { return accepted(target, bounds) ? exact_text(target) : std::string(); }});
}

void Parser::option(const std::string& name, float& target, const Bounds& bounds, const std::string& help) {
  add({name, "X", help, number_text(target), bounds_text(bounds), true,
       [&target, name, bounds](const std::string& v) { target = static_cast<float>(parse_real(name, v, bounds)); },
       [&target, bounds] { return accepted(target, bounds) ? exact_text(target) : std::string(); }});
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
       },
       [&target, name, bounds] {
         if (!accepted(target.first, bounds) || !accepted(target.second, bounds) || target.first > target.second)
           return std::string();
         return config_quoted(name, exact_text(target.first) + "," + exact_text(target.second));
       }});
}

void Parser::choice(const std::string& name, std::string& target, const std::vector<std::string>& choices,
                    const std::string& help) {
  std::string names;
  for (const auto& c : choices) names += (names.empty() ? "" : "|") + c;
  const auto known = [choices](const std::string& v) {
    return std::find(choices.begin(), choices.end(), v) != choices.end();
  };
  add({name, names, help, target, "", true,
       [&target, name, names, known](const std::string& v) {
         if (!known(v)) throw InputError(name + ": " + printable(v) + " is not one of " + names);
         target = v;
       },
       [&target, name, known] { return known(target) ? config_quoted(name, target) : std::string(); }});
}

void Parser::list(const std::string& name, std::vector<int>& target, long long lo, long long hi,
                  const std::string& help) {
  const std::function<std::string(const int&)> text = [](const int& v) { return std::to_string(v); };
  add({name, "N,N,...", help, joined(target, text), "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]", true,
       [&target, name, lo, hi](const std::string& v) {
         target.clear();
         for (const auto& item : split_list(v)) target.push_back(static_cast<int>(parse_integer(name, item, lo, hi)));
         if (target.empty()) throw InputError(name + ": empty list");
       },
       [&target, name, text] { return target.empty() ? std::string() : config_quoted(name, joined(target, text)); },
       false, true});
}

void Parser::list(const std::string& name, std::vector<double>& target, const Bounds& bounds, const std::string& help) {
  const std::function<std::string(const double&)> help_text = [](const double& v) { return number_text(v); };
  const std::function<std::string(const double&)> text = [](const double& v) { return exact_text(v); };
  add({name, "X,X,...", help, joined(target, help_text), bounds_text(bounds), true,
       [&target, name, bounds](const std::string& v) {
         target.clear();
         for (const auto& item : split_list(v)) target.push_back(parse_real(name, item, bounds));
         if (target.empty()) throw InputError(name + ": empty list");
       },
       [&target, name, text] { return target.empty() ? std::string() : config_quoted(name, joined(target, text)); },
       false, true});
}

void Parser::list(const std::string& name, std::vector<std::string>& target, const std::string& metavar,
                  const std::string& help) {
  const std::function<std::string(const std::string&)> text = [](const std::string& v) { return v; };
  add({name, metavar, help, joined(target, text), "", true,
       [&target, name](const std::string& v) {
         target = split_list(v);
         if (target.empty()) throw InputError(name + ": empty list");
       },
       [&target, name, text] { return target.empty() ? std::string() : config_quoted(name, joined(target, text)); },
       false, true});
}

void Parser::repeated(const std::string& name, std::vector<std::string>& target, const std::string& metavar,
                      const std::string& help) {
  add({name, metavar, help, "", "", true, [&target](const std::string& v) { target.push_back(v); },
       [&target, name, defaults = target.size()] {  // reading appends to the defaults again
         std::string array;
         for (std::size_t i = defaults; i < target.size(); ++i)
           array += (array.empty() ? "[" : ", ") + config_quoted(name, target[i]);
         return array.empty() ? array : array + "]";
       },
       true});
}

void Parser::reserved(const std::string& name, const std::string& metavar, const std::string& help) {
  add({name, metavar, help, "", "", true, [](const std::string&) {}, nullptr});
}

void Parser::positionals(std::vector<std::string>& target, std::size_t min, std::size_t max,
                         const std::string& metavar) {
  positional_ = &target;
  min_positional_ = min;
  max_positional_ = max;
  positional_metavar_ = metavar;
}

// After the app's own declarations, so that its sections come first in --help.
void Parser::finish_declarations() {
  if (impl_->finished) return;
  impl_->finished = true;
  CLI::App& a = impl_->app;
  const std::string group = "help and settings files";
  a.set_help_flag("-h,--help", "print this help and exit")->group(group);
  a.set_help_all_flag("--help-all", "print the help with the expert flags too and exit")->group(group);
  a.set_version_flag("--version", std::string(SPHERENET_VERSION), "print the version and exit")->group(group);
  impl_->config = a.set_config("--config", "",
                               "read flag values from FILE: 'name = value' lines, names are the long flag names "
                               "without '--' (flags given on the command line win)");
  impl_->config->option_text("FILE")->group(group);
  a.add_option("--write-config", write_config_path_,
               "write the run's settings (every flag's value) to FILE, in the format --config reads")
      ->option_text("FILE")
      ->configurable(false)
      ->group(group);
}

bool Parser::parse(int argc, const char* const* argv, std::ostream& out) {
  finish_declarations();
  // Help and version before anything else, even a bad --config file.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help" || a == "--help-all") {
      out << help(a == "--help-all");
      return false;
    }
    if (a == "--version") {
      out << app_ << " " << SPHERENET_VERSION << "\n";
      return false;
    }
  }
  try {
    impl_->app.parse(argc, argv);
  } catch (const CLI::Success&) {  // "--help=x" and the like: CLI11's spellings of the flags above
    out << help(false);
    return false;
  } catch (const CLI::ArgumentMismatch& e) {
    throw InputError(missing_value_text(e.what()));
  } catch (const CLI::ParseError& e) {
    const auto& files = impl_->config->results();
    throw InputError(parse_error_text(e, files.empty() ? "" : files.front()));
  }
  const auto extras = impl_->app.remaining();
  for (const auto& a : extras)
    if (looks_like_flag(a)) throw InputError("unknown flag " + printable(a) + " (see --help)");
  apply_values();
  check_positionals(extras);
  parsed_ = true;
  return true;
}

// In the order given on the command line (its first bad value is the one reported), then those from the
// config file.
void Parser::apply_values() {
  std::vector<const Flag*> order;
  for (const CLI::Option* o : impl_->app.parse_order())
    for (const Flag& f : flags_)
      if (impl_->options.at(f.name) == o && std::find(order.begin(), order.end(), &f) == order.end())
        order.push_back(&f);
  for (const Flag& f : flags_)
    if (given(f.name) && std::find(order.begin(), order.end(), &f) == order.end()) order.push_back(&f);
  for (const Flag* f : order) {
    const std::vector<std::string>& values = impl_->options.at(f->name)->results();
    if (values.empty()) continue;
    if (!f->takes_value || f->repeatable) {
      for (const auto& v : values) f->set(v);
    } else if (f->list) {
      // A config file may give a list as an array ([1, 2]); CLI11 hands over its items one by one.
      std::string text;
      for (const auto& v : values) text += (text.empty() ? "" : ",") + v;
      f->set(text);
    } else if (values.size() > 1) {
      const auto& order = impl_->app.parse_order();  // one entry per use on the command line
      if (std::count(order.begin(), order.end(), impl_->options.at(f->name)) > 1)
        throw InputError("flag " + f->name + " given twice");
      throw InputError("--config: " + f->name.substr(2) + " takes one value, not a list");
    } else {
      f->set(values.front());
    }
  }
}

void Parser::check_positionals(const std::vector<std::string>& positional) {
  if (positional_ == nullptr && !positional.empty())
    throw InputError("unexpected argument " + printable(positional.front()) + " (see --help)");
  if (positional_ != nullptr) {
    if (positional.size() < min_positional_ || positional.size() > max_positional_)
      throw InputError("expected " + positional_metavar_ + " (see --help)");
    *positional_ = positional;
  }
}

// CLI11 says "--out: 1 required DIR missing"; we say which flag lacks what.
std::string Parser::missing_value_text(const std::string& what) const {
  const std::string name = what.substr(0, what.find(':'));
  for (const Flag& f : flags_)
    if (f.name == name) return "flag " + name + " needs a value (" + f.metavar + ")";
  return name == "--config" || name == "--write-config" ? "flag " + name + " needs a value (FILE)" : what;
}

bool Parser::given(const std::string& name) const {
  const auto it = impl_->options.find(name);
  return it != impl_->options.end() && it->second->count() > 0;
}

std::string Parser::help(bool all) {
  finish_declarations();
  for (auto& [option, title] : impl_->expert_flags) option->group(all ? title : "");
  impl_->app.footer(epilog_);
  return impl_->app.help();
}

std::string Parser::config_text() const {
  std::string text = "# " + app_ + " " + SPHERENET_VERSION + " settings (read back with --config FILE)\n";
  for (const Flag& f : flags_) {
    const std::string value = f.config_value ? f.config_value() : "";
    if (!value.empty()) text += f.name.substr(2) + " = " + value + "\n";
  }
  return text;
}

void Parser::write_config_if_requested() {
  config_written_ = true;
  if (!write_config_path_.empty()) write_file(write_config_path_, config_text());
}

std::string peek_value(int argc, const char* const* argv, const std::string& name) {
  std::string config;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == name && i + 1 < argc) return argv[i + 1];
    if (a.rfind(name + "=", 0) == 0) return a.substr(name.size() + 1);
    if (a == "--config" && i + 1 < argc) config = argv[i + 1];
    if (a.rfind("--config=", 0) == 0) config = a.substr(9);
  }
  if (config.empty()) return "";
  try {
    for (const auto& item : CLI::ConfigTOML().from_file(config))
      if (item.parents.empty() && "--" + item.name == name && item.inputs.size() == 1) return item.inputs.front();
  } catch (const CLI::Error&) {
    // A missing or unreadable file: parse() reports it.
  }
  return "";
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
