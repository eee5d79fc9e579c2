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

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>

namespace {

[[noreturn]] void usage(const std::string& problem) {
  std::fprintf(stderr,
               "engram-report: %s\n"
               "usage: engram-report MAP.db [--out DIR] [--time-limit-ms T] [--no-cloud] "
               "[--json]\n",
               problem.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::string database;
  std::string out;
  bool json = false;
  engram::report::ReportOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    const auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage(flag + " expects a value");
      return argv[++i];
    };
    if (flag == "--out") {
      out = value();
    } else if (flag == "--time-limit-ms") {
      const char* text = value();
      char* end = nullptr;
      options.time_limit_ms = std::strtod(text, &end);
      if (end == text || *end != '\0' || !(options.time_limit_ms >= 0.0) ||
          !std::isfinite(options.time_limit_ms)) {
        usage("--time-limit-ms expects a number >= 0, got '" + std::string(text) + "'");
      }
    } else if (flag == "--no-cloud") {
      options.write_cloud = false;
    } else if (flag == "--json") {
      json = true;
    } else if (!flag.empty() && flag[0] == '-') {
      usage("unknown option " + flag);
    } else if (database.empty()) {
      database = flag;
    } else {
      usage("one database, got '" + database + "' and '" + flag + "'");
    }
  }
  if (database.empty()) usage("missing MAP.db");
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
