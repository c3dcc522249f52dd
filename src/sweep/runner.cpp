#include "dynid/sweep/runner.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include "dynid/core/error.h"
#include "dynid/core/process.h"
#include "dynid/core/read_file.h"
#include "dynid/data/reader.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/config.h"
#include "dynid/io/file_lock.h"
#include "dynid/sweep/results.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/model_store.h"
#include "dynid/train/trainer.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

fs::path RunDir(const fs::path& dir, int index) {
  return dir / "runs" / fmt::format("r{:04d}", index);
}

Json ReadJson(const fs::path& path) {
  try {
    return Json::parse(ReadFileText(path));
  } catch (const Json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
}

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : ""; }
// Microseconds: a least-squares fit of a few samples takes some tens of them (hexapod Fig. 6).
std::string Sec(double v) { return std::isfinite(v) ? fmt::format("{:.6f}", v) : ""; }

// Metric columns of one evaluation: means, then per output.
void AddMetrics(const stats::RegressionMetrics& m, const std::vector<std::string>& outputs,
                Row* row) {
  row->emplace_back("mae_mean", Num(m.mae_mean));
  row->emplace_back("rmse_mean", Num(m.rmse_mean));
  row->emplace_back("mse_mean", Num(m.mse_mean));
  row->emplace_back("r2_mean", Num(m.r2_mean));
  row->emplace_back("r2_global", Num(m.r2_global));
  row->emplace_back("mae_cumulative", Num(m.mae_cumulative));  // Σ_j mae_j (hexapod study)
  for (const char* name : {"mae", "rmse", "r2"}) {
    const std::vector<double>& v = std::string(name) == "mae"    ? m.mae
                                   : std::string(name) == "rmse" ? m.rmse
                                                                 : m.r2;
    for (size_t j = 0; j < outputs.size(); ++j) {
      row->emplace_back(fmt::format("{}_{}", name, outputs[j]), j < v.size() ? Num(v[j]) : "");
    }
  }
}

// Median time of one single-window forward pass of `model` (the engine's inference path),
// after a warm-up.
double SingleWindowMicroseconds(const train::TrainedModel& model) {
  const int steps = model.window.past + 1 + model.window.future;
  const auto n_in = static_cast<int>(model.columns.inputs.size());
  Eigen::MatrixXf x = model.layout() == nn::InputLayout::kSequence
                          ? Eigen::MatrixXf(n_in, steps)
                          : Eigen::MatrixXf(steps * n_in, 1);
  for (Eigen::Index i = 0; i < x.size(); ++i)
    x.data()[i] = 0.5f * std::sin(0.37f * static_cast<float>(i));
  float sink = 0.0f;
  for (int i = 0; i < 20; ++i) sink += model.PredictNormalized(x, 1)(0, 0);
  std::vector<double> t(201);
  for (double& ti : t) {
    const auto start = Clock::now();
    sink += model.PredictNormalized(x, 1)(0, 0);
    ti = Seconds(start) * 1e6;
  }
  std::nth_element(t.begin(), t.begin() + 100, t.end());
  if (!std::isfinite(sink)) return std::numeric_limits<double>::quiet_NaN();
  return t[100];
}

const std::vector<std::string> kRunFiles = {"run.json", "config.toml"};

// Removes a run's outputs (not its definition): before a fresh start or a retry.
void ClearRunOutputs(const fs::path& run_dir, bool keep_checkpoint) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(run_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (std::find(kRunFiles.begin(), kRunFiles.end(), name) != kRunFiles.end()) continue;
    // log.txt is the current process's output (the local backend opened it before us).
    if (name == ".lock" || name == "log.txt" || (keep_checkpoint && name == "checkpoint.h5")) {
      continue;
    }
    fs::remove_all(entry.path(), ec);
  }
}

// With chain_epochs, per run the index of the run it extends (the one whose configuration
// differs only in a smaller training.epochs, the largest such), or -1.
std::vector<int> ChainPredecessors(const std::vector<RunSpec>& runs) {
  std::map<std::string, std::vector<std::pair<std::int64_t, int>>> chains;
  for (const RunSpec& r : runs) {
    std::string epochs;
    const std::string rest = io::TomlWithout(r.config_toml, "training.epochs", r.id(), &epochs);
    if (epochs.empty()) continue;  // the default epochs: not part of a chain
    chains[rest].emplace_back(std::stoll(epochs), r.index);
  }
  std::vector<int> after(runs.size(), -1);
  for (auto& [rest, members] : chains) {
    std::sort(members.begin(), members.end());
    for (size_t k = 1; k < members.size(); ++k) {
      if (members[k].first > members[k - 1].first) {
        after[static_cast<size_t>(members[k].second)] = members[k - 1].second;
      }
    }
  }
  return after;
}

