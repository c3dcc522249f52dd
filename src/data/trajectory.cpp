#include "dynid/data/trajectory.h"

#include <fmt/format.h>

#include <algorithm>

#include "dynid/core/error.h"
#include "dynid/data/columns.h"

namespace dynid::data {

Eigen::Index Trajectory::FindColumn(std::string_view column) const {
  auto it = std::find(columns.begin(), columns.end(), column);
  return it == columns.end() ? -1 : static_cast<Eigen::Index>(it - columns.begin());
}

Eigen::Index Trajectory::ColumnIndex(std::string_view column) const {
  Eigen::Index i = FindColumn(column);
  if (i < 0) {
    throw Error(fmt::format("{}: no column named '{}' (columns: {})",
                            source.empty() ? name : source, column, CompactColumnNames(columns)));
  }
  return i;
}

Eigen::VectorXd Trajectory::Column(std::string_view column) const {
  return values.col(ColumnIndex(column));
}

void Trajectory::AddColumn(const std::string& column, const Eigen::VectorXd& samples) {
  if (FindColumn(column) >= 0) {
    throw Error(
        fmt::format("{}: column '{}' already exists", source.empty() ? name : source, column));
  }
  if (values.cols() > 0 && samples.size() != values.rows()) {
    throw Error(fmt::format("{}: column '{}' has {} samples, the trajectory has {}",
                            source.empty() ? name : source, column, samples.size(), values.rows()));
  }
  values.conservativeResize(samples.size(), values.cols() + 1);
  values.col(values.cols() - 1) = samples;
  columns.push_back(column);
}

}  // namespace dynid::data
