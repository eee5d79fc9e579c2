// engram_crash_writer DATABASE IMAGE_FOLDER: maps the images into the database and prints
// "done N" on standard output after process() of frame N has returned (its batch is
// committed). The persistence test kills it with SIGKILL in the middle of a frame.
#include <cstdio>
#include <exception>
#include <memory>
#include <optional>

#include "engram/io/image_sequence.hpp"
#include "engram/rtabmap.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: engram_crash_writer DATABASE IMAGE_FOLDER\n");
    return 2;
  }
  try {
    engram::RtabmapOptions options;
    options.storage.database_path = argv[1];
    options.storage.sqlite.image_format = ".png";  // the test decodes the stored images
    options.memory.working_memory_budget = 20;     // transfers and their updates, every frame
    engram::Rtabmap rtabmap(options);
    for (;;) {  // Round and round until killed.
      const std::unique_ptr<engram::io::ImageSource> images = engram::io::openImageFolder(argv[2]);
      while (std::optional<engram::SensorData> data = images->next()) {
        const engram::ProcessResult result = rtabmap.process(*data);
        std::printf("done %zu\n", result.frames_processed);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram_crash_writer: %s\n", error.what());
    return 1;
  }
}