Json RunJson(const RunSpec& r, const std::vector<std::string>& axis_columns,
             data::OnBadRow on_bad_row, bool chain, int after) {
  Json labels = Json::array();
  for (size_t i = 0; i < axis_columns.size(); ++i) labels.push_back({axis_columns[i], r.labels[i]});
  Json evaluate = Json::array();
  for (const EvalSet& e : r.evaluate)
    evaluate.push_back({{"name", e.name}, {"path", e.path.string()}});
  return {{"index", r.index},
          {"id", r.id()},
          {"point", r.point},
          {"repeat", r.repeat},
          {"fold", r.fold},
          {"labels", labels},
          {"train_seed", r.train_seed},
          {"split_seed", r.split_seed},
          {"evaluate", evaluate},
          {"on_bad_row", data::OnBadRowToString(on_bad_row)},
          {"chain", chain},
          {"after", after}};
}

Json InfoJson(const SweepSpec& spec, const std::vector<RunSpec>& runs, const std::string& fp) {
  return {{"format", "dynid-sweep"},
          {"format_version", 1},
          {"title", spec.title},
          {"spec", spec.path.string()},
          {"base", spec.base.string()},
          {"fingerprint", fp},
          {"runs", runs.size()},
          {"axis_columns", spec.AxisColumns()},
          {"axes",
           [&spec] {
             std::vector<std::string> keys;
             for (const Axis& a : spec.axes) keys.push_back(a.key);
             return keys;
           }()},
          {"mode", SweepModeToString(spec.mode)},
          {"repeats", spec.repeats}};
}

}  // namespace

const char* RunStateToString(RunState s) {
  switch (s) {
    case RunState::kPending:
      return "pending";
    case RunState::kRunning:
      return "running";
    case RunState::kDone:
      return "done";
    case RunState::kFailed:
      return "failed";
  }
  return "?";
}

SweepInfo ReadSweepInfo(const fs::path& dir) {
  const fs::path p = dir / "sweep.json";
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) {
    throw Error(
        fmt::format("{}: not a sweep folder (no sweep.json); run 'dynid sweep run --spec "
                    "F --out {}' first",
                    dir.string(), dir.string()));
  }
  const Json j = ReadJson(p);
  if (j.value("format", "") != "dynid-sweep") throw Error(p.string() + ": not a dynid sweep file");
  if (j.value("format_version", 0) > 1) {
    throw Error(fmt::format("{}: format_version {} is newer than this dynid reads (1)", p.string(),
                            j.value("format_version", 0)));
  }
  SweepInfo info;
  try {
    info.title = j.at("title").get<std::string>();
    info.spec = j.at("spec").get<std::string>();
    info.fingerprint = j.at("fingerprint").get<std::string>();
    info.runs = j.at("runs").get<int>();
    info.axis_columns = j.at("axis_columns").get<std::vector<std::string>>();
    info.axes = j.at("axes").get<std::vector<std::string>>();
  } catch (const Json::exception& e) {
    throw Error(fmt::format("{}: {}", p.string(), e.what()));
  }
  return info;
}

RunState StateOf(const fs::path& dir, int index) {
  const fs::path run = RunDir(dir, index);
  std::error_code ec;
  if (fs::is_regular_file(run / "rows.csv", ec)) {
    const Table t = ReadCsvFile(run / "rows.csv", false);
    const int status = t.Find("status");
    const bool failed =
        status >= 0 && !t.rows.empty() && t.rows.front()[static_cast<size_t>(status)] == "failed";
    return failed ? RunState::kFailed : RunState::kDone;
  }
  return io::FileLock::IsHeld(run / ".lock") ? RunState::kRunning : RunState::kPending;
}

