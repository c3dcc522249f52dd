#include "dynid/data/normalizer.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"

namespace dynid::data {

std::string NormalizerKindToString(NormalizerKind k) {
  switch (k) {
    case NormalizerKind::kMinMax01:
      return "minmax01";
    case NormalizerKind::kMinMaxSymmetric:
      return "minmax11";
    default:
      return "zscore";
  }
}

NormalizerKind StringToNormalizerKind(std::string_view s) {
  NormalizerKind k = NormalizerKind::kZScore;
  if (FromName(s, kAllNormalizerKinds, NormalizerKindToString, &k)) return k;
  throw Error(fmt::format("unknown normaliser '{}' (expected zscore, minmax01 or minmax11)", s));
}

std::vector<RowRef> InputRows(const std::vector<WindowIndex>& windows,
                              const WindowOptions& options) {
  std::vector<RowRef> rows;
  rows.reserve(windows.size());
  for (const WindowIndex& w : windows) {
    for (Eigen::Index s = 0; s < options.length(); ++s) rows.push_back({w.trajectory, w.start + s});
  }
  std::sort(rows.begin(), rows.end());
  rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  return rows;
}

std::vector<RowRef> TargetRows(const std::vector<WindowIndex>& windows) {
  std::vector<RowRef> rows;
  rows.reserve(windows.size());
  for (const WindowIndex& w : windows) rows.push_back({w.trajectory, w.target});
  std::sort(rows.begin(), rows.end());
  rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  return rows;
}

Normalizer::Normalizer(NormalizerKind kind, std::vector<double> offset, std::vector<double> scale)
    : kind_(kind), offset_(std::move(offset)), scale_(std::move(scale)) {
  if (offset_.size() != scale_.size()) {
    throw Error(fmt::format("normaliser: {} offsets but {} scales", offset_.size(), scale_.size()));
  }
  for (std::size_t j = 0; j < scale_.size(); ++j) {
    if (!std::isfinite(offset_[j]) || !std::isfinite(scale_[j]) || !(scale_[j] > 0.0)) {
      throw Error(
          fmt::format("normaliser: column {} has offset {} and scale {} (need finite, "
                      "scale > 0)",
                      j, offset_[j], scale_[j]));
    }
  }
}

namespace {

// Accumulates per-column statistics row by row (Welford for the variance: stable for large
// offsets such as joint angles far from 0).
struct ColumnStats {
  explicit ColumnStats(std::size_t n) : mean(n, 0.0), m2(n, 0.0), min(n, 0.0), max(n, 0.0) {}
  void Add(std::size_t j, double x) {
    if (count_row == 1) {
      min[j] = max[j] = x;
    } else {
      min[j] = std::min(min[j], x);
      max[j] = std::max(max[j], x);
    }
    const double delta = x - mean[j];
    mean[j] += delta / static_cast<double>(count_row);
    m2[j] += delta * (x - mean[j]);
  }
  std::size_t count_row = 0;
  std::vector<double> mean, m2, min, max;
};

Normalizer FromStats(NormalizerKind kind, const ColumnStats& s) {
  const std::size_t n = s.mean.size();
  std::vector<double> offset(n), scale(n);
  for (std::size_t j = 0; j < n; ++j) {
    switch (kind) {
      case NormalizerKind::kZScore:
        offset[j] = s.mean[j];
        scale[j] = std::sqrt(s.m2[j] / static_cast<double>(s.count_row));
        break;
      case NormalizerKind::kMinMax01:
        offset[j] = s.min[j];
        scale[j] = s.max[j] - s.min[j];
        break;
      case NormalizerKind::kMinMaxSymmetric:
        offset[j] = 0.5 * (s.max[j] + s.min[j]);
        scale[j] = 0.5 * (s.max[j] - s.min[j]);
        break;
    }
    if (!(scale[j] > 0.0)) scale[j] = 1.0;
  }
  return {kind, std::move(offset), std::move(scale)};
}

void CheckColumns(const Trajectory& t, const std::vector<Eigen::Index>& columns) {
  for (Eigen::Index c : columns) {
    if (c < 0 || c >= t.values.cols()) {
      throw Error(fmt::format("normaliser: column {} out of range in {} ({} columns)", c,
                              t.source.empty() ? t.name : t.source, t.values.cols()));
    }
  }
}

void CheckFinite(double x, std::size_t j) {
  if (!std::isfinite(x))
    throw Error(fmt::format("normaliser fit: non-finite value in column {}", j));
}

}  // namespace

Normalizer Normalizer::Fit(NormalizerKind kind, const Eigen::Ref<const Eigen::MatrixXd>& samples) {
  if (samples.rows() == 0) throw Error("normaliser fit: no samples");
  ColumnStats s(static_cast<std::size_t>(samples.cols()));
  for (Eigen::Index i = 0; i < samples.rows(); ++i) {
    ++s.count_row;
    for (Eigen::Index j = 0; j < samples.cols(); ++j) {
      CheckFinite(samples(i, j), static_cast<std::size_t>(j));
      s.Add(static_cast<std::size_t>(j), samples(i, j));
    }
  }
  return FromStats(kind, s);
}

namespace {

ColumnStats AccumulateRows(const Dataset& dataset, const std::vector<Eigen::Index>& columns,
                           const std::vector<RowRef>& rows) {
  if (rows.empty()) throw Error("normaliser fit: no rows");
  ColumnStats s(columns.size());
  for (const RowRef& r : rows) {
    if (r.trajectory < 0 || static_cast<std::size_t>(r.trajectory) >= dataset.trajectories.size()) {
      throw Error(fmt::format("normaliser fit: trajectory {} out of range", r.trajectory));
    }
    const Trajectory& t = dataset.trajectories[static_cast<std::size_t>(r.trajectory)];
    if (r.row < 0 || r.row >= t.rows()) {
      throw Error(fmt::format("normaliser fit: row {} out of range in {}", r.row, t.name));
    }
    ++s.count_row;
    for (std::size_t j = 0; j < columns.size(); ++j) {
      if (columns[j] < 0 || columns[j] >= t.values.cols()) {
        throw Error(
            fmt::format("normaliser fit: column {} out of range in {}", columns[j], t.name));
      }
      const double x = t.values(r.row, columns[j]);
      CheckFinite(x, j);
      s.Add(j, x);
    }
  }
  return s;
}

}  // namespace

ColumnSummary SummarizeColumns(const Dataset& dataset, const std::vector<Eigen::Index>& columns,
                               const std::vector<RowRef>& rows) {
  const ColumnStats s = AccumulateRows(dataset, columns, rows);
  ColumnSummary out{s.mean, std::vector<double>(s.mean.size()), s.min, s.max};
  for (std::size_t j = 0; j < s.mean.size(); ++j) {
    out.std[j] = std::sqrt(s.m2[j] / static_cast<double>(s.count_row));
  }
  return out;
}

Normalizer Normalizer::Fit(NormalizerKind kind, const Dataset& dataset,
                           const std::vector<Eigen::Index>& columns,
                           const std::vector<RowRef>& rows) {
  return FromStats(kind, AccumulateRows(dataset, columns, rows));
}

void Normalizer::Transform(Eigen::Ref<Eigen::MatrixXd> x) const {
  if (x.cols() != size()) {
    throw Error(fmt::format("normaliser has {} columns, data has {}", size(), x.cols()));
  }
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    x.col(j).array() = (x.col(j).array() - offset_[j]) / scale_[j];
  }
}

