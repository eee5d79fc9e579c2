// engram-benchmark-lcd: time of Rtabmap::process() per frame, and of each of its stages,
// against the number of nodes in the working memory. Real images, transformed per pass so that
// each pass looks like new places (see transformForPass and README.md). The run is in
// lcd_benchmark.cpp; this file is the command line.
#include <engram/core/errors.hpp>
#include <engram/options_io.hpp>

#include "command_line.hpp"
#include "lcd_benchmark.hpp"
#include "realtime_allocator.hpp"

#include <cstdio>
#include <exception>
#include <string>

namespace {

using engram_tools::UsageError;
using lcd_benchmark::Arguments;

Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app(
      "Time of Rtabmap::process() per frame and per stage against the working memory's "
      "size, on real images transformed per pass.",
      "engram-benchmark-lcd");
  engram_tools::configureApp(app);
  std::string csv_path;
  app.add_option("FOLDER", arguments.path, "a folder of images, natural order");
  app.add_option("--passes", arguments.passes,
                 "passes over the images, pass k transformed (default 10)")
      ->type_name("N")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--bucket", arguments.bucket,
                 "WM-size bucket width of the table, nodes (default 100)")
      ->type_name("N")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--csv", csv_path, "write one row per frame to FILE")->type_name("FILE");
  const engram_tools::MappingOptionFlags mapping(app);
  engram_tools::parseOrExit(app, argc, argv);
  if (!csv_path.empty()) arguments.csv_path = csv_path;
  arguments.print_options = mapping.printOptionsRequested();
  arguments.options = mapping.resolve();
  if (arguments.path.empty() && !arguments.print_options) throw UsageError("missing FOLDER");
  return arguments;
}

}  // namespace

int main(int argc, char** argv) {
  engram_examples::keepFreedMemoryForReuse();
  try {
    const Arguments arguments = parseArguments(argc, argv);
    if (arguments.print_options) {
      std::fputs(engram::formatOptions(arguments.options).c_str(), stdout);
      return 0;
    }
    lcd_benchmark::run(arguments);
    return 0;
  } catch (const UsageError& error) {
    std::fprintf(stderr,
                 "engram-benchmark-lcd: %s\nrun 'engram-benchmark-lcd --help' for the usage\n",
                 error.what());
    return engram_tools::kExitUsageError;
  } catch (const engram::ParseError& error) {  // a malformed --config file
    std::fprintf(stderr, "engram-benchmark-lcd: %s\n", error.what());
    return engram_tools::kExitUsageError;
  } catch (const engram::InvalidOptionsError& error) {
    std::fprintf(stderr, "engram-benchmark-lcd: invalid options: %s\n", error.what());
    return engram_tools::kExitUsageError;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-benchmark-lcd: %s\n", error.what());
    return 1;
  }
}
