// Checkpoints of Adam training (checkpoint.h5) and the data fingerprint --resume checks.
#include "train/trainer_internal.h"

#include <fmt/format.h>

#include <algorithm>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/config.h"
#include "dynid/io/h5_file.h"

namespace dynid::train::internal {

std::filesystem::path CheckpointPath(const TrainOptions& o) { return o.out_dir / "checkpoint.h5"; }

void WriteCheckpoint(const std::filesystem::path& path, const Checkpoint& c) {
  io::WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    io::H5Writer w(tmp, path);
    w.SetAttribute("/", "format", std::string("dynid-checkpoint"));
    w.SetAttribute("/", "epoch", std::int64_t{c.epoch});
    w.SetAttribute("/", "batch", c.batch);
    w.SetAttribute("/", "epoch_loss_sum", c.epoch_loss_sum);
    w.SetAttribute("/", "epoch_windows", c.epoch_windows);
    w.SetAttribute("/", "best_epoch", std::int64_t{c.best_epoch});
    w.SetAttribute("/", "best_val", c.best_val);
    w.SetAttribute("/", "bad_epochs", std::int64_t{c.bad_epochs});
    w.SetAttribute("/", "adam_step", c.adam.step);
    w.SetAttribute("/", "config", c.config_toml);
    w.SetAttribute("/", "data", c.data_fingerprint);
    w.SetAttribute("/", "validation_seconds", c.validation_seconds);
    // float32 storage of float values is exact, so a resumed run continues bit for bit.
    w.WriteVector("/weights", c.weights.cast<double>(), io::H5Precision::kFloat32);
    w.WriteVector("/best_weights", c.best_weights.cast<double>(), io::H5Precision::kFloat32);
    w.WriteVector(
        "/adam_m",
        Eigen::Map<const Eigen::VectorXf>(c.adam.first_moment.data(),
                                          static_cast<Eigen::Index>(c.adam.first_moment.size()))
            .cast<double>(),
        io::H5Precision::kFloat32);
    w.WriteVector(
        "/adam_v",
        Eigen::Map<const Eigen::VectorXf>(c.adam.second_moment.data(),
                                          static_cast<Eigen::Index>(c.adam.second_moment.size()))
            .cast<double>(),
        io::H5Precision::kFloat32);
    Eigen::MatrixXd h(static_cast<Eigen::Index>(c.history.size()), 4);
    for (size_t i = 0; i < c.history.size(); ++i) {
      h.row(static_cast<Eigen::Index>(i)) << c.history[i].epoch, c.history[i].train_loss,
          c.history[i].val_loss, c.history[i].seconds;
    }
    w.WriteMatrix("/history", h);
    w.Close();
  });
}

Checkpoint ReadCheckpoint(const std::filesystem::path& path, Eigen::Index num_weights) {
  io::H5Reader r(path);
  if (!r.HasAttribute("/", "format") || r.StringAttribute("/", "format") != "dynid-checkpoint") {
    throw Error(fmt::format("{}: not a dynid checkpoint", path.string()));
  }
  Checkpoint c;
  c.epoch = static_cast<int>(r.IntAttribute("/", "epoch"));
  c.batch = r.IntAttribute("/", "batch");
  c.epoch_loss_sum = r.DoubleAttribute("/", "epoch_loss_sum");
  c.epoch_windows = r.IntAttribute("/", "epoch_windows");
  c.best_epoch = static_cast<int>(r.IntAttribute("/", "best_epoch"));
  c.best_val = r.DoubleAttribute("/", "best_val");
  c.bad_epochs = static_cast<int>(r.IntAttribute("/", "bad_epochs"));
  c.adam.step = r.IntAttribute("/", "adam_step");
  c.config_toml = r.StringAttribute("/", "config");
  if (r.HasAttribute("/", "data")) c.data_fingerprint = r.StringAttribute("/", "data");
  if (r.HasAttribute("/", "validation_seconds")) {
    c.validation_seconds = r.DoubleAttribute("/", "validation_seconds");
  }
  c.weights = r.ReadVector("/weights", num_weights).cast<float>();
  c.best_weights = r.ReadVector("/best_weights", num_weights).cast<float>();
  Eigen::VectorXf m = r.ReadVector("/adam_m", num_weights).cast<float>();
  Eigen::VectorXf v = r.ReadVector("/adam_v", num_weights).cast<float>();
  c.adam.first_moment.assign(m.data(), m.data() + m.size());
  c.adam.second_moment.assign(v.data(), v.data() + v.size());
  Eigen::MatrixXd h = r.ReadMatrix("/history", -1, 4);
  for (Eigen::Index i = 0; i < h.rows(); ++i) {
    c.history.push_back({static_cast<int>(h(i, 0)), h(i, 1), h(i, 2), h(i, 3)});
  }
  return c;
}

