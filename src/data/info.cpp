#include "dynid/data/info.h"

#include <fmt/format.h>

#include <algorithm>

#include "dynid/core/error.h"
#include "dynid/data/columns.h"

namespace dynid::data {

std::vector<TrajectoryInfo> DescribeDataset(const Dataset& dataset, const ReadSummary& summary) {
  if (summary.trajectories.size() != dataset.trajectories.size()) {
    throw Error(fmt::format("DescribeDataset: {} summaries for {} trajectories",
                            summary.trajectories.size(), dataset.trajectories.size()));
  }
  std::vector<TrajectoryInfo> out;
  for (std::size_t i = 0; i < dataset.trajectories.size(); ++i) {
    const Trajectory& t = dataset.trajectories[i];
    TrajectoryInfo info;
    info.summary = summary.trajectories[i];
    info.columns = t.columns;
    for (Eigen::Index j = 0; j < t.values.cols(); ++j) {
      const double* col = t.values.col(j).data();
      const auto [lo, hi] = std::minmax_element(col, col + t.values.rows());
      info.min.push_back(t.values.rows() > 0 ? *lo : 0.0);
      info.max.push_back(t.values.rows() > 0 ? *hi : 0.0);
    }
    out.push_back(std::move(info));
  }
  return out;
}

std::string FormatInfo(const std::vector<TrajectoryInfo>& info) {
  std::string out;
  for (const TrajectoryInfo& t : info) {
    const TrajectorySummary& s = t.summary;
    out += s.source + '\n';
    out += fmt::format("  columns: {}  {}\n", t.columns.size(), CompactColumnNames(t.columns));
    if (s.format == FileFormat::kText) {
      out += fmt::format("  rows: {} (text, {}-separated, {})\n", s.rows,
                         s.delimiter == Delimiter::kComma ? "comma" : "whitespace",
                         s.header ? "header line" : "no header");
    } else {
      out += fmt::format("  rows: {} ({})\n", s.rows, FileFormatToString(s.format));
    }
    if (s.dt > 0.0) {
      out += fmt::format("  dt: {:.6g} s  ({})\n", s.dt, s.dt_method);
    } else {
      out += fmt::format("  dt: unknown  ({})\n", s.dt_method);
    }
    std::size_t width = 0;
    for (const std::string& c : t.columns) width = std::max(width, c.size());
    out += "  ranges:\n";
    for (std::size_t j = 0; j < t.columns.size(); ++j) {
      out +=
          fmt::format("    {:<{}}  {:>12.6g} .. {:.6g}\n", t.columns[j], width, t.min[j], t.max[j]);
    }
    if (s.dropped.empty()) {
      out += "  bad rows: none\n";
    } else {
      out += fmt::format("  bad rows: {} dropped\n", s.dropped.size());
      for (const DroppedRow& d : s.dropped)
        out += fmt::format("    line {}: {}\n", d.line, d.message);
    }
  }
  return out;
}

}  // namespace dynid::data