std::string FailureOf(const fs::path& dir, int index) {
  const fs::path rows = RunDir(dir, index) / "rows.csv";
  std::error_code ec;
  if (!fs::is_regular_file(rows, ec)) return "";
  const Table t = ReadCsvFile(rows, false);
  const int e = t.Find("error");
  return e >= 0 && !t.rows.empty() ? t.rows.front()[static_cast<size_t>(e)] : "";
}

SweepCounts CountRuns(const fs::path& dir) {
  const SweepInfo info = ReadSweepInfo(dir);
  SweepCounts c;
  c.total = info.runs;
  for (int i = 0; i < info.runs; ++i) {
    switch (StateOf(dir, i)) {
      case RunState::kDone:
        ++c.done;
        break;
      case RunState::kFailed:
        ++c.failed;
        break;
      case RunState::kRunning:
        ++c.running;
        break;
      case RunState::kPending:
        ++c.pending;
        break;
    }
  }
  return c;
}

void RebuildResults(const fs::path& dir) {
  const SweepInfo info = ReadSweepInfo(dir);
  Table all;
  for (int i = 0; i < info.runs; ++i) {
    const fs::path rows = RunDir(dir, i) / "rows.csv";
    std::error_code ec;
    if (!fs::is_regular_file(rows, ec)) continue;
    all = Concatenate(all, ReadCsvFile(rows, false));
  }
  if (all.header.empty()) {
    std::error_code ec;
    fs::remove(dir / "results.csv", ec);
    return;
  }
  ReplaceTable(dir / "results.csv", all);
}

void PrepareFolder(const SweepSpec& spec, const std::vector<RunSpec>& runs, const fs::path& dir,
                   bool retry_failed) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create folder: {}", dir.string(), ec.message()));
  const std::string fp = Fingerprint(runs);
  if (fs::is_regular_file(dir / "sweep.json", ec)) {
    const SweepInfo info = ReadSweepInfo(dir);
    if (info.fingerprint != fp) {
      throw Error(
          fmt::format("{}: holds another sweep ('{}' from {}, {} runs, fingerprint {}; this spec "
                      "gives {} runs, "
                      "fingerprint {}): choose another --out, or remove the folder to start again",
                      dir.string(), info.title, info.spec.string(), info.runs, info.fingerprint,
                      runs.size(), fp));
    }
  } else {
    // A folder of our own half-prepared sweep may be re-prepared; anything else is refused.
    const std::set<std::string> ours = {"runs", "spec.toml", ".sweep.lock"};
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (!ours.contains(name)) {
        throw Error(
            fmt::format("{}: not empty and holds no sweep (found '{}'): choose a new or "
                        "empty --out folder",
                        dir.string(), name));
      }
    }
    const std::vector<std::string> axis_columns = spec.AxisColumns();
    const std::vector<int> after =
        spec.chain_epochs ? ChainPredecessors(runs) : std::vector<int>(runs.size(), -1);
    if (spec.chain_epochs && std::all_of(after.begin(), after.end(), [](int a) { return a < 0; })) {
      throw Error(fmt::format(
          "{}: chain_epochs = true, but no two runs differ only in training.epochs (give "
          "training.epochs as an axis)",
          spec.path.string()));
    }
    for (const RunSpec& r : runs) {
      const fs::path run = RunDir(dir, r.index);
      io::WriteFileAtomic(run / "config.toml",
                          fmt::format("# {} of sweep '{}' ({}); rerun alone with\n"
                                      "#   dynid train --config {} --out DIR\n{}",
                                      r.id(), spec.title, spec.path.string(),
                                      (run / "config.toml").string(), r.config_toml));
      io::WriteFileAtomic(run / "run.json",
                          RunJson(r, axis_columns, spec.evaluate_on_bad_row, spec.chain_epochs,
                                  after[static_cast<size_t>(r.index)])
                                  .dump(2) +
                              "\n");
    }
    io::WriteFileAtomic(dir / "spec.toml", spec.text + "\n");
    io::WriteFileAtomic(dir / "sweep.json", InfoJson(spec, runs, fp).dump(2) + "\n");
  }
  if (retry_failed) {
    for (const RunSpec& r : runs) {
      if (StateOf(dir, r.index) == RunState::kFailed) ClearRunOutputs(RunDir(dir, r.index), false);
    }
  }
  RebuildResults(dir);
}

// ---- one run --------------------------------------------------------------------------------

