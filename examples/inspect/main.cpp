// engram-inspect: reads recorded data sets with Engram's io module and prints what they hold.
//
//   engram-inspect [--process] PATH...
//
// PATH may be a file (pose graph .g2o/.graph, CARMEN log .clf/.log[.gz|.bz2], TUM or KITTI
// trajectory .txt, loop-closure ground-truth image *_GT.*, Engram database .db) or a folder (TUM
// RGB-D layout with rgb.txt, a folder of images, or any folder, searched recursively). With
// --process, every image sequence is also fed frame by frame through engram::Rtabmap::process().
// The kinds of input and their lines are in inspect_run.cpp; this file is the command line.
#include <engram/version.hpp>

#include "command_line.hpp"
#include "inspect_run.hpp"

#include <cstdio>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  inspect_tool::Settings settings;
  std::vector<std::string> paths;
  CLI::App app(
      "Reads each input (image folder, video, TUM RGB-D session, CARMEN log, pose graph, "
      "trajectory, map database, ...) and prints what it holds.",
      "engram-inspect");
  engram_tools::configureApp(app);
  app.add_option("PATH", paths,
                 "files or folders (a folder that is no data set is searched recursively)")
      ->required();
  app.add_flag("--process", settings.process, "also run the inputs through the library");
  engram_tools::parseOrExit(app, argc, argv);
  std::printf("engram %s\n", engram::kVersion);
  for (const std::string& path : paths) inspect_tool::inspect(path, settings);
  if (settings.failures > 0) {
    std::fprintf(stderr, "%d input(s) could not be read\n", settings.failures);
  }
  return settings.failures > 0 ? 1 : 0;
}
