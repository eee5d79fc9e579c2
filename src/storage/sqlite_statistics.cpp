#include "sqlite_statistics.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <variant>
#include <vector>

#include "engram/core/stage_times.hpp"

namespace engram::storage::sqlite {
namespace {

// FrameStatistics <-> the columns of frame_statistics (migrations 2 to 5), one entry per field,
// so that the insert and the select cannot drift apart from each other.
using StatisticsMember = std::variant<std::int64_t FrameStatistics::*, double FrameStatistics::*,
                                      bool FrameStatistics::*, MapId FrameStatistics::*>;
struct StatisticsColumn {
  const char* name;
  StatisticsMember member;
};

// The fields that are not stage times. The stage times follow, one column per entry of
// kStages (engram/core/stage_times.hpp) named as the stage, then total_ms: a stage added to
// the list is written and read without an edit here (its column comes with a migration).
constexpr std::array<StatisticsColumn, 19> kFrameColumns = {{
    {"frame_index", &FrameStatistics::frame_index},
    {"frame_id", &FrameStatistics::frame_id},
    {"stamp", &FrameStatistics::stamp},
    {"node_id", &FrameStatistics::node_id},
    {"map_id", &FrameStatistics::map_id},
    {"hypothesis_id", &FrameStatistics::hypothesis_id},
    {"hypothesis_value", &FrameStatistics::hypothesis_value},
    {"loop_closure_id", &FrameStatistics::loop_closure_id},
    {"rehearsal_merged", &FrameStatistics::rehearsal_merged},
    {"wm_size", &FrameStatistics::wm_size},
    {"stm_size", &FrameStatistics::stm_size},
    {"ltm_size", &FrameStatistics::ltm_size},
    {"dictionary_size", &FrameStatistics::dictionary_size},
    {"words", &FrameStatistics::words},
    {"retrieved", &FrameStatistics::retrieved},
    {"transferred", &FrameStatistics::transferred},
    {"rejected_loop_closure_id", &FrameStatistics::rejected_loop_closure_id},
    {"local_map_size", &FrameStatistics::local_map_size},
    {"time_limit_ms", &FrameStatistics::time_limit_ms},
}};

const std::vector<StatisticsColumn>& statisticsColumns() {
  static const std::vector<StatisticsColumn> columns = [] {
    std::vector<StatisticsColumn> list(kFrameColumns.begin(), kFrameColumns.end());
    for (const Stage& stage : kStages) {
      list.push_back({stage.name, static_cast<double FrameStatistics::*>(stage.time)});
    }
    list.push_back({"total_ms", static_cast<double FrameStatistics::*>(&StageTimes::total_ms)});
    return list;
  }();
  return columns;
}

std::string columnList() {
  std::string list;
  for (const StatisticsColumn& column : statisticsColumns()) {
    list += (list.empty() ? "" : ", ") + std::string(column.name);
  }
  return list;
}

}  // namespace

const std::string& insertStatisticsSql() {
  static const std::string sql = [] {
    std::string values;
    for (std::size_t i = 1; i <= statisticsColumns().size(); ++i) {
      values += (i == 1 ? "?" : ", ?") + std::to_string(i);
    }
    return "INSERT INTO frame_statistics (" + columnList() + ") VALUES (" + values + ")";
  }();
  return sql;
}

const std::string& selectStatisticsSql() {
  static const std::string sql =
      "SELECT " + columnList() + " FROM frame_statistics ORDER BY frame_index";
  return sql;
}

void bindStatistics(Statement& insert, const FrameStatistics& statistics) {
  for (std::size_t i = 0; i < statisticsColumns().size(); ++i) {
    const int index = static_cast<int>(i) + 1;
    std::visit(
        [&](auto member) {
          using Value = std::decay_t<decltype(statistics.*member)>;
          if constexpr (std::is_same_v<Value, double>) {
            insert.bindReal(index, statistics.*member);
          } else {
            insert.bindInteger(index, static_cast<std::int64_t>(statistics.*member));
          }
        },
        statisticsColumns()[i].member);
  }
}

FrameStatistics readStatistics(const Statement& query) {
  FrameStatistics row;
  for (std::size_t i = 0; i < statisticsColumns().size(); ++i) {
    const int column = static_cast<int>(i);
    std::visit(
        [&](auto member) {
          using Value = std::decay_t<decltype(row.*member)>;
          if constexpr (std::is_same_v<Value, double>) {
            row.*member = query.real(column);
          } else if constexpr (std::is_same_v<Value, bool>) {
            row.*member = query.integer(column) != 0;
          } else {
            row.*member = static_cast<Value>(query.integer(column));
          }
        },
        statisticsColumns()[i].member);
  }
  return row;
}

}  // namespace engram::storage::sqlite