namespace {

// The columns every row of a run starts with: its id, point, axis labels, repeat, fold and
// seeds.
Row RunColumns(const Json& run) {
  Row row = {{"run", run.at("id").get<std::string>()},
             {"point", std::to_string(run.at("point").get<int>())}};
  for (const auto& l : run.at("labels")) {
    row.emplace_back(l.at(0).get<std::string>(), l.at(1).get<std::string>());
  }
  row.emplace_back("repeat", std::to_string(run.at("repeat").get<int>()));
  row.emplace_back("fold", run.at("fold").get<std::string>());
  row.emplace_back("train_seed", std::to_string(run.at("train_seed").get<std::uint64_t>()));
  row.emplace_back("split_seed", std::to_string(run.at("split_seed").get<std::uint64_t>()));
  return row;
}

// The one row of a run that failed with `error`.
Row FailedRow(const Row& common, const std::string& error) {
  Row row = common;
  row.emplace_back("eval", "");
  row.emplace_back("status", "failed");
  row.emplace_back("error", error);
  return row;
}

// How to train a run: resume its checkpoint if it has one, else start clean; with
// chain_epochs, keep the final state for the next longer run and continue the shorter one's if
// it finished all its epochs (else train from the start: the same result).
train::TrainOptions RunTrainOptions(const fs::path& dir, const fs::path& run_dir, const Json& run,
                                    const RunOneOptions& options, Json* timing) {
  std::error_code ec;
  train::TrainOptions to;
  to.out_dir = run_dir;
  to.resume = fs::is_regular_file(run_dir / "checkpoint.h5", ec);
  if (!to.resume) ClearRunOutputs(run_dir, false);
  if (run.value("chain", false)) to.final_checkpoint = run_dir / "final_checkpoint.h5";
  const int after = run.value("after", -1);
  if (after >= 0) {
    to.extend = true;
    const fs::path from = RunDir(dir, after) / "final_checkpoint.h5";
    if (!to.resume && StateOf(dir, after) == RunState::kDone && fs::is_regular_file(from, ec)) {
      io::WriteAtomically(run_dir / "checkpoint.h5", [&from](const fs::path& tmp) {
        fs::copy_file(from, tmp, fs::copy_options::overwrite_existing);
      });
      to.resume = true;
      (*timing)["chained_from"] = fmt::format("r{:04d}", after);
    }
  }
  to.progress = false;
  to.stop = options.stop;
  return to;
}

using NamedEvaluations = std::vector<std::pair<std::string, train::Evaluation>>;

// Evaluates the trained model on each of the run's evaluation sets, writing eval-NAME.json.
NamedEvaluations EvaluateRunSets(const train::TrainedModel& model, const Json& run,
                                 const fs::path& run_dir) {
  train::EvaluationOptions eo;
  eo.on_bad_row = data::StringToOnBadRow(run.value("on_bad_row", "error"));
  NamedEvaluations evaluations;
  for (const auto& e : run.at("evaluate")) {
    const std::string name = e.at("name").get<std::string>();
    train::Evaluation ev = train::Evaluate(model, {e.at("path").get<std::string>()}, eo);
    io::WriteFileAtomic(run_dir / fmt::format("eval-{}.json", name),
                        train::EvaluationJson(ev) + "\n");
    evaluations.emplace_back(name, std::move(ev));
  }
  return evaluations;
}

// What a finished run measured, the same on each of its rows.
struct RunMeasures {
  const train::TrainSummary* summary = nullptr;
  int threads = 0;
  Clock::time_point start;
  double epoch_seconds = 0.0;  // training, without the per-epoch validation passes
  double windows_per_s = 0.0;
  double inference_us = 0.0;
};

RunMeasures MeasuresOf(const train::TrainSummary& s, int threads, Clock::time_point start,
                       double inference_us) {
  RunMeasures r;
  r.summary = &s;
  r.threads = threads;
  r.start = start;
  r.inference_us = inference_us;
  for (const train::EpochRecord& e : s.history) r.epoch_seconds += e.seconds;
  // Training, not the per-epoch validation passes (the hexapod study's Fig. 6).
  r.epoch_seconds = std::max(0.0, r.epoch_seconds - s.validation_seconds);
  r.windows_per_s = r.epoch_seconds > 0.0
                        ? static_cast<double>(s.train_windows) * s.epochs_run / r.epoch_seconds
                        : std::numeric_limits<double>::quiet_NaN();
  return r;
}

// The row of a finished run on one evaluation set (m is null for an empty validation set).
Row ResultRow(const Row& common, const std::string& set, const stats::RegressionMetrics* m,
              std::int64_t windows, const RunMeasures& r) {
  const train::TrainSummary& s = *r.summary;
  Row row = common;
  row.emplace_back("eval", set);
  row.emplace_back("status", "ok");
  row.emplace_back("error", "");
  row.emplace_back("termination", train::TrainTerminationToString(s.termination));
  row.emplace_back("epochs", std::to_string(s.epochs_run));
  row.emplace_back("best_epoch", std::to_string(s.best_epoch));
  row.emplace_back("train_loss", Num(s.final_train_loss));
  row.emplace_back("val_loss", Num(s.final_val_loss));
  // The validation RMSE in the normalised units training uses: with min–max outputs, the
  // LSTM study's RMSE (its Table 2).
  row.emplace_back("val_rmse_scaled", Num(std::sqrt(s.final_val_loss)));
  row.emplace_back("windows", std::to_string(windows));
  if (m != nullptr) AddMetrics(*m, s.outputs, &row);
  row.emplace_back("train_windows", std::to_string(s.train_windows));
  row.emplace_back("val_windows", std::to_string(s.val_windows));
  row.emplace_back("threads", std::to_string(r.threads));
  row.emplace_back("wall_seconds", Sec(Seconds(r.start)));
  row.emplace_back("train_seconds", Sec(r.epoch_seconds));
  row.emplace_back("train_windows_per_s", Num(r.windows_per_s));
  row.emplace_back("inference_us", Num(r.inference_us));
  return row;
}

// Trains and evaluates a run, adding its rows (validation, then each evaluation set) to *rows
// and its timings to *timing. False if training was interrupted (no rows).
bool TrainAndEvaluate(const fs::path& dir, const fs::path& run_dir, const Json& run,
                      const RunOneOptions& options, Clock::time_point start, const Row& common,
                      Json* timing, std::vector<Row>* rows) {
  io::Config config = io::Config::FromFile(run_dir / "config.toml");
  train::TrainConfig tc = train::TrainConfig::FromConfig(config);
  if (options.threads > 0) tc.training.threads = options.threads;
  const train::TrainOptions to = RunTrainOptions(dir, run_dir, run, options, timing);
  (*timing)["resolve_seconds"] = Seconds(start);
  (*timing)["resumed"] = to.resume;
  const auto train_start = Clock::now();
  const train::TrainSummary s = train::Train(tc, to);
  (*timing)["train_seconds"] = Seconds(train_start);
  if (s.termination == train::TrainTermination::kInterrupted) return false;

  const auto eval_start = Clock::now();
  const train::TrainedModel model = train::LoadTrainedModel(run_dir / "model.h5");
  const NamedEvaluations evaluations = EvaluateRunSets(model, run, run_dir);
  (*timing)["eval_seconds"] = Seconds(eval_start);
  const auto infer_start = Clock::now();
  const double inference_us = SingleWindowMicroseconds(model);
  (*timing)["inference_timing_seconds"] = Seconds(infer_start);

  const RunMeasures measures = MeasuresOf(s, tc.training.threads, start, inference_us);
  rows->push_back(ResultRow(common, "validation", s.val_windows > 0 ? &s.validation : nullptr,
                            s.val_windows, measures));
  for (const auto& [name, ev] : evaluations) {
    rows->push_back(ResultRow(common, name, &ev.overall, ev.windows, measures));
  }
  return true;
}

}  // namespace
RunOneOutcome RunOne(const fs::path& dir, int index, const RunOneOptions& options) {
  const auto start = Clock::now();
  const SweepInfo info = ReadSweepInfo(dir);
  if (index < 0 || index >= info.runs) {
    throw Error(fmt::format("{}: no run {} (the sweep has runs 0 to {})", dir.string(), index,
                            info.runs - 1));
  }
  const fs::path run_dir = RunDir(dir, index);
  io::FileLock lock(run_dir / ".lock", io::FileLock::Mode::kTry);
  if (!lock.held()) {
    throw Error(fmt::format("{}: run r{:04d} is running in another process (it holds {})",
                            dir.string(), index, (run_dir / ".lock").string()));
  }
  std::error_code ec;
  if (fs::is_regular_file(run_dir / "rows.csv", ec)) return RunOneOutcome::kAlreadyDone;

  const Json run = ReadJson(run_dir / "run.json");
  const Row common = RunColumns(run);
  std::vector<Row> rows;
  Json timing;
  RunOneOutcome outcome = RunOneOutcome::kDone;
  try {
    if (!TrainAndEvaluate(dir, run_dir, run, options, start, common, &timing, &rows)) {
      return RunOneOutcome::kInterrupted;
    }
  } catch (const std::exception& e) {
    rows = {FailedRow(common, e.what())};
    outcome = RunOneOutcome::kFailed;
  }
  timing["wall_seconds"] = Seconds(start);
  io::WriteFileAtomic(run_dir / "timing.json", timing.dump(2) + "\n");
  const Table table = TableOfRows(rows);
  io::WriteFileAtomic(run_dir / "rows.csv", FormatCsv(table));
  AppendRows(dir / "results.csv", table);
  return outcome;
}

