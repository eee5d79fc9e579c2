#include "command_line.hpp"

#include <engram/core/options.hpp>
#include <engram/options_io.hpp>

#include <cstdio>
#include <cstdlib>
#include <iostream>

namespace engram_tools {
namespace {

const CLI::App& rootOf(const CLI::App& app) {
  const CLI::App* root = &app;
  while (root->get_parent() != nullptr) root = root->get_parent();
  return *root;
}

}  // namespace

void configureApp(CLI::App& app) {
  app.allow_extras(false);
  // Long help lines (the option table's descriptions) read better unwrapped than cut short.
  app.get_formatter()->column_width(32);
}

[[noreturn]] void exitWithUsageError(const CLI::App& app, const std::string& problem) {
  const std::string& tool = rootOf(app).get_name();
  std::fprintf(stderr, "%s: %s\nrun '%s --help' for the usage\n", tool.c_str(), problem.c_str(),
               tool.c_str());
  std::exit(kExitUsageError);
}

void parseOrExit(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& help) {
    std::exit(app.exit(help));  // the selected subcommand's help, on stdout
  } catch (const CLI::CallForAllHelp& help) {
    std::exit(app.exit(help));
  } catch (const CLI::ExtrasError& error) {
    // CLI11's "The following arguments were not expected: ..." names the arguments; say which
    // kind they are so that a misspelt flag reads as one.
    exitWithUsageError(app, std::string("unknown option or extra argument: ") + error.what());
  } catch (const CLI::ParseError& error) {
    exitWithUsageError(app, error.what());
  }
}

void rejectUnknownSubcommand(CLI::App& app, int argc, char** argv, const std::string& kind) {
  if (argc < 2 || argv[1][0] == '-') return;
  std::string names;
  for (const CLI::App* command : app.get_subcommands([](CLI::App*) { return true; })) {
    if (command->get_name() == argv[1]) return;
    names += (names.empty() ? "" : ", ") + command->get_name();
  }
  exitWithUsageError(app, "unknown " + kind + " '" + argv[1] + "' (" + names + ")");
}

MappingOptionFlags::MappingOptionFlags(CLI::App& app, const std::vector<Alias>& aliases,
                                       bool with_config_file)
    : app_(app) {
  const std::string group = "Mapping options (any option of --print-options)";
  const auto add = [&](const std::string& flag, const std::string& option,
                       const std::string& description, const std::string& type) {
    if (app.get_option_no_throw(flag) != nullptr) return;  // the tool's own flag wins
    CLI::Option* added = app.add_option(flag, description)
                             ->type_name(type)
                             ->group(group)
                             // Every occurrence is applied in command-line order (resolve()).
                             ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    option_of_flag_[added] = option;
  };
  for (const Alias& alias : aliases) {
    const std::optional<engram::OptionInfo> option = engram::findOption(alias.option);
    add(alias.flag, alias.option, alias.description, option ? option->type : "VALUE");
  }
  for (const engram::OptionInfo& option : engram::describeOptions()) {
    add(option.command_line_name, option.command_line_name,
        option.description + " [" + option.default_value + "]", option.type);
  }
  if (with_config_file) {
    app.add_option("--config", config_path_,
                   "read options from an INI file (see --print-options); the flags override it")
        ->type_name("FILE.ini")
        ->group(group);
  }
  app.add_flag("--print-options", print_options_, "print every option with its value and exit")
      ->group(group);
}

engram::RtabmapOptions MappingOptionFlags::resolve(engram::RtabmapOptions base) const {
  engram::RtabmapOptions options = std::move(base);
  if (!config_path_.empty()) options = engram::readOptionsIni(config_path_, options);
  // parse_order() lists one entry per occurrence; the k-th occurrence of a flag is its k-th
  // result.
  std::map<const CLI::Option*, std::size_t> occurrences;
  for (const CLI::Option* flag : app_.parse_order()) {
    const auto found = option_of_flag_.find(flag);
    if (found == option_of_flag_.end()) continue;
    const std::size_t index = occurrences[flag]++;
    const std::vector<std::string>& values = flag->results();
    if (index < values.size()) engram::setOption(options, found->second, values[index]);
  }
  engram::requireValid(options);
  return options;
}

}  // namespace engram_tools
