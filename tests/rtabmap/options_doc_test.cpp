// docs/options.md against describeOptions(): every option of RtabmapOptions is documented in a
// table row with its command-line name and its default exactly as the code prints them, so that
// the document cannot drift from the code.
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "engram/options_io.hpp"

namespace engram {
namespace {

// The document is part of the source tree: docs/options.md. The source folder comes from the
// build (ENGRAM_SOURCE_DIR), not from __FILE__, which a compiler cache may make relative.
std::filesystem::path optionsDocPath() {
  return std::filesystem::path(ENGRAM_SOURCE_DIR) / "docs" / "options.md";
}

std::string trim(const std::string& text) {
  const char* blanks = " \t\r\n";
  const std::size_t first = text.find_first_not_of(blanks);
  if (first == std::string::npos) return {};
  return text.substr(first, text.find_last_not_of(blanks) - first + 1);
}

// The cells of a markdown table row ("| a | `b` | c \| d |"), trimmed, "\|" read as "|", and
// the backticks around a whole cell removed. std::nullopt for a line that is not a row.
std::optional<std::vector<std::string>> tableCells(const std::string& line) {
  const std::string row = trim(line);
  if (row.size() < 2 || row.front() != '|' || row.back() != '|') return std::nullopt;
  std::vector<std::string> cells;
  std::string cell;
  for (std::size_t i = 1; i + 1 < row.size(); ++i) {
    if (row[i] == '\\' && row[i + 1] == '|') {
      cell += '|';
      ++i;
    } else if (row[i] == '|') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += row[i];
    }
  }
  cells.push_back(cell);
  for (std::string& text : cells) {
    text = trim(text);
    if (text.size() >= 2 && text.front() == '`' && text.back() == '`' &&
        text.find('`', 1) == text.size() - 1) {
      text = text.substr(1, text.size() - 2);
    }
  }
  return cells;
}

// "|---|:--|" separates a table's header from its rows.
bool isSeparator(const std::vector<std::string>& cells) {
  for (const std::string& cell : cells) {
    if (cell.empty() || cell.find_first_not_of("-:") != std::string::npos) return false;
  }
  return true;
}

// One data row of a table whose header has a "key" and a "default" column.
struct OptionRow {
  std::size_t line = 0;  // 1-based.
  std::string key;
  std::string default_value;
  std::optional<std::string> command_line_name;  // When the table has that column.
};

std::optional<std::size_t> columnOf(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  return std::nullopt;
}

// Every row of every table with "key" and "default" columns.
std::vector<OptionRow> optionRows(const std::string& markdown) {
  std::vector<std::string> lines;
  std::istringstream stream(markdown);
  for (std::string line; std::getline(stream, line);) lines.push_back(line);

  std::vector<OptionRow> rows;
  std::optional<std::vector<std::string>> header;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::optional<std::vector<std::string>> cells = tableCells(lines[i]);
    if (!cells) {
      header.reset();  // A table ends at the first line that is not a row.
      continue;
    }
    if (!header) {
      const std::optional<std::vector<std::string>> next =
          i + 1 < lines.size() ? tableCells(lines[i + 1]) : std::nullopt;
      if (next && isSeparator(*next)) {
        header = cells;
        ++i;
      }
      continue;
    }
    const std::optional<std::size_t> key_column = columnOf(*header, "key");
    const std::optional<std::size_t> default_column = columnOf(*header, "default");
    const std::optional<std::size_t> name_column = columnOf(*header, "command-line name");
    if (!key_column || !default_column) continue;
    OptionRow row;
    row.line = i + 1;
    row.key = *key_column < cells->size() ? (*cells)[*key_column] : std::string();
    row.default_value = *default_column < cells->size() ? (*cells)[*default_column] : std::string();
    if (name_column) {
      row.command_line_name = *name_column < cells->size() ? (*cells)[*name_column] : std::string();
    }
    rows.push_back(row);
  }
  return rows;
}

// What is wrong with `markdown` as documentation of `options`: one message per missing,
// duplicated, unknown or different entry. Empty when the document matches the code.
std::vector<std::string> docProblems(const std::string& markdown, const std::vector<OptionInfo>& options) {
  std::map<std::string, std::vector<OptionRow>> rows_by_key;
  for (const OptionRow& row : optionRows(markdown)) rows_by_key[row.key].push_back(row);

  std::vector<std::string> problems;
  std::set<std::string> known;
  for (const OptionInfo& info : options) {
    known.insert(info.key);
    const auto found = rows_by_key.find(info.key);
    if (found == rows_by_key.end()) {
      problems.push_back(info.key + ": no table row (expected '| `" + info.key + "` | `" +
                         info.command_line_name + "` | `" + info.default_value + "` | ... |')");
      continue;
    }
    if (found->second.size() > 1) {
      problems.push_back(info.key + ": " + std::to_string(found->second.size()) +
                         " table rows, expected one");
    }
    for (const OptionRow& row : found->second) {
      const std::string where = "line " + std::to_string(row.line) + ", " + info.key;
      if (row.default_value != info.default_value) {
        problems.push_back(where + ": default '" + row.default_value + "', the code's is '" +
                           info.default_value + "'");
      }
      if (!row.command_line_name) {
        problems.push_back(where + ": the table has no 'command-line name' column");
      } else if (*row.command_line_name != info.command_line_name) {
        problems.push_back(where + ": command-line name '" + *row.command_line_name +
                           "', the code's is '" + info.command_line_name + "'");
      }
    }
  }
  // Rows of options that no longer exist (or misspelt keys) are drift too.
  for (const auto& [key, rows] : rows_by_key) {
    if (known.count(key) == 0) {
      problems.push_back("line " + std::to_string(rows.front().line) + ": '" + key +
                         "' is not an option of RtabmapOptions");
    }
  }
  return problems;
}

