// The report's figures, each written as PNG and SVG. Private to the report module.
#pragma once

#include <string>
#include <vector>

#include "report_data.hpp"

namespace engram::report {

/// Each writes `<folder>/<name>.png` and `.svg` and appends both names to `files`.
void writeTimeFigure(const ReportData& data, double time_limit_ms, const std::string& folder,
                     std::vector<std::string>& files);
void writeMemoryFigure(const ReportData& data, const std::string& folder,
                       std::vector<std::string>& files);
/// The graph from above on the optimised poses ("graph") or the odometry poses ("graph_raw").
void writeGraphFigure(const ReportData& data, bool optimized, const std::string& folder,
                      std::vector<std::string>& files);
void writeYOverTimeFigure(const ReportData& data, const std::string& folder,
                          std::vector<std::string>& files);

}  // namespace engram::report
