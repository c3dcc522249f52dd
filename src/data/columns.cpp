#include "dynid/data/columns.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

bool IsIndexSelector(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool IsPattern(std::string_view s) { return s.find_first_of("*?") != std::string_view::npos; }

}  // namespace

bool GlobMatch(std::string_view pattern, std::string_view name) {
  // Iterative matcher with single backtracking point (the last '*'): linear in practice.
  std::size_t p = 0, n = 0;
  std::size_t star = std::string_view::npos, star_n = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p;
      ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      star_n = n;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      n = ++star_n;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

namespace {

// "a,b" given where a list was meant (--set 'data.inputs=q_*,qd_*' is one string).
std::string ColumnListHint(const std::string& selector) {
  if (selector.find(',') == std::string::npos) return "";
  std::string array;
  std::size_t start = 0;
  while (start <= selector.size()) {
    const std::size_t end = std::min(selector.find(',', start), selector.size());
    array +=
        fmt::format("{}\"{}\"", array.empty() ? "" : ", ", selector.substr(start, end - start));
    start = end + 1;
  }
  return "; several columns are a TOML array: [" + array + "]";
}

// The columns one selector names, in file order: an index, a glob pattern (at least one
// match) or a name.
std::vector<Eigen::Index> ColumnsOfSelector(const std::vector<std::string>& columns,
                                            const std::string& sel, std::string_view source) {
  const auto n = static_cast<Eigen::Index>(columns.size());
  if (IsIndexSelector(sel)) {
    Eigen::Index index = -1;
    auto [ptr, ec] = std::from_chars(sel.data(), sel.data() + sel.size(), index);
    if (ec != std::errc() || index >= n) {
      throw Error(fmt::format("{}: column index {} out of range (the file has {} columns)", source,
                              sel, n));
    }
    return {index};
  }
  if (IsPattern(sel)) {
    std::vector<Eigen::Index> matches;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (GlobMatch(sel, columns[i])) matches.push_back(i);
    }
    if (matches.empty()) {
      throw Error(fmt::format("{}: no column matches '{}' (columns: {}){}", source, sel,
                              CompactColumnNames(columns), ColumnListHint(sel)));
    }
    return matches;
  }
  auto it = std::find(columns.begin(), columns.end(), sel);
  if (it == columns.end()) {
    throw Error(fmt::format("{}: no column named '{}' (columns: {}){}", source, sel,
                            CompactColumnNames(columns), ColumnListHint(sel)));
  }
  return {it - columns.begin()};
}

}  // namespace

std::vector<Eigen::Index> SelectColumns(const std::vector<std::string>& columns,
                                        const std::vector<std::string>& selectors,
                                        std::string_view source) {
  const auto n = static_cast<Eigen::Index>(columns.size());
  std::vector<Eigen::Index> selected;
  if (selectors.empty()) {
    for (Eigen::Index i = 0; i < n; ++i) selected.push_back(i);
    return selected;
  }
  std::vector<int> chosen_by(columns.size(), -1);  // selector that took each column
  for (std::size_t s = 0; s < selectors.size(); ++s) {
    for (const Eigen::Index i : ColumnsOfSelector(columns, selectors[s], source)) {
      if (chosen_by[i] >= 0) {
        throw Error(fmt::format("{}: column '{}' selected twice (by '{}' and '{}')", source,
                                columns[i], selectors[chosen_by[i]], selectors[s]));
      }
      chosen_by[i] = static_cast<int>(s);
      selected.push_back(i);
    }
  }
  return selected;
}

Trajectory SelectColumns(const Trajectory& trajectory, const std::vector<std::string>& selectors) {
  const std::vector<Eigen::Index> index =
      SelectColumns(trajectory.columns, selectors,
                    trajectory.source.empty() ? trajectory.name : trajectory.source);
  Trajectory out;
  out.name = trajectory.name;
  out.source = trajectory.source;
  out.dt = trajectory.dt;
  out.values.resize(trajectory.rows(), static_cast<Eigen::Index>(index.size()));
  for (std::size_t j = 0; j < index.size(); ++j) {
    out.columns.push_back(trajectory.columns[index[j]]);
    out.values.col(static_cast<Eigen::Index>(j)) = trajectory.values.col(index[j]);
  }
  return out;
}

std::string CompactColumnNames(const std::vector<std::string>& columns) {
  auto prefix_of = [](const std::string& c) {
    const std::size_t u = c.rfind('_');
    return u == std::string::npos ? std::string() : c.substr(0, u + 1);
  };
  std::string out;
  std::size_t i = 0;
  while (i < columns.size()) {
    const std::string prefix = prefix_of(columns[i]);
    std::size_t j = i + 1;
    if (!prefix.empty()) {
      while (j < columns.size() && prefix_of(columns[j]) == prefix) ++j;
    }
    if (!out.empty()) out += ' ';
    if (j - i == 1) {
      out += columns[i];
    } else {
      out += prefix + '{';
      for (std::size_t k = i; k < j; ++k) {
        if (k > i) out += ',';
        out += columns[k].substr(prefix.size());
      }
      out += '}';
    }
    i = j;
  }
  return out;
}

std::string NameListForMessage(const std::vector<std::string>& names, std::size_t max_names) {
  if (names.empty()) return "none";
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < max_names; ++i) {
    if (i > 0) out += ", ";
    out += names[i];
  }
  if (names.size() > max_names) out += fmt::format(", ... ({} in all)", names.size());
  return out;
}

std::string JointColumnName(std::string_view pattern, std::string_view joint) {
  constexpr std::string_view kJoint = "{joint}";
  if (pattern.find(kJoint) == std::string_view::npos) {
    throw Error(fmt::format("column pattern '{}' has no {{joint}}", pattern));
  }
  std::string out;
  for (size_t at = 0;;) {
    const size_t next = pattern.find(kJoint, at);
    out += pattern.substr(at, next - at);
    if (next == std::string_view::npos) break;
    out += joint;
    at = next + kJoint.size();
  }
  return out;
}

Eigen::MatrixXd JointColumns(const Trajectory& trajectory, std::string_view pattern,
                             const std::vector<std::string>& joints) {
  Eigen::MatrixXd out(trajectory.rows(), static_cast<Eigen::Index>(joints.size()));
  for (size_t j = 0; j < joints.size(); ++j) {
    out.col(static_cast<Eigen::Index>(j)) =
        trajectory.values.col(trajectory.ColumnIndex(JointColumnName(pattern, joints[j])));
  }
  return out;
}

}  // namespace dynid::data
