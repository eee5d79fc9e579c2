#include "sqlite_statistics.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <variant>

namespace engram::storage::sqlite {
namespace {

// FrameStatistics <-> the columns of frame_statistics (migrations 2, 3 and 4), one entry per field,
// so that the insert and the select cannot drift apart from each other.
using StatisticsMember = std::variant<std::int64_t FrameStatistics::*, double FrameStatistics::*,
                                      bool FrameStatistics::*, MapId FrameStatistics::*>;
struct StatisticsColumn {
  const char* name;
  StatisticsMember member;
};
constexpr std::array<StatisticsColumn, 28> kStatisticsColumns = {{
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
    {"features_ms", &FrameStatistics::features_ms},
    {"memory_ms", &FrameStatistics::memory_ms},
    {"likelihood_ms", &FrameStatistics::likelihood_ms},
    {"posterior_ms", &FrameStatistics::posterior_ms},
    {"hypothesis_ms", &FrameStatistics::hypothesis_ms},
    {"retrieval_ms", &FrameStatistics::retrieval_ms},
    {"transfer_ms", &FrameStatistics::transfer_ms},
    {"total_ms", &FrameStatistics::total_ms},
    {"rejected_loop_closure_id", &FrameStatistics::rejected_loop_closure_id},
    {"verification_ms", &FrameStatistics::verification_ms},
    {"local_map_size", &FrameStatistics::local_map_size},
    {"time_limit_ms", &FrameStatistics::time_limit_ms},
}};

std::string columnList() {
  std::string list;
  for (const StatisticsColumn& column : kStatisticsColumns) {
    list += (list.empty() ? "" : ", ") + std::string(column.name);
  }
  return list;
}

}  // namespace

const std::string& insertStatisticsSql() {
  static const std::string sql = [] {
    std::string values;
    for (std::size_t i = 1; i <= kStatisticsColumns.size(); ++i) {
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
  for (std::size_t i = 0; i < kStatisticsColumns.size(); ++i) {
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
        kStatisticsColumns[i].member);
  }
}

FrameStatistics readStatistics(const Statement& query) {
  FrameStatistics row;
  for (std::size_t i = 0; i < kStatisticsColumns.size(); ++i) {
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
        kStatisticsColumns[i].member);
  }
  return row;
}

}  // namespace engram::storage::sqlite
