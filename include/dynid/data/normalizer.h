// Per-column normalisers fitted on training rows only: z-score and min–max.
// Every kind is the affine map  x' = (x - offset) / scale  per column, so a model file stores a
// normaliser as its kind and two plain vectors (offset, scale):
//   z-score          offset = mean, scale = standard deviation (population, divisor n)
//   min-max [0, 1]   offset = min,  scale = max - min
//   min-max [-1, 1]  offset = (max + min) / 2, scale = (max - min) / 2
// A constant column (scale 0) gets scale 1, so it maps to 0 (z-score, [-1, 1]) or stays at
// x - min = 0 ([0, 1]) instead of dividing by zero.
#ifndef DYNID_DATA_NORMALIZER_H_
#define DYNID_DATA_NORMALIZER_H_

#include <Eigen/Core>

#include <string>
#include <string_view>
#include <vector>

#include "dynid/data/trajectory.h"
#include "dynid/data/windows.h"

namespace dynid::data {

enum class NormalizerKind { kZScore, kMinMax01, kMinMaxSymmetric };
inline constexpr NormalizerKind kAllNormalizerKinds[] = {
    NormalizerKind::kZScore, NormalizerKind::kMinMax01, NormalizerKind::kMinMaxSymmetric};
std::string NormalizerKindToString(NormalizerKind k);       // "zscore", "minmax01", "minmax11"
NormalizerKind StringToNormalizerKind(std::string_view s);  // throws dynid::Error

// A row of a trajectory: (trajectory index, row index).
struct RowRef {
  int trajectory = 0;
  Eigen::Index row = 0;
  bool operator<(const RowRef& o) const {
    return trajectory != o.trajectory ? trajectory < o.trajectory : row < o.row;
  }
  bool operator==(const RowRef& o) const { return trajectory == o.trajectory && row == o.row; }
};

// The distinct rows read as inputs by `windows` (each row once, sorted), e.g. the training
// windows of a split: fit input normalisers on these.
std::vector<RowRef> InputRows(const std::vector<WindowIndex>& windows,
                              const WindowOptions& options);
// The distinct target rows of `windows` (sorted): fit output normalisers on these.
std::vector<RowRef> TargetRows(const std::vector<WindowIndex>& windows);

// Per-column statistics of the listed rows of `dataset` (feature j = columns[j]): mean,
// population standard deviation, min and max, as measured (the fits below then replace a zero
// spread by 1). Throws dynid::Error for no rows, a row, trajectory or column out of range, or a
// value that is not finite.
struct ColumnSummary {
  std::vector<double> mean, std, min, max;
};
ColumnSummary SummarizeColumns(const Dataset& dataset, const std::vector<Eigen::Index>& columns,
                               const std::vector<RowRef>& rows);

class Normalizer {
 public:
  Normalizer() = default;
  // From stored vectors; throws dynid::Error if sizes differ or a scale is not finite and > 0.
  Normalizer(NormalizerKind kind, std::vector<double> offset, std::vector<double> scale);

  // Fits on the rows of `samples` (rows = samples, columns = features). Throws if empty or
  // not finite.
  static Normalizer Fit(NormalizerKind kind, const Eigen::Ref<const Eigen::MatrixXd>& samples);
  // Fits columns `columns` of the listed rows of `dataset` (feature j = columns[j]).
  static Normalizer Fit(NormalizerKind kind, const Dataset& dataset,
                        const std::vector<Eigen::Index>& columns, const std::vector<RowRef>& rows);

  NormalizerKind kind() const { return kind_; }
  Eigen::Index size() const { return static_cast<Eigen::Index>(offset_.size()); }
  const std::vector<double>& offset() const { return offset_; }
  const std::vector<double>& scale() const { return scale_; }

  // In place on a samples × features matrix (columns = features, as Trajectory::values).
  // Throws if x.cols() != size().
  void Transform(Eigen::Ref<Eigen::MatrixXd> x) const;
  void InverseTransform(Eigen::Ref<Eigen::MatrixXd> x) const;
  // In place on columns `columns` of every trajectory (feature j = columns[j]).
  void Transform(Dataset* dataset, const std::vector<Eigen::Index>& columns) const;
  void InverseTransform(Dataset* dataset, const std::vector<Eigen::Index>& columns) const;

 private:
  NormalizerKind kind_ = NormalizerKind::kZScore;
  std::vector<double> offset_;
  std::vector<double> scale_;
};

}  // namespace dynid::data

#endif  // DYNID_DATA_NORMALIZER_H_