Checkpoint ReadCheckpointToResume(const std::filesystem::path& path, const TrainConfig& config,
                                  bool extend, const std::string& data_fingerprint,
                                  Eigen::Index num_weights) {
  if (!std::filesystem::exists(path)) {
    throw Error(fmt::format("--resume: no checkpoint at {}", path.string()));
  }
  Checkpoint saved = ReadCheckpoint(path, num_weights);
  if (saved.config_toml != config.toml) {
    // extend: a shorter run of the same configuration may be continued (its epochs replay
    // exactly: the shuffles and dropout masks depend on the seed and epoch only).
    std::string saved_epochs;
    const bool same_but_epochs =
        extend &&
        io::TomlWithout(saved.config_toml, "training.epochs", path.string(), &saved_epochs) ==
            io::TomlWithout(config.toml, "training.epochs", "the configuration", nullptr);
    if (!same_but_epochs) {
      throw Error(
          fmt::format("{}: checkpoint was written with a different configuration", path.string()));
    }
    if (saved.epoch > config.training.epochs) {
      throw Error(fmt::format("{}: checkpoint is at epoch {}, past training.epochs = {}",
                              path.string(), saved.epoch, config.training.epochs));
    }
    saved.config_toml = config.toml;
  }
  if (!saved.data_fingerprint.empty() && saved.data_fingerprint != data_fingerprint) {
    throw Error(fmt::format(
        "{}: checkpoint was written for other data ({}); restore the data, or start again "
        "with --force instead of --resume",
        path.string(), FingerprintDifference(saved.data_fingerprint, data_fingerprint)));
  }
  return saved;
}

std::string DataFingerprint(const data::Dataset& dataset) {
  std::string out;
  for (const data::Trajectory& t : dataset.trajectories) {
    std::uint64_t h = 14695981039346656037ull;
    auto mix = [&](const void* p, std::size_t n) {
      const auto* b = static_cast<const unsigned char*>(p);
      for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
    };
    for (const std::string& c : t.columns) mix(c.data(), c.size() + 1);
    mix(t.values.data(), static_cast<std::size_t>(t.values.size()) * sizeof(double));
    out += fmt::format("{}\t{}x{}\t{:016x}\n", t.source, t.values.rows(), t.values.cols(), h);
  }
  return out;
}

std::string FingerprintDifference(const std::string& saved, const std::string& now) {
  auto lines = [](const std::string& s) {
    std::vector<std::string> v;
    std::istringstream in(s);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  auto source = [](const std::string& l) { return l.substr(0, l.find('\t')); };
  const std::vector<std::string> a = lines(saved), b = lines(now);
  for (const std::string& l : a) {
    if (std::find(b.begin(), b.end(), l) != b.end()) continue;
    const bool present = std::any_of(b.begin(), b.end(),
                                     [&](const std::string& m) { return source(m) == source(l); });
    return present ? source(l) + " changed" : source(l) + " is gone";
  }
  for (const std::string& l : b) {
    if (std::find(a.begin(), a.end(), l) == a.end()) return source(l) + " is new";
  }
  return "the files differ";
}

}  // namespace dynid::train::internal