// ---- the local backend ---------------------------------------------------------------------

int AvailableCores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

std::pair<int, int> LocalLayout(const LocalOptions& options, int cores, int runs_left) {
  cores = std::max(1, cores);
  // Runs side by side beat threads within a run: on the window sweep 2 jobs x 1 thread train
  // 61,400 windows/s against 47,700 for 1 job x 2 threads (docs/sweeps.md).
  const int threads = options.threads > 0 ? options.threads
                      : options.jobs > 0  ? std::max(1, cores / options.jobs)
                                          : std::clamp(cores / std::max(1, runs_left), 1, 2);
  const int jobs = options.jobs > 0 ? options.jobs : std::max(1, cores / threads);
  return {jobs, threads};
}

fs::path SelfExecutable() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec)
    throw Error(fmt::format("cannot find this program's path (/proc/self/exe): {}", ec.message()));
  return p;
}

bool LocalOptions::IsValid(std::string* error) const {
  if (jobs < 0 || threads < 0) {
    if (error != nullptr) *error = "--jobs and --threads must be >= 1 (0: automatic)";
    return false;
  }
  return true;
}

std::string LocalSummary::BriefReport() const {
  return fmt::format(
      "{}: {} done, {} failed, {} left of {} runs; {} started here ({} job{} x {} thread{}) in "
      "{:.1f} s; overhead per run {:.3f} s mean, {:.3f} s max",
      interrupted ? "interrupted" : (counts.left() == 0 ? "finished" : "stopped"), counts.done,
      counts.failed, counts.left(), counts.total, started, jobs, jobs == 1 ? "" : "s", threads,
      threads == 1 ? "" : "s", seconds, overhead_mean_seconds, overhead_max_seconds);
}

