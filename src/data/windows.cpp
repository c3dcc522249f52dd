#include "dynid/data/windows.h"

#include <fmt/format.h>

#include <algorithm>

#include "dynid/core/error.h"

namespace dynid::data {

bool WindowOptions::IsValid(std::string* error) const {
  auto fail = [error](std::string m) {
    if (error != nullptr) *error = std::move(m);
    return false;
  };
  if (past < 0) return fail(fmt::format("window past must be >= 0, got {}", past));
  if (future < 0) return fail(fmt::format("window future must be >= 0, got {}", future));
  if (stride < 1) return fail(fmt::format("window stride must be >= 1, got {}", stride));
  return true;
}

Eigen::Index CountWindows(Eigen::Index rows, const WindowOptions& o) {
  const Eigen::Index first = std::max<Eigen::Index>(o.past, -o.target_offset);
  const Eigen::Index last = std::min<Eigen::Index>(rows - 1 - o.future, rows - 1 - o.target_offset);
  if (last < first) return 0;
  return (last - first) / o.stride + 1;
}

std::vector<WindowIndex> MakeWindows(const Dataset& dataset, const WindowOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  Eigen::Index total = 0;
  for (const Trajectory& t : dataset.trajectories) total += CountWindows(t.rows(), options);
  std::vector<WindowIndex> windows;
  windows.reserve(static_cast<std::size_t>(total));
  const Eigen::Index first = std::max<Eigen::Index>(options.past, -options.target_offset);
  for (std::size_t i = 0; i < dataset.trajectories.size(); ++i) {
    const Eigen::Index n = CountWindows(dataset.trajectories[i].rows(), options);
    for (Eigen::Index w = 0; w < n; ++w) {
      const Eigen::Index anchor = first + w * options.stride;
      windows.push_back(
          {static_cast<int>(i), anchor - options.past, anchor + options.target_offset});
    }
  }
  return windows;
}

namespace {

// The values of window b's trajectory; throws unless the window lies inside it.
const Eigen::MatrixXd& WindowValues(const Dataset& dataset, const WindowIndex& w, Eigen::Index b,
                                    Eigen::Index length) {
  if (w.trajectory < 0 || static_cast<std::size_t>(w.trajectory) >= dataset.trajectories.size()) {
    throw Error(fmt::format("GatherBatch: window {} names trajectory {} of {}", b, w.trajectory,
                            dataset.trajectories.size()));
  }
  const Eigen::MatrixXd& v = dataset.trajectories[static_cast<std::size_t>(w.trajectory)].values;
  if (w.start < 0 || w.start + length > v.rows() || w.target < 0 || w.target >= v.rows()) {
    throw Error(
        fmt::format("GatherBatch: window {} (rows {}..{}, target {}) is outside "
                    "trajectory {} ({} rows)",
                    b, w.start, w.start + length - 1, w.target, w.trajectory, v.rows()));
  }
  return v;
}

}  // namespace

template <typename Scalar>
void GatherBatch(const Dataset& dataset, const WindowOptions& options,
                 std::span<const WindowIndex> windows, std::span<const Eigen::Index> input_columns,
                 std::span<const Eigen::Index> output_columns,
                 Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* inputs,
                 Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* targets) {
  const auto batch = static_cast<Eigen::Index>(windows.size());
  const auto n_in = static_cast<Eigen::Index>(input_columns.size());
  const auto n_out = static_cast<Eigen::Index>(output_columns.size());
  const Eigen::Index length = options.length();
  if (inputs->rows() != length * n_in || inputs->cols() != batch) {
    throw Error(fmt::format("GatherBatch: inputs must be {}x{}, got {}x{}", length * n_in, batch,
                            inputs->rows(), inputs->cols()));
  }
  if (targets != nullptr && (targets->rows() != n_out || targets->cols() != batch)) {
    throw Error(fmt::format("GatherBatch: targets must be {}x{}, got {}x{}", n_out, batch,
                            targets->rows(), targets->cols()));
  }
  for (Eigen::Index b = 0; b < batch; ++b) {
    const WindowIndex& w = windows[static_cast<std::size_t>(b)];
    const Eigen::MatrixXd& v = WindowValues(dataset, w, b, length);
    for (Eigen::Index j = 0; j < n_in; ++j) {
      const Eigen::Index c = input_columns[static_cast<std::size_t>(j)];
      if (c < 0 || c >= v.cols())
        throw Error(fmt::format("GatherBatch: input column {} out of range", c));
      for (Eigen::Index s = 0; s < length; ++s) {
        (*inputs)(s * n_in + j, b) = static_cast<Scalar>(v(w.start + s, c));
      }
    }
    if (targets != nullptr) {
      for (Eigen::Index j = 0; j < n_out; ++j) {
        const Eigen::Index c = output_columns[static_cast<std::size_t>(j)];
        if (c < 0 || c >= v.cols())
          throw Error(fmt::format("GatherBatch: output column {} out of range", c));
        (*targets)(j, b) = static_cast<Scalar>(v(w.target, c));
      }
    }
  }
}

template void GatherBatch<float>(const Dataset&, const WindowOptions&, std::span<const WindowIndex>,
                                 std::span<const Eigen::Index>, std::span<const Eigen::Index>,
                                 Eigen::MatrixXf*, Eigen::MatrixXf*);
template void GatherBatch<double>(const Dataset&, const WindowOptions&,
                                  std::span<const WindowIndex>, std::span<const Eigen::Index>,
                                  std::span<const Eigen::Index>, Eigen::MatrixXd*,
                                  Eigen::MatrixXd*);

}  // namespace dynid::data
