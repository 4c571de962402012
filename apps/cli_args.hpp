#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// The one command-line layer of the apps. Every flag is declared once, bound to the variable it sets,
// with its type, accepted range and help text; --help is generated from the declarations (defaults are
// the bound variables' values at declaration time). Numbers are parsed over their full range and
// checked: "--keypoints 4294967297" or "--threshold inf" is an error naming the flag, never a silent
// wrap or a NaN. Errors are InputError; run_app() maps them to exit code 2 with the "<app>: " prefix.
// CLI11 does the tokenizing, --help / --help-all / --version and the --config file (TOML-style
// `key = value`, keys are the long flag names without "--"); every value, from either source, goes
// through the same checks.
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spherenet::cli {

/// Accepted values of a number: [lo, hi] (lo excluded if lo_exclusive), plus 0 if zero_allowed
/// (for "0 = off" settings).
struct Bounds {
  double lo = 0.0;
  double hi = 0.0;
  bool lo_exclusive = false;
  bool zero_allowed = false;
};
/// (0, hi]
inline Bounds positive(double hi) { return {0.0, hi, true, false}; }
/// [lo, hi]
inline Bounds between(double lo, double hi) { return {lo, hi, false, false}; }
/// {0} or [lo, hi]
inline Bounds off_or(double lo, double hi) { return {lo, hi, false, true}; }

/// Strict number parsing, shared by the flags and by list values. `what` names the source in errors.
long long parse_integer(const std::string& what, const std::string& text, long long lo, long long hi);
std::uint64_t parse_unsigned(const std::string& what, const std::string& text);
double parse_real(const std::string& what, const std::string& text, const Bounds& bounds);
/// "a,b,,c" -> {"a", "b", "c"}.
std::vector<std::string> split_list(const std::string& text);

class Parser {
 public:
  /// `synopsis`: the usage line after the app name; `about`: what the app does (a few lines).
  Parser(std::string app, std::string synopsis, std::string about);
  ~Parser();
  Parser(const Parser&) = delete;
  Parser& operator=(const Parser&) = delete;

  /// Starts a titled group of flags in --help.
  void section(const std::string& title);
  /// Starts a titled group of flags that plain --help leaves out and --help-all shows (tuning knobs).
  void expert_section(const std::string& title);
  /// Free text printed after the flags (exit codes, examples).
  void epilog(const std::string& text) { epilog_ = text; }

  void flag(const std::string& name, bool& target, const std::string& help);
  void option(const std::string& name, std::string& target, const std::string& metavar, const std::string& help);
  void option(const std::string& name, int& target, long long lo, long long hi, const std::string& help);
  void option(const std::string& name, std::uint64_t& target, const std::string& help);
  void option(const std::string& name, double& target, const Bounds& bounds, const std::string& help);
  void option(const std::string& name, float& target, const Bounds& bounds, const std::string& help);
  /// "MIN,MAX" with lo <= MIN <= MAX <= hi.
  void option(const std::string& name, std::pair<double, double>& target, const Bounds& bounds,
              const std::string& help);
  void choice(const std::string& name, std::string& target, const std::vector<std::string>& choices,
              const std::string& help);
  /// Comma-separated lists; a given flag replaces the default list.
  void list(const std::string& name, std::vector<int>& target, long long lo, long long hi, const std::string& help);
  void list(const std::string& name, std::vector<double>& target, const Bounds& bounds, const std::string& help);
  void list(const std::string& name, std::vector<std::string>& target, const std::string& metavar,
            const std::string& help);
  /// May be given several times; each value is appended.
  void repeated(const std::string& name, std::vector<std::string>& target, const std::string& metavar,
                const std::string& help);
  /// Declared but handled by the caller before parsing (e.g. a mode switch): accepted, value ignored.
  void reserved(const std::string& name, const std::string& metavar, const std::string& help);

  /// Positional arguments: between min and max of them (named in errors by `metavar`).
  void positionals(std::vector<std::string>& target, std::size_t min, std::size_t max, const std::string& metavar);

  /// Parses argv[1..] and the --config file, if one is named (the command line wins over it). Returns
  /// false when -h/--help, --help-all or --version was given (the text is then printed to `out`).
  /// Throws InputError for an unknown flag or config key, a missing or bad value, or a wrong number of
  /// positionals.
  bool parse(int argc, const char* const* argv, std::ostream& out);
  /// With --write-config FILE: writes every flag's current value to FILE in the format --config reads.
  /// Call it once the settings are final (after presets and other derived values are applied).
  /// Until an app calls it, a given --write-config is not written (the Parser warns when it is destroyed).
  void write_config_if_requested();
  /// Whether a flag was given on the command line or in the --config file.
  bool given(const std::string& name) const;
  /// Every flag's current value as a --config file (what --write-config writes).
  std::string config_text() const;
  /// The --help text (`all`: --help-all, with the expert sections).
  std::string help(bool all = false);
  const std::string& app() const { return app_; }

 private:
  struct Flag {
    std::string name, metavar, help, default_text, range_text;
    bool takes_value = true;
    std::function<void(const std::string&)> set;
    std::function<std::string()> config_value;  // the current value as a config-file value ("": not written)
    bool repeatable = false;                    // may be given more than once
    bool list = false;                          // one comma-separated value
  };
  struct Impl;
  void add(Flag flag);
  void finish_declarations();
  void apply_values();
  void check_positionals(const std::vector<std::string>& positional);
  std::string missing_value_text(const std::string& what) const;

  std::string app_, synopsis_, about_, epilog_;
  std::unique_ptr<Impl> impl_;
  std::vector<Flag> flags_;  // in declaration order
  std::string write_config_path_;
  bool parsed_ = false, config_written_ = false;
  std::vector<std::string>* positional_ = nullptr;
  std::size_t min_positional_ = 0, max_positional_ = 0;
  std::string positional_metavar_;
};

/// The value of `name` (e.g. "--mode") as parse() will see it, before parsing: from "name VALUE" or
/// "name=VALUE" in argv, else from the --config file's key; "" if neither sets it. For apps whose flag set
/// depends on a mode.
std::string peek_value(int argc, const char* const* argv, const std::string& name);

/// Runs an app's body and maps what escapes to exit codes, with one message prefix for all apps:
/// InputError (the user's to fix) -> "<app>: error: ..." and 2, anything else ->
/// "<app>: internal error: ..." and 1.
int run_app(const std::string& app, const std::function<int()>& body);

}  // namespace spherenet::cli

