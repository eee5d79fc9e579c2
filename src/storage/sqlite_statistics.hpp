// FrameStatistics <-> a row of the frame_statistics table, one column per field (schema
// version 2, docs/database_schema.md). Private to src/storage.
#pragma once

#include <string>

#include "engram/storage/storage.hpp"
#include "sqlite_database.hpp"

namespace engram::storage::sqlite {

/// INSERT of one row, every column bound by bindStatistics.
const std::string& insertStatisticsSql();
/// SELECT of every row by frame_index, read by readStatistics.
const std::string& selectStatisticsSql();

/// Binds the fields as parameters 1, 2, ... of insertStatisticsSql().
void bindStatistics(Statement& insert, const FrameStatistics& statistics);
/// The current row of selectStatisticsSql().
FrameStatistics readStatistics(const Statement& query);

}  // namespace engram::storage::sqlite