std::string joined(const std::vector<std::string>& problems) {
  std::string text;
  for (const std::string& problem : problems) text += "  " + problem + "\n";
  return text;
}

TEST(OptionsDoc, EveryOptionIsDocumentedWithItsCommandLineNameAndDefault) {
  const std::filesystem::path path = optionsDocPath();
  std::ifstream file(path, std::ios::binary);
  ASSERT_TRUE(file) << "cannot read " << path
                    << ": docs/options.md is part of the source tree and must exist";
  std::ostringstream markdown;
  markdown << file.rdbuf();

  const std::vector<OptionInfo> options = describeOptions();
  ASSERT_FALSE(options.empty());
  const std::vector<std::string> problems = docProblems(markdown.str(), options);
  EXPECT_TRUE(problems.empty()) << path << " does not match describeOptions():\n"
                                << joined(problems);
}

// The checker itself: it must see every kind of drift, or the test above proves nothing.
TEST(OptionsDoc, CheckerReportsMissingDifferentDuplicatedAndUnknownRows) {
  const std::vector<OptionInfo> options = {
      {"memory.stm_size", "--stm-size", "10", "S", "integer", "10"},
      {"features.type", "--type", "gftt_orb", "type", "orb|gftt_orb|sift", "gftt_orb"},
      {"loop.loop_ratio", "--loop-ratio", "0", "ratio", "number", "0"},
  };
  const std::string header =
      "| key | command-line name | default | meaning |\n|---|---|---|---|\n";

  const std::string good = header +
                           "| `memory.stm_size` | `--stm-size` | `10` | S |\n"
                           "| `features.type` | `--type` | `gftt_orb` | `orb\\|gftt_orb\\|sift` |\n"
                           "| `loop.loop_ratio` | `--loop-ratio` | 0 | off |\n";
  EXPECT_TRUE(docProblems(good, options).empty()) << joined(docProblems(good, options));

  const std::string missing = header +
                              "| `memory.stm_size` | `--stm-size` | `10` | S |\n"
                              "| `features.type` | `--type` | `gftt_orb` | t |\n";
  EXPECT_EQ(docProblems(missing, options).size(), 1u);

  const std::string wrong_default = header +
                                    "| `memory.stm_size` | `--stm-size` | `10 nodes` | S |\n"
                                    "| `features.type` | `--type` | `gftt_orb` | t |\n"
                                    "| `loop.loop_ratio` | `--loop-ratio` | `0.0` | off |\n";
  EXPECT_EQ(docProblems(wrong_default, options).size(), 2u) << joined(docProblems(wrong_default, options));

  const std::string wrong_name = header +
                                 "| `memory.stm_size` | `--stm` | `10` | S |\n"
                                 "| `features.type` | `--type` | `gftt_orb` | t |\n"
                                 "| `loop.loop_ratio` | `--loop-ratio` | `0` | off |\n";
  EXPECT_EQ(docProblems(wrong_name, options).size(), 1u);

  const std::string duplicated_and_unknown = good +
                                             "| `memory.stm_size` | `--stm-size` | `10` | again |\n"
                                             "| `memory.ltm_size` | `--ltm-size` | `5` | gone |\n";
  EXPECT_EQ(docProblems(duplicated_and_unknown, options).size(), 2u)
      << joined(docProblems(duplicated_and_unknown, options));

  // Rows outside a table with "key" and "default" columns do not count.
  const std::string other_table =
      "| field | default | meaning |\n|---|---|---|\n| `memory.stm_size` | `10` | S |\n";
  EXPECT_EQ(docProblems(other_table, options).size(), 3u);

  // A text line ends a table: rows after it without a new header are not option rows.
  const std::string interrupted = header + "| `memory.stm_size` | `--stm-size` | `10` | S |\n" +
                                  "text\n| `features.type` | `--type` | `gftt_orb` | t |\n";
  EXPECT_EQ(docProblems(interrupted, options).size(), 2u);
}

}  // namespace
}  // namespace engram
