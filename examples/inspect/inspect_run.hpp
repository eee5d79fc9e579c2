// engram-inspect's reading of one input: what kind of data set a path holds (by its name, or
// for a folder by what it contains) and the one line printed for it.
#pragma once

#include <filesystem>

namespace inspect_tool {

/// The command line's --process, and the inputs that could not be read so far.
struct Settings {
  bool process = false;
  int failures = 0;
};

/// Prints one line for `path` (a file of a known kind; an image folder, run through
/// Rtabmap::process() with --process; a TUM RGB-D folder), or one per input found under a
/// folder that is none of these. A file of no known kind prints nothing. An input that cannot
/// be read is reported on stderr and counted in `settings.failures`, and the rest go on.
void inspect(const std::filesystem::path& path, Settings& settings);

}  // namespace inspect_tool
