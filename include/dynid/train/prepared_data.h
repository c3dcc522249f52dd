// A training or evaluation dataset in the form the trainer consumes: recordings read and
// checked (data module), columns resolved for the configuration (NID / SID / ESID), windows
// cut, and every trajectory normalised once into contiguous float (or double) matrices so a
// batch is gathered with memcpy-sized copies.
#ifndef DYNID_TRAIN_PREPARED_DATA_H_
#define DYNID_TRAIN_PREPARED_DATA_H_

#include <string>
#include <vector>

#include "dynid/data/normalizer.h"
#include "dynid/data/reader.h"
#include "dynid/data/trajectory.h"
#include "dynid/data/windows.h"
#include "dynid/io/model_file.h"
#include "dynid/nn/model.h"
#include "dynid/train/train_config.h"

namespace dynid::train {

// Which columns feed a model and what it learns.
struct ColumnPlan {
  std::vector<std::string> inputs;   // model inputs (q, q̇, and τ_RBD for sid/esid)
  std::vector<std::string> outputs;  // measured targets τ
  std::vector<std::string> rbd;      // τ_RBD, one per output (esid: added back to predictions)
  ModelConfiguration configuration = ModelConfiguration::kNid;
};

// Data files of `spec`: the files of spec.dir matching spec.files (sorted). Throws
// dynid::Error naming the folder when it is missing or nothing matches.
std::vector<std::string> ResolveDataFiles(const DataSpec& spec);

// Reads files with the reader options of `spec` (bad-row policy, dt).
data::Dataset ReadRecordings(const std::vector<std::string>& files, const DataSpec& spec,
                             data::ReadSummary* summary);

// Resolves the column selectors of `spec` against the dataset's columns for `configuration`.
ColumnPlan PlanColumns(const data::Dataset& dataset, const DataSpec& spec,
                       ModelConfiguration configuration);

// One trajectory, normalised: X is n_in × rows, Y is n_out × rows (targets: τ, or τ − τ_RBD
// for esid), R is n_out × rows of τ_RBD (esid only, unnormalised, double).
template <typename Scalar>
struct PreparedTrajectory {
  std::string name;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> X;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> Y;
  Eigen::MatrixXd R;
  Eigen::MatrixXd Y_raw;  // measured τ, unnormalised (evaluation)
};

template <typename Scalar>
struct PreparedData {
  ColumnPlan columns;
  data::WindowOptions window;
  io::ColumnScaling input_scaling;
  io::ColumnScaling output_scaling;
  std::vector<PreparedTrajectory<Scalar>> trajectories;

  int num_inputs() const { return static_cast<int>(columns.inputs.size()); }
  int num_outputs() const { return static_cast<int>(columns.outputs.size()); }
};

// Value v of column j back in the column's own units (unchanged for kind "none").
inline double Denormalize(const io::ColumnScaling& s, Eigen::Index j, double v) {
  return s.kind == io::ScalingKind::kNone ? v : s.offset(j) + s.scale(j) * v;
}

// Normalised prediction v of output j for row `row` of t in the output's own units:
// denormalised, then τ_RBD added back when t carries it (esid). Training's validation metrics
// and evaluation's predictions both convert through here, so they agree bit for bit.
template <typename Scalar>
double PredictionInUnits(const io::ColumnScaling& s, const PreparedTrajectory<Scalar>& t,
                         Eigen::Index j, Eigen::Index row, double v) {
  v = Denormalize(s, j, v);
  if (t.R.size() > 0) v += t.R(j, row);
  return v;
}

// Normalisation statistics of the given columns over the rows that `windows` use (inputs) or
// target (outputs): fitted on the training part only.
io::ColumnScaling FitScaling(const Normalization& kind, const data::Dataset& dataset,
                             const std::vector<std::string>& columns,
                             const std::vector<data::RowRef>& rows);

// Applies the plan and the scalings to every trajectory. Throws dynid::Error naming the
// trajectory and column when one is missing.
template <typename Scalar>
PreparedData<Scalar> Prepare(const data::Dataset& dataset, const ColumnPlan& plan,
                             const data::WindowOptions& window,
                             const io::ColumnScaling& input_scaling,
                             const io::ColumnScaling& output_scaling);

// A batch matrix over storage that only grows: a training step reuses it for batches of any
// shape up to the largest seen (the epoch's short last batch, series padded to different
// lengths) without allocating, where an Eigen matrix reallocates on every change of size.
template <typename Scalar>
class BatchBuffer {
 public:
  using Map = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  using ConstMap = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  // The rows × cols view, column-major over the first rows·cols scalars of the storage.
  Map Resize(Eigen::Index rows, Eigen::Index cols) {
    if (storage_.size() < rows * cols) storage_.resize(rows * cols);
    rows_ = rows;
    cols_ = cols;
    return Map(storage_.data(), rows_, cols_);
  }
  // The view of the last Resize.
  ConstMap view() const { return ConstMap(storage_.data(), rows_, cols_); }
  const Scalar* data() const { return storage_.data(); }
  Eigen::Index rows() const { return rows_; }
  Eigen::Index cols() const { return cols_; }

 private:
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> storage_;
  Eigen::Index rows_ = 0;
  Eigen::Index cols_ = 0;
};

// Gathers windows into the model's input layout (nn/model.h) and their targets
// (n_out × B). x and y are resized only when the batch size changes. y may be null.
template <typename Scalar>
void GatherWindows(const PreparedData<Scalar>& data, const std::vector<data::WindowIndex>& windows,
                   size_t first, size_t count, nn::InputLayout layout,
                   Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* x,
                   Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* y);
// The same into grow-only buffers (TrainingStep): no allocation once the largest batch was seen.
template <typename Scalar>
void GatherWindows(const PreparedData<Scalar>& data, const std::vector<data::WindowIndex>& windows,
                   size_t first, size_t count, nn::InputLayout layout, BatchBuffer<Scalar>* x,
                   BatchBuffer<Scalar>* y);

// data.sequence = "series": one series, the rows [start, start + length) of a trajectory.
struct SeriesIndex {
  int trajectory = 0;
  Eigen::Index start = 0;
  Eigen::Index length = 0;
};

// The series of single-sample windows (past = future = 0): each maximal run of consecutive
// target rows of one trajectory (a whole file under split.kind = "trajectory", the two parts
// under "chronological"), trajectory by trajectory.
std::vector<SeriesIndex> SeriesOfWindows(const std::vector<data::WindowIndex>& windows);

// Gathers series order[first, first + count) right-padded to the longest, T steps:
// x num_inputs × (T · B) in the kSequence layout (zeros in the padding), y num_outputs × (T · B)
// and mask 1 × (T · B) (1 on real steps, 0 on padding), column t·B + b step t of series b.
// Returns the number of real steps. Matrices are resized only when their shapes change.
template <typename Scalar>
Eigen::Index GatherSeries(const PreparedData<Scalar>& data, const std::vector<SeriesIndex>& order,
                          size_t first, size_t count,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* x,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* y,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* mask);
template <typename Scalar>
Eigen::Index GatherSeries(const PreparedData<Scalar>& data, const std::vector<SeriesIndex>& order,
                          size_t first, size_t count, BatchBuffer<Scalar>* x,
                          BatchBuffer<Scalar>* y, BatchBuffer<Scalar>* mask);

}  // namespace dynid::train

#endif  // DYNID_TRAIN_PREPARED_DATA_H_