namespace spherenet::cli {

/// Fails now (InputError) if `path` cannot be written later: a missing or read-only folder, an existing
/// file without write permission, a directory. Call it before the slow part of a run.
void check_writable(const std::string& path, const std::string& flag);

/// Writes `content` to `path` with every write and the close checked (a full disk is an InputError). A
/// regular file goes to a temporary beside it first and is renamed into place, so an existing file is
/// never left half-written; devices and pipes (/dev/stdout, /dev/full) are written directly.
void write_file(const std::string& path, const std::string& content);

/// As write_file, for writers that take a path (e.g. save_ply): `write` writes the temporary.
void write_file_with(const std::string& path, const std::function<void(const std::string& temporary)>& write);

}  // namespace spherenet::cli

namespace spherenet::cli {

/// Part `index` of `count` of a job array, from "K/N" (0 <= K < N <= 1000000), as in
/// `--shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`.
struct ShardOf {
  int index = 0;
  int count = 1;
};
/// Parses "K/N"; throws InputError naming `what` for garbage, N = 0, K >= N or numbers out of range.
ShardOf parse_shard(const std::string& what, const std::string& text);

}  // namespace spherenet::cli

namespace spherenet::cli {

/// --front-end reference|fast (the SCNN patch front end, spheroid_generator.hpp) into `value`;
/// front_end_of() turns the parsed value into the enum.
void declare_front_end_flag(Parser& p, std::string& value);
FrontEnd front_end_of(const std::string& value);
std::string front_end_name(FrontEnd front_end);

}  // namespace spherenet::cli
