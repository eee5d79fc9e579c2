// engram-lcd: appearance-based loop closure detection over a folder of images or a video,
// optionally scored against a ground-truth matrix. Usage in README.md and --help.
#include <engram/core/errors.hpp>
#include <engram/io/loop_closure_ground_truth.hpp>
#include <engram/options_io.hpp>

#include "command_line.hpp"
#include "lcd_run.hpp"
#include "realtime_allocator.hpp"

#include <cstdio>
#include <exception>
#include <optional>
#include <string>

namespace {

using lcd_tool::Arguments;
using engram_tools::UsageError;

constexpr int kExitIoError = 1;

// Options are applied in order: defaults, --config, then each --NAME VALUE.
Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("Appearance-based loop closure detection over a folder of images (natural order) "
               "or a video, optionally scored against a ground-truth matrix.",
               "engram-lcd");
  engram_tools::configureApp(app);
  std::string ground_truth_path, csv_path;
  app.add_option("PATH", arguments.path, "folder of images, natural order, or a video");
  app.add_option("--rate", arguments.source.rate_hz, "frame rate used for stamps (default 1)")
      ->type_name("HZ");
  app.add_flag("-q", arguments.quiet, "no per-frame lines (they go to stderr)");
  app.add_option("--gt", ground_truth_path, "score against a ground-truth image (lcd/*_GT.bmp)")
      ->type_name("MATRIX");
  app.add_flag("--json", arguments.json, "print one JSON object with the results at the end");
  app.add_option("--csv", csv_path, "write one line per frame (times, memory sizes, decisions)")
      ->type_name("FILE");
  app.add_option("--repeat", arguments.repeat,
                 "process the sequence N times, as a robot going round a loop")
      ->type_name("N")
      ->check(CLI::Range(1, 1000000));
  // Short names of the options this tool is about.
  const engram_tools::MappingOptionFlags mapping(
      app, {{"--db", "--database-path",
             "keep the map in this SQLite database (created, or continued as a new session); "
             "without it the LTM lives in RAM"},
            {"--wm-budget", "--working-memory-budget",
             "keep at most N nodes in the working memory (0: no budget)"}});
  engram_tools::parseOrExit(app, argc, argv);
  if (!ground_truth_path.empty()) arguments.ground_truth_path = ground_truth_path;
  if (!csv_path.empty()) arguments.csv_path = csv_path;
  arguments.print_options = mapping.printOptionsRequested();
  arguments.options = mapping.resolve();
  if (arguments.path.empty() && !arguments.print_options) throw UsageError("missing PATH");
  return arguments;
}

int fail(const char* prefix, const std::exception& error, int exit_code) {
  std::fprintf(stderr, "engram-lcd: %s%s\n", prefix, error.what());
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  engram_examples::keepFreedMemoryForReuse();
  try {
    const Arguments arguments = parseArguments(argc, argv);
    if (arguments.print_options) {
      std::printf("%s", engram::formatOptions(arguments.options).c_str());
      return 0;
    }
    std::optional<engram::io::LoopClosureGroundTruth> ground_truth;  // Read first: fail early.
    if (arguments.ground_truth_path) {
      ground_truth = engram::io::readLoopClosureGroundTruth(*arguments.ground_truth_path);
    }
    lcd_tool::report(arguments, ground_truth, lcd_tool::run(arguments));
    return 0;
  } catch (const UsageError& error) {
    return fail("", error, engram_tools::kExitUsageError);
  } catch (const engram::InvalidOptionsError& error) {
    return fail("invalid options: ", error, engram_tools::kExitUsageError);
  } catch (const engram::ParseError& error) {
    return fail("", error, engram_tools::kExitUsageError);  // A malformed --config file.
  } catch (const engram::Error& error) {
    return fail("", error, kExitIoError);  // Files and data: IoError, DataError.
  } catch (const std::exception& error) {
    return fail("unexpected error: ", error, kExitIoError);
  }
}
