// engram-register: registers two RGB-D frames (visual words, RANSAC) or two scans of a CARMEN
// log (2D ICP from the odometry guess) and prints the transform T_a_b (b in the frame of a).
//
//   engram-register rgbd A_RGB A_DEPTH B_RGB B_DEPTH --camera FX FY CX CY [--depth-scale S]
//                   [--estimation 3d_to_2d|3d_to_3d] [--max-features N] [--json]
//   engram-register scans LOG --from I --to J [--metric point_to_line|point_to_point] [--json]
//
// Depth images are 16-bit (value * S = metres; default S = 0.001, millimetres) or 32-bit float
// metres. Scan indices count the laser lines of the log from 0. Exit status: 0 when the pair is
// accepted, 1 when it is rejected (the status and message say why), 2 on bad input.
#include "command_line.hpp"
#include "register_run.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

namespace {

using register_tool::Arguments;

[[noreturn]] void usage(const std::string& problem) {
  std::fprintf(stderr, "engram-register: %s\nrun 'engram-register --help' for the usage\n",
               problem.c_str());
  std::exit(engram_tools::kExitUsageError);
}

// One subcommand per mode, each with only the options it reads.
Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("Registers two RGB-D frames (visual words, RANSAC) or two scans of a CARMEN log "
               "(2D ICP from the odometry guess) and prints T_a_b. Exit status: 0 accepted, 1 "
               "rejected, 2 bad input.",
               "engram-register");
  engram_tools::configureApp(app);
  std::vector<std::string> files(4);
  std::vector<double> camera;
  long long from = -1, to = -1;
  CLI::App* rgbd = app.add_subcommand("rgbd", "two RGB-D frames");
  for (std::size_t k = 0; k < 4; ++k) {
    const char* names[] = {"A_RGB", "A_DEPTH", "B_RGB", "B_DEPTH"};
    rgbd->add_option(names[k], files[k])->required();
  }
  rgbd->add_option("--camera", camera, "pinhole intrinsics (pixels)")
      ->type_name("FX FY CX CY")
      ->expected(4)
      ->required();
  rgbd->add_option("--depth-scale", arguments.depth_scale,
                   "16-bit depth value * S = metres (default 0.001)")
      ->type_name("S")
      ->check(CLI::PositiveNumber);
  rgbd->add_option("--estimation", arguments.estimation, "3d_to_2d (default) or 3d_to_3d")
      ->type_name("3d_to_2d|3d_to_3d");
  rgbd->add_option("--max-features", arguments.max_features, "features per image")
      ->type_name("N")
      ->check(CLI::Range(1, 100000));
  rgbd->add_flag("--json", arguments.json, "print one JSON object");
  CLI::App* scans = app.add_subcommand("scans", "two scans of a CARMEN log");
  scans->add_option("LOG", files[0], "the CARMEN log")->required();
  scans->add_option("--from", from, "the first scan (laser lines count from 0)")
      ->type_name("I")
      ->required()
      ->check(CLI::Range(0LL, 1000000000000LL));
  scans->add_option("--to", to, "the second scan")
      ->type_name("J")
      ->required()
      ->check(CLI::Range(0LL, 1000000000000LL));
  scans->add_option("--metric", arguments.metric, "point_to_line (default) or point_to_point")
      ->type_name("point_to_line|point_to_point");
  scans->add_flag("--json", arguments.json, "print one JSON object");
  engram_tools::rejectUnknownSubcommand(app, argc, argv, "mode");
  engram_tools::parseOrExit(app, argc, argv);
  const std::vector<CLI::App*> chosen = app.get_subcommands();
  if (chosen.empty()) usage("a mode is required: rgbd or scans");
  const std::string mode = chosen.front()->get_name();
  arguments.positional = {mode};
  if (mode == "rgbd") {
    arguments.positional.insert(arguments.positional.end(), files.begin(), files.end());
    arguments.camera = camera;
  } else {
    arguments.positional.push_back(files[0]);
    arguments.from = static_cast<long>(from);
    arguments.to = static_cast<long>(to);
  }
  return arguments;
}

}  // namespace

int main(int argc, char** argv) {
  const Arguments arguments = parseArguments(argc, argv);
  if (arguments.positional.empty()) usage("a mode is required: rgbd or scans");
  const std::string& mode = arguments.positional[0];
  try {
    register_tool::Outcome outcome;
    if (mode == "rgbd") {
      outcome = register_tool::registerRgbd(arguments);
    } else if (mode == "scans") {
      outcome = register_tool::registerScans(arguments);
    } else {
      usage("unknown mode '" + mode + "' (rgbd or scans)");
    }
    register_tool::print(outcome, mode, arguments.json);
    return outcome.result.accepted() ? 0 : 1;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-register: %s\n", error.what());
    return 2;
  }
}
