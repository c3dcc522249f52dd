#include "dynid/stats/results_csv.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

std::string Trim(const std::string& s) {
  const std::size_t first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  const std::size_t last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

bool IsBlank(const std::string& line) { return line.find_first_not_of(" \t") == std::string::npos; }

std::size_t FindColumn(const std::vector<std::string>& header, const std::string& name,
                       const std::string& path) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  throw Error(
      fmt::format("{}: no column named '{}' (available: {})", path, name, fmt::join(header, ", ")));
}

}  // namespace

std::vector<std::string> SplitCsvLine(const std::string& line, const std::string& where) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;      // inside a quoted section
  bool was_quoted = false;  // this field had quotes: keep its inner spaces
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
      was_quoted = true;
      field = Trim(field);  // spaces before the opening quote are not content
    } else if (c == ',') {
      fields.push_back(was_quoted ? field : Trim(field));
      field.clear();
      was_quoted = false;
    } else if (!(was_quoted && (c == ' ' || c == '\t'))) {
      field += c;
    }
  }
  if (quoted) throw Error(fmt::format("{}: unterminated quoted field", where));
  fields.push_back(was_quoted ? field : Trim(field));
  return fields;
}

namespace {

// The next non-blank line (a trailing CR removed), counting lines; false at the end.
bool NextLine(std::ifstream& in, std::string* line, int* line_number) {
  while (std::getline(in, *line)) {
    ++*line_number;
    if (!line->empty() && line->back() == '\r') line->pop_back();
    if (!IsBlank(*line)) return true;
  }
  return false;
}

// Where the columns ReadGroupedColumn uses are in the header.
struct ColumnPlan {
  std::size_t group_index = 0, metric_index = 0;
  std::vector<std::pair<std::size_t, std::string>> filters;  // --where column = value
  // Single-valued columns present in the table, with the values seen (in order).
  std::vector<std::pair<std::size_t, std::vector<std::string>>> single;
  std::ptrdiff_t status_index = -1;
};

ColumnPlan PlanColumns(const std::vector<std::string>& header, const std::string& path,
                       const std::string& group_column, const std::string& metric_column,
                       const GroupedColumnOptions& options) {
  ColumnPlan plan;
  plan.group_index = FindColumn(header, group_column, path);
  plan.metric_index = FindColumn(header, metric_column, path);
  for (const auto& [column, value] : options.where) {
    plan.filters.emplace_back(FindColumn(header, column, path), value);
  }
  for (const std::string& column : options.single_valued) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == column) plan.single.push_back({i, {}});
    }
  }
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (!options.status_column.empty() && header[i] == options.status_column) {
      plan.status_index = static_cast<std::ptrdiff_t>(i);
    }
  }
  return plan;
}

double ParseMetric(const std::string& text, const std::string& where,
                   const std::string& metric_column) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) {
    throw Error(
        fmt::format("{}: column '{}' is not a finite number: '{}'", where, metric_column, text));
  }
  return value;
}

// Throws unless each single-valued column held one value and there are enough groups and
// values.
void CheckGroups(const std::vector<Group>& groups, const ColumnPlan& plan,
                 const std::vector<std::string>& header, const std::string& path,
                 const std::string& group_column, const std::string& metric_column,
                 const GroupedColumnOptions& options) {
  for (const auto& [index, seen] : plan.single) {
    if (seen.size() > 1) {
      throw Error(fmt::format(
          "{}: the rows hold {} values of '{}' ({}): compare one of them, e.g. --where {}={}", path,
          seen.size(), header[index], fmt::join(seen, ", "), header[index], seen.front()));
    }
  }
  if (groups.size() < options.min_groups) {
    throw Error(fmt::format("{}: column '{}' has {} group{} (at least {} needed)", path,
                            group_column, groups.size(), groups.size() == 1 ? "" : "s",
                            options.min_groups));
  }
  for (const Group& g : groups) {
    if (g.values.size() < options.min_values_per_group) {
      throw Error(fmt::format("{}: group '{}' has {} value{} of '{}' (at least {} needed)", path,
                              g.name, g.values.size(), g.values.size() == 1 ? "" : "s",
                              metric_column, options.min_values_per_group));
    }
  }
}

}  // namespace

std::vector<Group> ReadGroupedColumn(const std::string& path, const std::string& group_column,
                                     const std::string& metric_column,
                                     const GroupedColumnOptions& options) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open file", path));
  std::string line;
  int line_number = 0;
  std::vector<std::string> header;
  if (NextLine(in, &line, &line_number)) {
    header = SplitCsvLine(line, fmt::format("{}:{}", path, line_number));
  }
  if (header.empty()) throw Error(fmt::format("{}: empty file (expected a header line)", path));
  ColumnPlan plan = PlanColumns(header, path, group_column, metric_column, options);
  std::size_t skipped = 0;
  std::vector<Group> groups;
  std::map<std::string, std::size_t> index_of;
  while (NextLine(in, &line, &line_number)) {
    const std::string where = fmt::format("{}:{}", path, line_number);
    const std::vector<std::string> fields = SplitCsvLine(line, where);
    if (fields.size() != header.size()) {
      throw Error(
          fmt::format("{}: expected {} fields, found {}", where, header.size(), fields.size()));
    }
    bool selected = true;
    for (const auto& [index, value] : plan.filters) selected = selected && fields[index] == value;
    if (!selected) continue;
    if (plan.status_index >= 0 && fields[static_cast<std::size_t>(plan.status_index)] != "ok") {
      ++skipped;
      continue;
    }
    for (auto& [index, seen] : plan.single) {
      if (std::find(seen.begin(), seen.end(), fields[index]) == seen.end()) {
        seen.push_back(fields[index]);
      }
    }
    const double value = ParseMetric(fields[plan.metric_index], where, metric_column);
    const std::string& name = fields[plan.group_index];
    auto it = index_of.find(name);
    if (it == index_of.end()) {
      it = index_of.emplace(name, groups.size()).first;
      groups.push_back({name, {}});
    }
    groups[it->second].values.push_back(value);
  }
  if (options.skipped_rows != nullptr) *options.skipped_rows = skipped;
  CheckGroups(groups, plan, header, path, group_column, metric_column, options);
  return groups;
}

}  // namespace dynid::stats
