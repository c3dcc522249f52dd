#include "dynid/data/sampling.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "dynid/core/error.h"
#include "dynid/data/columns.h"

namespace dynid::data {

double MedianInPlace(std::vector<double>* values) {
  if (values->empty()) throw Error("median of an empty set");
  const std::size_t n = values->size();
  auto mid = values->begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(values->begin(), mid, values->end());
  const double upper = *mid;
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(values->begin(), mid);
  return 0.5 * (lower + upper);
}

double EstimateDtFromTime(const Trajectory& trajectory, const std::string& time_column) {
  const std::string& source = trajectory.source.empty() ? trajectory.name : trajectory.source;
  const Eigen::Index c = trajectory.FindColumn(time_column);
  if (c < 0) throw Error(fmt::format("{}: no time column named '{}'", source, time_column));
  const Eigen::Index n = trajectory.rows();
  if (n < 2) {
    throw Error(fmt::format("{}: time column '{}' needs at least 2 samples", source, time_column));
  }
  std::vector<double> steps(static_cast<std::size_t>(n - 1));
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    const double step = trajectory.values(k + 1, c) - trajectory.values(k, c);
    if (!(step > 0.0)) {
      throw Error(fmt::format("{}: time column '{}' does not increase at row {} ({} after {})",
                              source, time_column, k + 2, trajectory.values(k + 1, c),
                              trajectory.values(k, c)));
    }
    steps[static_cast<std::size_t>(k)] = step;
  }
  return MedianInPlace(&steps);
}

std::vector<std::pair<Eigen::Index, Eigen::Index>> FindPositionVelocityPairs(
    const std::vector<std::string>& columns,
    const std::vector<std::pair<std::string, std::string>>& glob_pairs) {
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  for (const auto& [pos_glob, vel_glob] : glob_pairs) {
    const std::size_t star = pos_glob.find('*');
    const std::size_t vstar = vel_glob.find('*');
    if (star == std::string::npos || vstar == std::string::npos) continue;
    const std::string prefix = pos_glob.substr(0, star);
    const std::string suffix = pos_glob.substr(star + 1);
    for (std::size_t i = 0; i < columns.size(); ++i) {
      const std::string& c = columns[i];
      if (!GlobMatch(pos_glob, c)) continue;
      const std::string stem = c.substr(prefix.size(), c.size() - prefix.size() - suffix.size());
      const std::string velocity = vel_glob.substr(0, vstar) + stem + vel_glob.substr(vstar + 1);
      auto it = std::find(columns.begin(), columns.end(), velocity);
      if (it != columns.end() && *it != c) {
        pairs.emplace_back(static_cast<Eigen::Index>(i),
                           static_cast<Eigen::Index>(it - columns.begin()));
      }
    }
    if (!pairs.empty()) return pairs;
  }
  return pairs;
}

void AppendDtRatios(const Eigen::Ref<const Eigen::VectorXd>& q,
                    const Eigen::Ref<const Eigen::VectorXd>& qd, double min_velocity_fraction,
                    std::vector<double>* ratios) {
  const Eigen::Index n = std::min(q.size(), qd.size());
  if (n < 3) return;
  // A plain loop: Eigen's maxCoeff() trips GCC 12's -Wmaybe-uninitialized under AVX-512.
  double vmax = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) vmax = std::max(vmax, std::abs(qd[k]));
  if (!(vmax > 0.0)) return;
  const double threshold = min_velocity_fraction * vmax;
  for (Eigen::Index k = 1; k + 1 < n; ++k) {
    if (std::abs(qd[k]) >= threshold && qd[k] != 0.0) {
      ratios->push_back((q[k + 1] - q[k - 1]) / (2.0 * qd[k]));
    }
  }
}

}  // namespace dynid::data
