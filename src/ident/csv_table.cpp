#include "ident/csv_table.h"

#include <fmt/format.h>

#include <charconv>
#include <filesystem>
#include <fstream>
#include <vector>

#include "dynid/core/error.h"

namespace dynid::ident::internal {
namespace {

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    std::string field = line.substr(start, comma == std::string::npos ? comma : comma - start);
    const size_t b = field.find_first_not_of(" \t\r"), e = field.find_last_not_of(" \t\r");
    fields.push_back(b == std::string::npos ? "" : field.substr(b, e - b + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

}  // namespace

data::Trajectory ReadCsvTable(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open file", path));
  data::Trajectory trajectory;
  trajectory.source = path;
  trajectory.name = std::filesystem::path(path).filename().string();
  std::string line;
  if (!std::getline(in, line)) throw Error(fmt::format("{}: empty file", path));
  trajectory.columns = Split(line);
  std::vector<std::vector<double>> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> fields = Split(line);
    if (fields.size() != trajectory.columns.size()) {
      throw Error(fmt::format("{}:{}: {} fields, the header has {}", path, number, fields.size(),
                              trajectory.columns.size()));
    }
    std::vector<double> row(fields.size());
    for (size_t c = 0; c < fields.size(); ++c) {
      const char* end = fields[c].data() + fields[c].size();
      auto [ptr, ec] = std::from_chars(fields[c].data(), end, row[c]);
      if (ec != std::errc() || ptr != end) {
        throw Error(fmt::format("{}:{}: column '{}': '{}' is not a number", path, number,
                                trajectory.columns[c], fields[c]));
      }
    }
    rows.push_back(std::move(row));
  }
  trajectory.values.resize(static_cast<Eigen::Index>(rows.size()),
                           static_cast<Eigen::Index>(trajectory.columns.size()));
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < rows[r].size(); ++c) {
      trajectory.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = rows[r][c];
    }
  }
  return trajectory;
}

}  // namespace dynid::ident::internal
