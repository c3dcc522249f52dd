#include "dynid/train/prepared_data.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "dynid/core/error.h"
#include "dynid/data/columns.h"

namespace dynid::train {

std::vector<std::string> ResolveDataFiles(const DataSpec& spec) {
  std::error_code ec;
  if (!std::filesystem::is_directory(spec.dir, ec)) {
    if (std::filesystem::is_regular_file(spec.dir, ec)) return {spec.dir.string()};
    throw Error(fmt::format("data.dir '{}': no such folder", spec.dir.string()));
  }
  std::vector<std::string> files;
  for (const std::string& f : data::ListDataFiles(spec.dir.string())) {
    const std::string name = std::filesystem::path(f).filename().string();
    for (const std::string& glob : spec.files) {
      if (data::GlobMatch(glob, name)) {
        files.push_back(f);
        break;
      }
    }
  }
  if (files.empty()) {
    std::vector<std::string> names;
    for (const std::string& f : data::ListDataFiles(spec.dir.string())) {
      names.push_back(std::filesystem::path(f).filename().string());
    }
    std::string globs;
    for (const std::string& g : spec.files)
      globs += fmt::format("{}\"{}\"", globs.empty() ? "" : ", ", g);
    throw Error(fmt::format("data.dir '{}': no file matches data.files = [{}] (files: {})",
                            spec.dir.string(), globs, data::NameListForMessage(names)));
  }
  return files;
}

data::Dataset ReadRecordings(const std::vector<std::string>& files, const DataSpec& spec,
                             data::ReadSummary* summary) {
  data::ReadOptions o;
  o.on_bad_row = spec.on_bad_row;
  o.dt = spec.dt;
  return data::ReadDataset(files, o, summary);
}

namespace {

std::vector<std::string> Names(const data::Trajectory& t, const std::vector<std::string>& sel) {
  std::vector<std::string> out;
  for (Eigen::Index i : data::SelectColumns(t.columns, sel, t.source)) {
    out.push_back(t.columns[static_cast<size_t>(i)]);
  }
  return out;
}

}  // namespace

ColumnPlan PlanColumns(const data::Dataset& dataset, const DataSpec& spec,
                       ModelConfiguration configuration) {
  if (dataset.trajectories.empty()) throw Error("no trajectories to train on");
  const data::Trajectory& first = dataset.trajectories.front();
  ColumnPlan plan;
  plan.configuration = configuration;
  plan.inputs = Names(first, spec.inputs);
  plan.outputs = Names(first, spec.outputs);
  if (configuration != ModelConfiguration::kNid) {
    plan.rbd = Names(first, spec.rbd);
    if (plan.rbd.size() != plan.outputs.size()) {
      throw Error(fmt::format("{}: data.rbd selects {} columns for {} outputs", first.source,
                              plan.rbd.size(), plan.outputs.size()));
    }
    plan.inputs.insert(plan.inputs.end(), plan.rbd.begin(), plan.rbd.end());
  }
  for (const std::string& o : plan.outputs) {
    if (std::find(plan.inputs.begin(), plan.inputs.end(), o) != plan.inputs.end()) {
      throw Error(fmt::format("column '{}' is both an input and an output", o));
    }
  }
  return plan;
}

io::ColumnScaling FitScaling(const Normalization& kind, const data::Dataset& dataset,
                             const std::vector<std::string>& columns,
                             const std::vector<data::RowRef>& rows) {
  io::ColumnScaling s;
  s.kind = io::StringToScalingKind(NormalizationToString(kind));
  if (!kind) return s;
  std::vector<Eigen::Index> idx;
  idx.reserve(columns.size());
  for (const std::string& c : columns) idx.push_back(dataset.trajectories.front().ColumnIndex(c));
  data::Normalizer n = data::Normalizer::Fit(*kind, dataset, idx, rows);
  s.offset = Eigen::Map<const Eigen::VectorXd>(n.offset().data(), n.size());
  s.scale = Eigen::Map<const Eigen::VectorXd>(n.scale().data(), n.size());
  return s;
}

namespace {

double Scale(const io::ColumnScaling& s, Eigen::Index j, double v) {
  return s.kind == io::ScalingKind::kNone ? v : (v - s.offset(j)) / s.scale(j);
}

// One trajectory's normalised inputs and targets (and, for esid, its τ_RBD baseline).
template <typename Scalar>
PreparedTrajectory<Scalar> PrepareTrajectory(const data::Trajectory& t, const ColumnPlan& plan,
                                             const io::ColumnScaling& input_scaling,
                                             const io::ColumnScaling& output_scaling) {
  const bool esid = plan.configuration == ModelConfiguration::kEsid;
  const auto n_in = static_cast<int>(plan.inputs.size());
  const auto n_out = static_cast<int>(plan.outputs.size());
  PreparedTrajectory<Scalar> pt;
  pt.name = t.name;
  const Eigen::Index samples = t.rows();
  pt.X.resize(n_in, samples);
  for (int j = 0; j < n_in; ++j) {
    const Eigen::Index c = t.ColumnIndex(plan.inputs[static_cast<size_t>(j)]);
    for (Eigen::Index r = 0; r < samples; ++r) {
      pt.X(j, r) = static_cast<Scalar>(Scale(input_scaling, j, t.values(r, c)));
    }
  }
  pt.Y.resize(n_out, samples);
  pt.Y_raw.resize(n_out, samples);
  if (esid) pt.R.resize(n_out, samples);
  for (int j = 0; j < n_out; ++j) {
    const Eigen::Index c = t.ColumnIndex(plan.outputs[static_cast<size_t>(j)]);
    const Eigen::Index cr = esid ? t.ColumnIndex(plan.rbd[static_cast<size_t>(j)]) : -1;
    for (Eigen::Index r = 0; r < samples; ++r) {
      const double tau = t.values(r, c);
      const double target = esid ? tau - t.values(r, cr) : tau;
      pt.Y_raw(j, r) = tau;
      if (esid) pt.R(j, r) = t.values(r, cr);
      pt.Y(j, r) = static_cast<Scalar>(Scale(output_scaling, j, target));
    }
  }
  return pt;
}

}  // namespace

template <typename Scalar>
PreparedData<Scalar> Prepare(const data::Dataset& dataset, const ColumnPlan& plan,
                             const data::WindowOptions& window,
                             const io::ColumnScaling& input_scaling,
                             const io::ColumnScaling& output_scaling) {
  PreparedData<Scalar> p;
  p.columns = plan;
  p.window = window;
  p.input_scaling = input_scaling;
  p.output_scaling = output_scaling;
  p.trajectories.reserve(dataset.trajectories.size());
  for (const data::Trajectory& t : dataset.trajectories) {
    p.trajectories.push_back(PrepareTrajectory<Scalar>(t, plan, input_scaling, output_scaling));
  }
  return p;
}

namespace {

template <typename Scalar>
using MatrixMap = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;

// The outputs of the gathers: a matrix, resized when its shape changes, or a grow-only buffer.
template <typename Scalar>
MatrixMap<Scalar> Shape(Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* m, Eigen::Index rows,
                        Eigen::Index cols) {
  if (m->rows() != rows || m->cols() != cols) m->resize(rows, cols);
  return MatrixMap<Scalar>(m->data(), rows, cols);
}
template <typename Scalar>
MatrixMap<Scalar> Shape(BatchBuffer<Scalar>* b, Eigen::Index rows, Eigen::Index cols) {
  return b->Resize(rows, cols);
}

template <typename Scalar, typename Out>
void GatherWindowsInto(const PreparedData<Scalar>& data,
                       const std::vector<data::WindowIndex>& windows, size_t first, size_t count,
                       nn::InputLayout layout, Out* x_out, Out* y_out) {
  const int n_in = data.num_inputs();
  const int steps = data.window.length();
  const auto B = static_cast<Eigen::Index>(count);
  MatrixMap<Scalar> x = layout == nn::InputLayout::kSequence ? Shape(x_out, n_in, steps * B)
                                                             : Shape(x_out, n_in * steps, B);
  const int n_out = data.num_outputs();
  Scalar* y = y_out != nullptr ? Shape(y_out, n_out, B).data() : nullptr;
  for (Eigen::Index b = 0; b < B; ++b) {
    const data::WindowIndex& w = windows[first + static_cast<size_t>(b)];
    const PreparedTrajectory<Scalar>& t = data.trajectories[static_cast<size_t>(w.trajectory)];
    const Scalar* src = t.X.data() + w.start * n_in;  // steps consecutive columns
    if (layout == nn::InputLayout::kSequence) {
      for (int s = 0; s < steps; ++s) {
        std::memcpy(x.data() + (s * B + b) * n_in, src + s * n_in, sizeof(Scalar) * n_in);
      }
    } else {
      std::memcpy(x.data() + b * n_in * steps, src, sizeof(Scalar) * n_in * steps);
    }
    if (y != nullptr) MatrixMap<Scalar>(y + b * n_out, n_out, 1) = t.Y.col(w.target);
  }
}

template <typename Scalar, typename Out>
Eigen::Index GatherSeriesInto(const PreparedData<Scalar>& data,
                              const std::vector<SeriesIndex>& order, size_t first, size_t count,
                              Out* x_out, Out* y_out, Out* mask_out) {
  const auto B = static_cast<Eigen::Index>(count);
  Eigen::Index T = 0, real = 0;
  for (size_t i = first; i < first + count; ++i) {
    T = std::max(T, order[i].length);
    real += order[i].length;
  }
  MatrixMap<Scalar> x = Shape(x_out, data.num_inputs(), T * B);
  MatrixMap<Scalar> y = Shape(y_out, data.num_outputs(), T * B);
  MatrixMap<Scalar> mask = Shape(mask_out, 1, T * B);
  x.setZero();
  y.setZero();
  mask.setZero();
  for (Eigen::Index b = 0; b < B; ++b) {
    const SeriesIndex& s = order[first + static_cast<size_t>(b)];
    const PreparedTrajectory<Scalar>& t = data.trajectories[static_cast<size_t>(s.trajectory)];
    for (Eigen::Index k = 0; k < s.length; ++k) {
      x.col(k * B + b) = t.X.col(s.start + k);
      y.col(k * B + b) = t.Y.col(s.start + k);
      mask(0, k * B + b) = static_cast<Scalar>(1);
    }
  }
  return real;
}

}  // namespace

template <typename Scalar>
void GatherWindows(const PreparedData<Scalar>& data, const std::vector<data::WindowIndex>& windows,
                   size_t first, size_t count, nn::InputLayout layout,
                   Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* x,
                   Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* y) {
  GatherWindowsInto(data, windows, first, count, layout, x, y);
}

template <typename Scalar>
void GatherWindows(const PreparedData<Scalar>& data, const std::vector<data::WindowIndex>& windows,
                   size_t first, size_t count, nn::InputLayout layout, BatchBuffer<Scalar>* x,
                   BatchBuffer<Scalar>* y) {
  GatherWindowsInto(data, windows, first, count, layout, x, y);
}

std::vector<SeriesIndex> SeriesOfWindows(const std::vector<data::WindowIndex>& windows) {
  std::vector<std::pair<int, Eigen::Index>> rows;
  rows.reserve(windows.size());
  for (const data::WindowIndex& w : windows) rows.emplace_back(w.trajectory, w.target);
  std::sort(rows.begin(), rows.end());
  std::vector<SeriesIndex> out;
  for (const auto& [trajectory, row] : rows) {
    if (!out.empty() && out.back().trajectory == trajectory &&
        out.back().start + out.back().length == row) {
      ++out.back().length;
    } else {
      out.push_back({trajectory, row, 1});
    }
  }
  return out;
}

template <typename Scalar>
Eigen::Index GatherSeries(const PreparedData<Scalar>& data, const std::vector<SeriesIndex>& order,
                          size_t first, size_t count,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* x,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* y,
                          Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>* mask) {
  return GatherSeriesInto(data, order, first, count, x, y, mask);
}

template <typename Scalar>
Eigen::Index GatherSeries(const PreparedData<Scalar>& data, const std::vector<SeriesIndex>& order,
                          size_t first, size_t count, BatchBuffer<Scalar>* x,
                          BatchBuffer<Scalar>* y, BatchBuffer<Scalar>* mask) {
  return GatherSeriesInto(data, order, first, count, x, y, mask);
}

template PreparedData<float> Prepare<float>(const data::Dataset&, const ColumnPlan&,
                                            const data::WindowOptions&, const io::ColumnScaling&,
                                            const io::ColumnScaling&);
template PreparedData<double> Prepare<double>(const data::Dataset&, const ColumnPlan&,
                                              const data::WindowOptions&, const io::ColumnScaling&,
                                              const io::ColumnScaling&);
template void GatherWindows<float>(const PreparedData<float>&,
                                   const std::vector<data::WindowIndex>&, size_t, size_t,
                                   nn::InputLayout, Eigen::MatrixXf*, Eigen::MatrixXf*);
template void GatherWindows<double>(const PreparedData<double>&,
                                    const std::vector<data::WindowIndex>&, size_t, size_t,
                                    nn::InputLayout, Eigen::MatrixXd*, Eigen::MatrixXd*);
template Eigen::Index GatherSeries<float>(const PreparedData<float>&,
                                          const std::vector<SeriesIndex>&, size_t, size_t,
                                          Eigen::MatrixXf*, Eigen::MatrixXf*, Eigen::MatrixXf*);
template void GatherWindows<float>(const PreparedData<float>&,
                                   const std::vector<data::WindowIndex>&, size_t, size_t,
                                   nn::InputLayout, BatchBuffer<float>*, BatchBuffer<float>*);
template Eigen::Index GatherSeries<float>(const PreparedData<float>&,
                                          const std::vector<SeriesIndex>&, size_t, size_t,
                                          BatchBuffer<float>*, BatchBuffer<float>*,
                                          BatchBuffer<float>*);

}  // namespace dynid::train