namespace {

std::string Duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const std::int64_t t = std::llround(s);
  if (t >= 3600) return fmt::format("{}h{:02d}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02d}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

struct Child {
  int index;
  Clock::time_point started;
};

pid_t Spawn(const fs::path& program, const fs::path& dir, int index, int threads, pid_t parent) {
  ProcessOptions o;
  o.log = RunDir(dir, index) / "log.txt";
  o.stdin_from_null = true;
  o.die_with = parent;
  o.search_path = false;  // a program without a '/' is one in the working folder
  return StartProcess({program.string(), "sweep", "run-one", dir.string(), "--index",
                       std::to_string(index), "--threads", std::to_string(threads)},
                      o);
}

// What the child reported it spent on the work itself.
double ReportedWorkSeconds(const fs::path& run_dir) {
  std::error_code ec;
  if (!fs::is_regular_file(run_dir / "timing.json", ec)) return 0.0;
  const Json t = ReadJson(run_dir / "timing.json");
  return t.value("train_seconds", 0.0) + t.value("eval_seconds", 0.0) +
         t.value("inference_timing_seconds", 0.0);
}

// The last line of a run's log (why a child died without recording its rows).
std::string LastLogLine(const fs::path& run_dir) {
  std::ifstream in(run_dir / "log.txt");
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

// strsignal's text ("Killed"), from glibc's static table: strsignal itself is not thread-safe.
std::string SignalDescription(int signal) {
  const char* description = sigdescr_np(signal);
  return description != nullptr ? description : fmt::format("Unknown signal {}", signal);
}

// A child that ended without writing its rows (a crash, a signal): record the failure so that
// the sweep goes on and the table says what happened.
void RecordCrash(const fs::path& dir, int index, int status) {
  const fs::path run_dir = RunDir(dir, index);
  std::error_code ec;
  if (fs::is_regular_file(run_dir / "rows.csv", ec)) return;
  const Json run = ReadJson(run_dir / "run.json");
  std::string why = WIFSIGNALED(status) ? fmt::format("killed by signal {} ({})", WTERMSIG(status),
                                                      SignalDescription(WTERMSIG(status)))
                                        : fmt::format("exited with code {}", WEXITSTATUS(status));
  const std::string last = LastLogLine(run_dir);
  if (!last.empty()) why += ": " + last;
  const Row row = FailedRow(RunColumns(run), why);
  const Table t = TableOfRows({row});
  io::WriteFileAtomic(run_dir / "rows.csv", FormatCsv(t));
  AppendRows(dir / "results.csv", t);
}

// The runs pending in `dir`, in order; refuses a folder with a run running elsewhere.
std::vector<int> PendingRuns(const fs::path& dir, int runs) {
  std::vector<int> pending;
  for (int i = 0; i < runs; ++i) {
    const RunState s = StateOf(dir, i);
    if (s == RunState::kRunning) {
      throw Error(fmt::format("{}: run r{:04d} is running in another process", dir.string(), i));
    }
    if (s == RunState::kPending) pending.push_back(i);
  }
  return pending;
}

// The pending runs in start order. chain_epochs: a run waits for the run it extends while that
// one is still to finish here.
class RunQueue {
 public:
  RunQueue(const fs::path& dir, std::vector<int> pending)
      : pending_(std::move(pending)),
        unfinished_(pending_.begin(), pending_.end()),
        started_(pending_.size(), false) {
    for (const int i : pending_) {
      const int a = ReadJson(RunDir(dir, i) / "run.json").value("after", -1);
      if (a >= 0) after_[i] = a;
    }
  }

  bool AllStarted() const { return next_ >= pending_.size(); }
  int Left() const { return static_cast<int>(pending_.size() - next_); }

  // The first run not started whose predecessor is done, marked started; -1 if none.
  int StartNext() {
    for (size_t k = 0; k < pending_.size(); ++k) {
      if (started_[k]) continue;
      const auto it = after_.find(pending_[k]);
      if (it == after_.end() || !unfinished_.contains(it->second)) {
        started_[k] = true;
        ++next_;
        return pending_[k];
      }
    }
    return -1;
  }

  void Finished(int index) { unfinished_.erase(index); }

 private:
  std::vector<int> pending_;
  std::map<int, int> after_;
  std::set<int> unfinished_;
  std::vector<bool> started_;
  size_t next_ = 0;  // runs started
};

// The child processes of the local backend and what their ends tell.
struct LocalState {
  std::map<pid_t, Child> running;
  std::vector<double> run_seconds;  // wall time of each run that ended
  std::vector<double> overheads;    // of each run that ended, beyond its reported work
  SweepCounts counts;
  bool stopping = false;
};

// One progress line on stderr: at most every second on a terminal (rewritten in place), every
// 30 s in a log, or when forced.
class LocalProgress {
 public:
  LocalProgress(bool enabled, bool tty) : enabled_(enabled), tty_(tty) {}

  void Print(bool force, const LocalState& state, const RunQueue& queue, int jobs) {
    if (!enabled_) return;
    if (!force && Seconds(last_print_) < (tty_ ? 1.0 : 30.0)) return;
    last_print_ = Clock::now();
    const int left = queue.Left();
    double eta = std::numeric_limits<double>::quiet_NaN();
    if (!state.run_seconds.empty()) {
      double mean = 0.0;
      for (double s : state.run_seconds) mean += s;
      mean /= static_cast<double>(state.run_seconds.size());
      eta = mean * (left + static_cast<double>(state.running.size()) / 2.0) / jobs;
    }
    const std::string line = fmt::format(
        "sweep: {} done / {} running / {} failed / {} left of {}, ETA {}", state.counts.done,
        state.running.size(), state.counts.failed, left, state.counts.total, Duration(eta));
    // Progress is best-effort: a terminal that went away must not stop the sweep.
    if (tty_) {
      (void)std::fprintf(stderr, "\r%s\033[K", line.c_str());
    } else {
      (void)std::fprintf(stderr, "%s\n", line.c_str());
    }
    (void)std::fflush(stderr);
  }

 private:
  bool enabled_;
  bool tty_;
  Clock::time_point last_print_ = Clock::now() - std::chrono::hours(1);
};

// Starts ready runs while there are free job slots.
void StartReadyRuns(const fs::path& program, const fs::path& dir, pid_t self, LocalSummary* summary,
                    RunQueue* queue, LocalState* state) {
  while (!state->stopping && state->running.size() < static_cast<size_t>(summary->jobs) &&
         !queue->AllStarted()) {
    const int index = queue->StartNext();
    if (index < 0) break;  // the rest wait for running runs they extend
    const pid_t pid = Spawn(program, dir, index, summary->threads, self);
    state->running.emplace(pid, Child{index, Clock::now()});
    ++summary->started;
  }
}

// Accounts for a child that ended with `status`: records a crash, its times and its state.
void ChildEnded(const fs::path& dir, pid_t pid, int status, RunQueue* queue, LocalState* state) {
  const auto it = state->running.find(pid);
  if (it == state->running.end()) return;
  const Child child = it->second;
  state->running.erase(it);
  queue->Finished(child.index);
  const double wall = Seconds(child.started);
  const bool interrupted = WIFEXITED(status) && WEXITSTATUS(status) == 130;
  if (!interrupted) {
    RecordCrash(dir, child.index, status);
    state->run_seconds.push_back(wall);
    state->overheads.push_back(std::max(0.0, wall - ReportedWorkSeconds(RunDir(dir, child.index))));
  }
  if (StateOf(dir, child.index) == RunState::kDone) ++state->counts.done;
  if (StateOf(dir, child.index) == RunState::kFailed) ++state->counts.failed;
}

void SummarizeOverheads(const std::vector<double>& overheads, LocalSummary* summary) {
  if (overheads.empty()) return;
  double sum = 0.0;
  for (double o : overheads) sum += o;
  summary->overhead_mean_seconds = sum / static_cast<double>(overheads.size());
  summary->overhead_max_seconds = *std::max_element(overheads.begin(), overheads.end());
}
}  // namespace

LocalSummary RunLocal(const fs::path& dir, const LocalOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const auto start = Clock::now();
  io::FileLock coordinator(dir / ".sweep.lock", io::FileLock::Mode::kTry);
  if (!coordinator.held()) {
    throw Error(
        fmt::format("{}: another 'dynid sweep run' is running on this folder", dir.string()));
  }
  const SweepInfo info = ReadSweepInfo(dir);
  std::vector<int> pending = PendingRuns(dir, info.runs);
  LocalSummary summary;
  std::tie(summary.jobs, summary.threads) =
      LocalLayout(options, AvailableCores(), static_cast<int>(pending.size()));
  const fs::path program = options.program.empty() ? SelfExecutable() : options.program;
  LocalState state;
  state.counts = CountRuns(dir);
  const bool tty = options.progress && ::isatty(2) == 1;
  RunQueue queue(dir, std::move(pending));
  LocalProgress progress(options.progress, tty);
  const pid_t self = ::getpid();
  progress.Print(true, state, queue, summary.jobs);
  while (!state.running.empty() || (!queue.AllStarted() && !state.stopping)) {
    if (options.stop != nullptr && options.stop->load() && !state.stopping) {
      state.stopping = true;
      for (const auto& [pid, child] : state.running) ::kill(pid, SIGINT);  // they checkpoint
    }
    StartReadyRuns(program, dir, self, &summary, &queue, &state);
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      progress.Print(false, state, queue, summary.jobs);
      continue;
    }
    if (!state.running.contains(pid)) continue;
    ChildEnded(dir, pid, status, &queue, &state);
    progress.Print(true, state, queue, summary.jobs);
  }
  if (tty) (void)std::fputs("\n", stderr);  // ends the progress line; best-effort
  summary.interrupted = state.stopping;
  summary.counts = CountRuns(dir);
  if (summary.counts.left() == 0) RebuildResults(dir);
  SummarizeOverheads(state.overheads, &summary);
  summary.seconds = Seconds(start);
  return summary;
}

}  // namespace dynid::sweep
