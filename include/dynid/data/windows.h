// Windows for many-to-one models, as indices into a Dataset (no copy of the windowed data).
//
// A window with anchor row a of one trajectory takes the input rows [a - past, a + future]
// (length = past + future + 1) and the target row a + target_offset. With future = 0 the
// target is target_offset steps after the window's last input (the hexapod study's m = 2);
// with past = future and target_offset = 0 the window is centred on its target (BRNN).
// Anchors run a = a0, a0 + stride, ... over every anchor whose input rows and target row lie
// inside the trajectory, so windows never cross trajectory boundaries:
//   a0 = max(past, -target_offset),  a <= min(rows - 1 - future, rows - 1 - target_offset).
#ifndef DYNID_DATA_WINDOWS_H_
#define DYNID_DATA_WINDOWS_H_

#include <Eigen/Core>

#include <span>
#include <string>
#include <vector>

#include "dynid/data/trajectory.h"

namespace dynid::data {

struct WindowOptions {
  int past = 0;           // P: input samples before the anchor
  int future = 0;         // F: input samples after the anchor
  int stride = 1;         // S: anchor step
  int target_offset = 0;  // m: target row = anchor + m (may be negative)
  int length() const { return past + future + 1; }
  bool IsValid(std::string* error) const;
};

struct WindowIndex {
  int trajectory = 0;       // index in Dataset::trajectories
  Eigen::Index start = 0;   // first input row (anchor - past)
  Eigen::Index target = 0;  // target row
};

// Number of windows of a trajectory with `rows` rows (0 if it is too short).
Eigen::Index CountWindows(Eigen::Index rows, const WindowOptions& options);

// All windows of all trajectories, trajectory by trajectory, anchors increasing.
// Throws dynid::Error if the options are invalid.
std::vector<WindowIndex> MakeWindows(const Dataset& dataset, const WindowOptions& options);

// Gathers a batch into preallocated matrices, one column per window (batch = windows.size()):
//   inputs  (length * input_columns.size()) × batch, time-major: entry (s * n_in + j, b) is
//           column input_columns[j] at row start + s of window b (so a column reshapes to an
//           n_in × length matrix, one time step per column);
//   targets output_columns.size() × batch: the target row of each window.
// `targets` may be null. Throws dynid::Error on wrong matrix sizes or out-of-range indices.
// Scalar is float or double.
template <typename Scalar>
void GatherBatch(const Dataset& dataset, const WindowOptions& options,
                 std::span<const WindowIndex> windows, std::span<const Eigen::Index> input_columns,
                 std::span<const Eigen::Index> output_columns,
                 Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* inputs,
                 Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* targets);

}  // namespace dynid::data

#endif  // DYNID_DATA_WINDOWS_H_
