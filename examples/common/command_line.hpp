// The command line of the example tools: CLI11 with the conventions every tool shares (--help,
// exit code 2 on bad usage with the offending flag named), and the RtabmapOptions table as
// flags (--NAME VALUE, --config FILE.ini, --print-options). Tools only: the library's public
// interface knows nothing of CLI11.
#pragma once

#include <engram/rtabmap.hpp>

#include <CLI/CLI.hpp>

#include <map>
#include <set>
#include <string>
#include <vector>

namespace engram_tools {

/// Exit status of every tool for a command line it cannot run (unknown or misplaced option,
/// bad value, missing argument).
constexpr int kExitUsageError = 2;

/// Tool-specific usage problems found after parsing (e.g. "--db is required").
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A CLI11 app set up the way the tools share: named after the tool, unknown options refused,
/// help text printed on --help / -h.
void configureApp(CLI::App& app);

/// Parses the command line. --help prints the usage (of the subcommand when one is given) to
/// stdout and exits 0; a parse error prints "<tool>: <problem>" and the usage hint to stderr and
/// exits with kExitUsageError.
void parseOrExit(CLI::App& app, int argc, char** argv);

/// For tools with subcommands: when the first argument is neither an option nor one of `app`'s
/// subcommands, exits with "unknown <kind> 'NAME' (<the subcommands>)" (CLI11 alone would call
/// it an extra argument).
void rejectUnknownSubcommand(CLI::App& app, int argc, char** argv, const std::string& kind);

/// Prints "<tool>: <problem>" and the usage hint to stderr and exits with kExitUsageError.
[[noreturn]] void exitWithUsageError(const CLI::App& app, const std::string& problem);

/// Every option of RtabmapOptions as a flag named by its command-line name (options_io.hpp),
/// plus --config FILE.ini and --print-options. Options are resolved in the order the tools have
/// always used: the tool's base options, then the INI file, then each flag in command-line order
/// (so a later flag wins).
class MappingOptionFlags {
 public:
  /// A short flag of a tool that stands for one option ("--db" for "--database-path").
  struct Alias {
    std::string flag;
    std::string option;
    std::string description;
  };

  /// Adds the flags to `app`. Call it after the tool's own flags: a command-line name the tool
  /// already uses keeps the tool's meaning (engram-experiments' --time-limit-ms is the
  /// experiment's T, not memory.time_limit_ms), and such a name is skipped here.
  explicit MappingOptionFlags(CLI::App& app, const std::vector<Alias>& aliases = {},
                              bool with_config_file = true);

  /// The options after parsing: `base`, then --config, then the flags; validated
  /// (InvalidOptionsError, ParseError or IoError from the library otherwise).
  engram::RtabmapOptions resolve(engram::RtabmapOptions base = {}) const;

  /// --print-options was given: print formatOptions(resolve()) and exit.
  bool printOptionsRequested() const { return print_options_; }

 private:
  const CLI::App& app_;
  std::map<const CLI::Option*, std::string> option_of_flag_;  // flag -> setOption name
  std::string config_path_;
  bool print_options_ = false;
};

}  // namespace engram_tools
