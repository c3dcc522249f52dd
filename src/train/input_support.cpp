#include "dynid/train/input_support.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "dynid/core/error.h"
#include "dynid/stats/summary.h"

namespace dynid::train {
namespace {

// Every stride-th of `rows` (in their order), as one matrix of `columns`.
Eigen::MatrixXd Subsample(const data::Dataset& dataset, const std::vector<std::string>& columns,
                          const std::vector<data::RowRef>& rows, int stride) {
  const auto c = static_cast<Eigen::Index>(columns.size());
  Eigen::MatrixXd out((static_cast<Eigen::Index>(rows.size()) + stride - 1) / stride, c);
  std::map<int, std::vector<Eigen::Index>> index;  // trajectory → column indices
  Eigen::Index k = 0;
  for (size_t i = 0; i < rows.size(); i += static_cast<size_t>(stride), ++k) {
    const data::RowRef& r = rows[i];
    const data::Trajectory& t = dataset.trajectories.at(static_cast<size_t>(r.trajectory));
    auto [it, added] = index.try_emplace(r.trajectory);
    if (added) {
      for (const std::string& name : columns) it->second.push_back(t.ColumnIndex(name));
    }
    for (Eigen::Index j = 0; j < c; ++j) out(k, j) = t.values(r.row, it->second[j]);
  }
  return out;
}

// Nearest-row distances of `x` to `support`, both already divided by the scale.
Eigen::VectorXd NearestScaled(const Eigen::MatrixXd& x, const Eigen::MatrixXd& support) {
  Eigen::VectorXd d(x.rows());
  if (support.rows() == 0) throw Error("the input support holds no rows");
  const Eigen::RowVectorXd s2 = support.rowwise().squaredNorm().transpose();
  // ‖x − s‖² = ‖x‖² + ‖s‖² − 2 x·s, a block of queries at a time (one GEMM per block).
  constexpr Eigen::Index kBlock = 256;
  Eigen::MatrixXd g;
  for (Eigen::Index first = 0; first < x.rows(); first += kBlock) {
    const Eigen::Index n = std::min(kBlock, x.rows() - first);
    g.noalias() = x.middleRows(first, n) * support.transpose();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double x2 = x.row(first + i).squaredNorm();
      const double best = ((-2.0 * g.row(i)).array() + s2.array()).minCoeff() + x2;
      d(first + i) = std::sqrt(std::max(best, 0.0));
    }
  }
  return d;
}

double QuantileOf(const Eigen::VectorXd& d) {
  return stats::Quantile(std::span<const double>(d.data(), static_cast<size_t>(d.size())),
                         kSupportQuantile);
}

}  // namespace

InputSupport FitSupport(const data::Dataset& dataset, const std::vector<std::string>& columns,
                        const std::vector<data::RowRef>& train_rows,
                        const std::vector<data::RowRef>& held_out_rows) {
  InputSupport s;
  if (train_rows.empty() || columns.empty()) return s;
  s.columns = columns;
  const auto total = static_cast<Eigen::Index>(train_rows.size() + held_out_rows.size());
  s.stride = static_cast<int>((total + kMaxSupportRows - 1) / kMaxSupportRows);
  const Eigen::MatrixXd train = Subsample(dataset, columns, train_rows, s.stride);
  const Eigen::MatrixXd held = held_out_rows.empty()
                                   ? Eigen::MatrixXd(0, train.cols())
                                   : Subsample(dataset, columns, held_out_rows, s.stride);
  // The unit of distance: the spread of the rows the support holds (a constant column counts
  // in its own units, so that leaving its one value still counts).
  Eigen::MatrixXd all(train.rows() + held.rows(), train.cols());
  all << train, held;
  const Eigen::RowVectorXd mean = all.colwise().mean();
  s.scale = ((all.rowwise() - mean).colwise().squaredNorm() / static_cast<double>(all.rows()))
                .cwiseSqrt()
                .transpose();
  for (Eigen::Index j = 0; j < s.scale.size(); ++j) {
    if (!(s.scale(j) > 0.0)) s.scale(j) = 1.0;
  }
  const Eigen::RowVectorXd inv = s.scale.cwiseInverse().transpose();
  const Eigen::MatrixXd train_scaled = train.array().rowwise() * inv.array();
  if (held.rows() > 0) {
    const Eigen::MatrixXd held_scaled = held.array().rowwise() * inv.array();
    s.length = QuantileOf(NearestScaled(held_scaled, train_scaled));
  } else {
    // Leave one training trajectory out: its rows against the other trajectories' rows.
    std::map<int, std::vector<Eigen::Index>> by_trajectory;
    for (Eigen::Index i = 0; i < train.rows(); ++i) {
      by_trajectory[train_rows[static_cast<size_t>(i * s.stride)].trajectory].push_back(i);
    }
    if (by_trajectory.size() >= 2) {
      std::vector<double> pooled;
      for (const auto& [trajectory, mine] : by_trajectory) {
        Eigen::MatrixXd query(static_cast<Eigen::Index>(mine.size()), train.cols());
        Eigen::MatrixXd others(train.rows() - query.rows(), train.cols());
        Eigen::Index q = 0;
        Eigen::Index o = 0;
        for (Eigen::Index i = 0; i < train.rows(); ++i) {
          const bool own = train_rows[static_cast<size_t>(i * s.stride)].trajectory == trajectory;
          (own ? query.row(q++) : others.row(o++)) = train_scaled.row(i);
        }
        const Eigen::VectorXd d = NearestScaled(query, others);
        pooled.insert(pooled.end(), d.begin(), d.end());
      }
      s.length = stats::Quantile(pooled, kSupportQuantile);
    }
  }
  s.rows = all;
  return s;
}

Eigen::VectorXd NearestSupportDistances(const InputSupport& support, const Eigen::MatrixXd& x) {
  if (x.cols() != support.rows.cols() || support.scale.size() != support.rows.cols()) {
    throw Error(fmt::format("input support of {} columns (scale {}) queried with {} columns",
                            support.rows.cols(), support.scale.size(), x.cols()));
  }
  const Eigen::RowVectorXd inv = support.scale.cwiseInverse().transpose();
  return NearestScaled(x.array().rowwise() * inv.array(),
                       support.rows.array().rowwise() * inv.array());
}

double SupportGain(const InputSupport& support, double d) {
  if (!(support.length > 0.0)) {
    throw Error(
        "the model's input support has no distance scale: it was trained on one trajectory "
        "without a held-out one, so there was nothing to measure a new motion's distance by");
  }
  const double excess = std::max(d / support.length - 1.0, 0.0);
  return 1.0 / (1.0 + excess * excess);
}

Eigen::MatrixXd GatherRows(const data::Trajectory& t, const std::vector<std::string>& columns,
                           const std::vector<Eigen::Index>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()),
                      static_cast<Eigen::Index>(columns.size()));
  for (size_t j = 0; j < columns.size(); ++j) {
    const Eigen::Index c = t.ColumnIndex(columns[j]);
    for (size_t i = 0; i < rows.size(); ++i) {
      out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = t.values(rows[i], c);
    }
  }
  return out;
}

}  // namespace dynid::train