void Normalizer::InverseTransform(Eigen::Ref<Eigen::MatrixXd> x) const {
  if (x.cols() != size()) {
    throw Error(fmt::format("normaliser has {} columns, data has {}", size(), x.cols()));
  }
  for (Eigen::Index j = 0; j < x.cols(); ++j) {
    x.col(j).array() = x.col(j).array() * scale_[j] + offset_[j];
  }
}

void Normalizer::Transform(Dataset* dataset, const std::vector<Eigen::Index>& columns) const {
  if (static_cast<Eigen::Index>(columns.size()) != size()) {
    throw Error(fmt::format("normaliser has {} columns, {} given", size(), columns.size()));
  }
  for (Trajectory& t : dataset->trajectories) {
    CheckColumns(t, columns);
    for (std::size_t j = 0; j < columns.size(); ++j) {
      t.values.col(columns[j]).array() =
          (t.values.col(columns[j]).array() - offset_[j]) / scale_[j];
    }
  }
}

void Normalizer::InverseTransform(Dataset* dataset,
                                  const std::vector<Eigen::Index>& columns) const {
  if (static_cast<Eigen::Index>(columns.size()) != size()) {
    throw Error(fmt::format("normaliser has {} columns, {} given", size(), columns.size()));
  }
  for (Trajectory& t : dataset->trajectories) {
    CheckColumns(t, columns);
    for (std::size_t j = 0; j < columns.size(); ++j) {
      t.values.col(columns[j]).array() = t.values.col(columns[j]).array() * scale_[j] + offset_[j];
    }
  }
}

}  // namespace dynid::data
