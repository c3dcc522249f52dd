// Where the training data lie row by row, for the nearest-row shrinkage of ESID residuals
// (issue 17: a residual shrunk towards zero where the input is far from the training data).
//
// The per-column range of the training data (InputEnvelope) misses a motion that stays inside
// every column's range but combines the columns as no training row does: Baxter's
// point-to-point recording lies inside the helices' joint ranges almost everywhere, yet its
// median distance to the nearest helix row is 5–6× that of a held-out helix. The support keeps
// a subsample of the training rows and the distance a held-out trajectory of the training kind
// keeps from them (ℓ), so that a prediction can tell "like the training data" from "new".
#ifndef DYNID_TRAIN_INPUT_SUPPORT_H_
#define DYNID_TRAIN_INPUT_SUPPORT_H_

#include <Eigen/Core>

#include <string>
#include <vector>

#include "dynid/data/normalizer.h"
#include "dynid/data/trajectory.h"

namespace dynid::train {

struct InputSupport {
  std::vector<std::string> columns;  // the columns distances are measured in (raw units)
  Eigen::VectorXd scale;             // per column: the unit of distance (training std; 1 if 0)
  Eigen::MatrixXd rows;              // support rows × columns: training rows, every stride-th
  int stride = 1;                    // which training rows were kept
  // ℓ: kQuantile of the nearest-row distances of held-out rows (see FitSupport); 0 when the
  // training data had no held-out trajectory to measure it on.
  double length = 0.0;
  bool empty() const { return rows.rows() == 0; }
};

// At most this many training rows are kept (the stride grows with the data): 16384 rows of
// 14 columns are 1.8 MB in the model file and a nearest-row query over them costs ~0.2 Mflop.
inline constexpr Eigen::Index kMaxSupportRows = 16384;
// ℓ's quantile: 95% of a held-out trajectory of the training kind lies within ℓ of the others.
inline constexpr double kSupportQuantile = 0.95;

// The support of `columns` over `train_rows` of `dataset`. ℓ is measured on `held_out_rows`
// when given (the validation rows of a split by whole trajectories): their distances to the
// training rows. Otherwise, with two or more training trajectories, each training trajectory's
// rows are measured against the other trajectories' rows (leave one trajectory out). The
// support rows are the training rows and the held-out ones, every stride-th of each.
InputSupport FitSupport(const data::Dataset& dataset, const std::vector<std::string>& columns,
                        const std::vector<data::RowRef>& train_rows,
                        const std::vector<data::RowRef>& held_out_rows);

// The distance of each row of `x` (queries × columns, raw units) to its nearest support row,
// in the support's scaled units (Euclidean over the columns divided by `scale`).
Eigen::VectorXd NearestSupportDistances(const InputSupport& support, const Eigen::MatrixXd& x);

// The residual's gain at distance d: 1 within ℓ, then 1 / (1 + (d/ℓ − 1)²): halved at 2ℓ,
// a fifth at 3ℓ. Throws dynid::Error when the support has no ℓ.
double SupportGain(const InputSupport& support, double d);

// The rows `rows` of `columns` of trajectory `t`, as a rows × columns matrix.
Eigen::MatrixXd GatherRows(const data::Trajectory& t, const std::vector<std::string>& columns,
                           const std::vector<Eigen::Index>& rows);

}  // namespace dynid::train

#endif  // DYNID_TRAIN_INPUT_SUPPORT_H_
