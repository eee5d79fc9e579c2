// engram-report: the figures and summary of a map database (report::writeReport).
//
//   engram-report MAP.db [--out DIR] [--time-limit-ms T] [--no-cloud] [--json]
//
// DIR defaults to MAP.db's name without extension + "_report" beside it. The database is
// opened read-only. Prints the summary (Markdown, or the JSON with --json) and the folder last.
// Exit status: 0 on success, 2 on bad input.
#include <engram/core/errors.hpp>
#include <engram/report/report.hpp>
#include <engram/storage/sqlite_storage.hpp>

#include "command_line.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>

int main(int argc, char** argv) {
  std::string database;
  std::string out;
  bool json = false;
  engram::report::ReportOptions options;
  CLI::App app("The figures and summary of a map database (opened read-only).", "engram-report");
  engram_tools::configureApp(app);
  app.add_option("MAP.db", database, "the map database")->required();
  app.add_option("--out", out, "the report folder (default: MAP_report beside MAP.db)")
      ->type_name("DIR");
  app.add_option("--time-limit-ms", options.time_limit_ms,
                 "the time limit T drawn on the processing-time figure, ms (default: as recorded)")
      ->type_name("T")
      ->check(CLI::NonNegativeNumber);
  bool no_cloud = false;
  app.add_flag("--no-cloud", no_cloud, "do not write cloud.ply");
  app.add_flag("--json", json, "print the summary as JSON instead of Markdown");
  engram_tools::parseOrExit(app, argc, argv);
  if (no_cloud) options.write_cloud = false;
  if (out.empty()) {
    const std::filesystem::path path(database);
    out = (path.parent_path() / (path.stem().string() + "_report")).string();
  }
  try {
    if (!std::filesystem::exists(database)) throw engram::IoError(database, "no such database");
    engram::storage::SqliteStorageOptions storage_options;
    storage_options.read_only = true;
    const engram::storage::SqliteStorage storage(database, storage_options);
    const engram::report::ReportSummary summary =
        engram::report::writeReport(storage, out, options);
    std::fputs(
        (json ? engram::report::toJson(summary) : engram::report::toMarkdown(summary)).c_str(),
        stdout);
    std::printf("%s\n", out.c_str());
    return 0;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-report: %s\n", error.what());
    return 2;
  }
}
