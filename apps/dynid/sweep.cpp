// dynid sweep: run a sweep specification (axes over training-configuration keys) locally or on
// a Slurm cluster, follow it, and report it. Thin: parse, call dynid::sweep, print.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/sweep/backend.h"
#include "dynid/sweep/report.h"
#include "dynid/sweep/runner.h"
#include "dynid/sweep/slurm.h"
#include "dynid/sweep/spec.h"

namespace dynid::cli {
namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_sweep_stop{false};
extern "C" void OnSweepStopSignal(int /*signal*/) { g_sweep_stop.store(true); }

struct SignalScope {
  SignalScope() {
    // SIGINT and SIGTERM are valid signals: std::signal cannot fail here.
    (void)std::signal(SIGINT, OnSweepStopSignal);
    (void)std::signal(SIGTERM, OnSweepStopSignal);
  }
  ~SignalScope() {
    (void)std::signal(SIGINT, SIG_DFL);
    (void)std::signal(SIGTERM, SIG_DFL);
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;
};

// Exit codes beyond main's 0/1/2: 130 for an interrupted sweep or run.
[[noreturn]] void ExitWith(int code) {
  // The exit code already says the command failed; a failed flush cannot be reported better.
  (void)std::fflush(stdout);
  (void)std::fflush(stderr);
  std::exit(code);  // NOLINT(concurrency-mt-unsafe): the CLI's only thread, workers joined
}

struct RunArgs {
  std::string spec;
  std::string out;
  std::vector<std::string> sets;
  std::string backend = "local";  // sweep::StringToSweepBackend's spellings
  int jobs = 0;
  int threads = 0;
  bool retry_failed = false;
  bool dry_run = false;
  bool quiet = false;
  bool wait = false;
  std::string partition;
  int max_parallel = 0;
  std::vector<std::string> sbatch;
  std::string program;
};

void PrintFailures(const fs::path& dir) {
  const sweep::SweepInfo info = sweep::ReadSweepInfo(dir);
  int shown = 0;
  for (int i = 0; i < info.runs && shown < 10; ++i) {
    if (sweep::StateOf(dir, i) != sweep::RunState::kFailed) continue;
    Print(fmt::format("  r{:04d} failed: {}\n", i, sweep::FailureOf(dir, i)), stderr);
    ++shown;
  }
}

void PrintCounts(const sweep::SweepCounts& c) {
  Print(
      fmt::format("{} done, {} failed, {} left of {} runs\n", c.done, c.failed, c.left(), c.total));
}

// --dry-run: the runs the spec expands to, one line each.
void PrintDryRun(const RunArgs& a, const sweep::SweepSpec& spec,
                 const std::vector<sweep::RunSpec>& runs) {
  Print(fmt::format("{}: {} runs ({} points x {} repeats{})\n", a.spec, runs.size(),
                    spec.NumPoints(), spec.repeats,
                    spec.folds == sweep::FoldScheme::kNone ? "" : " x folds"));
  const std::vector<std::string> cols = spec.AxisColumns();
  for (const sweep::RunSpec& r : runs) {
    std::string labels;
    for (size_t i = 0; i < cols.size(); ++i) {
      if (!labels.empty()) labels += ", ";
      labels += cols[i];
      labels += "=";
      labels += r.labels[i];
    }
    Print(fmt::format("{} point {} repeat {}{}{} seeds {}/{}  {}\n", r.id(), r.point, r.repeat,
                      r.fold.empty() ? "" : " fold ", r.fold, r.train_seed, r.split_seed, labels));
  }
}

// --backend slurm: submit the prepared folder's runs (and with --wait, wait for them).
void RunOnSlurm(const RunArgs& a) {
  sweep::SlurmOptions o;
  o.partition = a.partition;
  o.max_parallel = a.max_parallel;
  o.threads = a.threads > 0 ? a.threads : 1;
  o.program = a.program;
  o.sbatch_args = a.sbatch;
  const sweep::SlurmSubmission s = sweep::SubmitSlurm(a.out, o);
  if (s.tasks == 0) {
    Print(
        fmt::format("nothing to submit: every run of {} is finished, running or queued\n", a.out));
  } else {
    std::string line =
        fmt::format("submitted {} runs as Slurm job{}", s.tasks, s.job_ids.size() == 1 ? "" : "s");
    for (const std::string& id : s.job_ids) line += " " + id;
    line += fmt::format(" ({}); follow with: dynid sweep status {}, or dynid sweep wait {}\n",
                        s.scripts.front().string(), a.out, a.out);
    Print(line);
  }
  if (!a.wait) return;
  sweep::WaitOptions w;
  w.progress = !a.quiet;
  const sweep::SweepCounts c = sweep::WaitSlurm(a.out, w);
  PrintCounts(c);
  if (c.failed > 0) PrintFailures(a.out);
  if (c.failed > 0 || c.left() > 0) ExitWith(1);
}

// --backend local: run the prepared folder's runs here.
void RunHere(const RunArgs& a) {
  sweep::LocalOptions o;
  o.jobs = a.jobs;
  o.threads = a.threads;
  o.progress = !a.quiet;
  o.program = a.program;
  o.stop = &g_sweep_stop;
  sweep::LocalSummary s;
  {
    SignalScope signals;
    s = sweep::RunLocal(a.out, o);
  }
  Print(s.BriefReport() + "\n");
  if (s.interrupted) {
    Print("dynid: sweep interrupted; run the same command again to resume\n", stderr);
    ExitWith(130);
  }
  if (s.counts.failed > 0) {
    Print(fmt::format("dynid: {} runs failed (their errors are in {}/results.csv):\n",
                      s.counts.failed, a.out),
          stderr);
    PrintFailures(a.out);
    Print("rerun them with --retry-failed\n", stderr);
    ExitWith(1);
  }
  Print(fmt::format("wrote {}/results.csv\n", a.out));
}

void RunSweep(const RunArgs& a) {
  const sweep::SweepBackend backend = sweep::StringToSweepBackend(a.backend);
  const sweep::SweepSpec spec = sweep::SweepSpec::FromFile(a.spec, a.sets);
  const std::vector<sweep::RunSpec> runs = sweep::ExpandRuns(spec);
  if (a.dry_run) {
    PrintDryRun(a, spec, runs);
    return;
  }
  sweep::PrepareFolder(spec, runs, a.out, a.retry_failed);
  switch (backend) {
    case sweep::SweepBackend::kSlurm:
      RunOnSlurm(a);
      return;
    case sweep::SweepBackend::kLocal:
      RunHere(a);
      return;
  }
}

void RunOneCommand(const std::string& dir, int index, int threads) {
  sweep::RunOneOptions o;
  o.threads = threads;
  o.stop = &g_sweep_stop;
  sweep::RunOneOutcome outcome;
  {
    SignalScope signals;
    outcome = sweep::RunOne(dir, index, o);
  }
  switch (outcome) {
    case sweep::RunOneOutcome::kDone:
      Print(fmt::format("r{:04d} done\n", index));
      return;
    case sweep::RunOneOutcome::kAlreadyDone:
      Print(fmt::format("r{:04d} was already done\n", index));
      return;
    case sweep::RunOneOutcome::kFailed:
      Print(fmt::format("dynid: r{:04d} failed: {}\n", index, sweep::FailureOf(dir, index)),
            stderr);
      ExitWith(1);
    case sweep::RunOneOutcome::kInterrupted:
      Print(fmt::format("dynid: r{:04d} interrupted (checkpoint kept; it resumes when run again)\n",
                        index),
            stderr);
      ExitWith(130);
  }
}

void StatusCommand(const std::string& dir, bool json) {
  const sweep::SweepInfo info = sweep::ReadSweepInfo(dir);
  const sweep::SweepCounts c = sweep::CountRuns(dir);
  int queued = -1;
  if (fs::exists(fs::path(dir) / "slurm" / "jobs.json")) {
    try {
      queued = 0;
      for (const auto& [index, state] : sweep::SlurmQueuedRuns(dir)) {
        queued += state == "RUNNING" ? 0 : 1;
      }
    } catch (const Error&) {
      queued = -1;  // Slurm not reachable from here: report the folders only
    }
  }
  if (json) {
    nlohmann::ordered_json j = {
        {"title", info.title},  {"runs", c.total},      {"done", c.done},  {"failed", c.failed},
        {"running", c.running}, {"pending", c.pending}, {"left", c.left()}};
    if (queued >= 0) j["queued"] = std::max(0, queued);
    Print(j.dump(2) + "\n");
    return;
  }
  std::string line = fmt::format("{} ({}): {} done / {} running / {} failed / {} left of {} runs",
                                 info.title, dir, c.done, c.running, c.failed, c.left(), c.total);
  if (queued >= 0) line += fmt::format(" ({} queued on Slurm)", std::max(0, queued));
  Print(line + "\n");
  if (c.failed > 0) PrintFailures(dir);
}

// dynid sweep run: prepare DIR and run its runs here or on Slurm.
void AddRunCommand(CLI::App* sweep_cmd) {
  auto ra = std::make_shared<RunArgs>();
  CLI::App* run = sweep_cmd->add_subcommand(
      "run",
      "Run (or resume) a sweep into DIR. Every run gets DIR/runs/rNNNN/ with its resolved\n"
      "config.toml (dynid train --config runs it alone), model, metrics, history and\n"
      "evaluations; finished runs append their rows to DIR/results.csv. Interrupted (Ctrl-C,\n"
      "kill -9, power loss)? Run the same command again: only unfinished runs are redone, and\n"
      "those resume from their checkpoints. A failed run records its error and the sweep goes\n"
      "on; --retry-failed runs those again. Exit: 0 all done, 1 runs failed, 130 interrupted.\n"
      "Example: dynid sweep run --spec experiments/baxter/window_sweep.toml --out runs/window");
  run->add_option("--spec", ra->spec, "sweep specification (TOML, docs/sweeps.md)")->required();
  run->add_option("--out", ra->out, "sweep folder (created; must be new, empty or this sweep's)")
      ->required();
  run->add_option("--set", ra->sets,
                  "override a spec key: --set repeats=1 --set set.training.epochs=2 "
                  "--set 'axes.data.past=[1, 3]' (repeatable)");
  run->add_option("--backend", ra->backend, "local (default: child processes here) or slurm")
      ->check(CLI::IsMember(NamesOf(sweep::kAllSweepBackends, sweep::SweepBackendToString)));
  run->add_option("--jobs", ra->jobs,
                  "local: runs at once (default: one per core, no oversubscription; runs side by "
                  "side train faster than threads within one)")
      ->check(CLI::NonNegativeNumber);
  run->add_option(
         "--threads", ra->threads,
         "training threads per run (default local: 1, or cores / jobs with --jobs, up to 2 "
         "when fewer runs than cores are left; slurm: 1, also "
         "--cpus-per-task); results do not depend on it")
      ->check(CLI::NonNegativeNumber);
  run->add_flag("--retry-failed", ra->retry_failed, "run failed runs again");
  run->add_flag("--dry-run", ra->dry_run, "check the spec and list the runs; run nothing");
  run->add_flag("--quiet", ra->quiet, "no progress line");
  run->add_option("--partition", ra->partition, "slurm: partition (default: the cluster's)");
  run->add_option("--max-parallel", ra->max_parallel, "slurm: array tasks running at once (%M)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--sbatch", ra->sbatch,
                  "slurm: extra sbatch option, e.g. --sbatch=--time=2:00:00 (repeatable)");
  run->add_flag("--wait", ra->wait, "slurm: wait for the array to finish (as dynid sweep wait)");
  run->add_option("--program", ra->program,
                  "the dynid executable runs use (default: this one; on a cluster it must be on "
                  "a file system the nodes share)");
  run->callback([ra] { RunSweep(*ra); });
}

// dynid sweep run-one: one run of a prepared folder (what the backends execute).
void AddRunOneCommand(CLI::App* sweep_cmd) {
  auto dir = std::make_shared<std::string>();
  auto index = std::make_shared<int>(-1);
  auto threads = std::make_shared<int>(0);
  CLI::App* one = sweep_cmd->add_subcommand(
      "run-one",
      "Run one run of a prepared sweep folder (what the local and Slurm backends execute for\n"
      "each run; safe to repeat: a finished run is left alone, an interrupted one resumes).\n"
      "Exit: 0 done, 1 the run failed (recorded in results.csv), 130 interrupted.");
  one->add_option("dir", *dir, "sweep folder")->required();
  one->add_option("--index", *index, "run number (runs/rNNNN)")->required();
  one->add_option("--threads", *threads, "training threads (default: the run's config)")
      ->check(CLI::NonNegativeNumber);
  one->callback([dir, index, threads] { RunOneCommand(*dir, *index, *threads); });
}

// dynid sweep status: the counts of a sweep folder.
void AddStatusCommand(CLI::App* sweep_cmd) {
  auto sdir = std::make_shared<std::string>();
  auto sjson = std::make_shared<bool>(false);
  CLI::App* status = sweep_cmd->add_subcommand(
      "status",
      "Counts of a sweep folder's runs: done / running / failed / left (and queued on Slurm),\n"
      "with the errors of failed runs. --json prints {title, runs, done, failed, running,\n"
      "pending, left[, queued]}.");
  status->add_option("dir", *sdir, "sweep folder")->required();
  status->add_flag("--json", *sjson, "print one JSON object");
  status->callback([sdir, sjson] { StatusCommand(*sdir, *sjson); });
}

// dynid sweep wait: wait for a Slurm array, then the counts.
void AddWaitCommand(CLI::App* sweep_cmd) {
  auto wdir = std::make_shared<std::string>();
  auto wopt = std::make_shared<sweep::WaitOptions>();
  CLI::App* wait = sweep_cmd->add_subcommand(
      "wait",
      "Wait until Slurm holds none of the sweep's tasks, then print the counts (and rebuild\n"
      "results.csv in run order when every run has finished). Exit 1 when runs failed or are\n"
      "left (cancelled, node failure): resubmit with dynid sweep run --backend slurm.");
  wait->add_option("dir", *wdir, "sweep folder")->required();
  wait->add_option("--timeout", wopt->timeout_seconds,
                   "give up after this many seconds (0: never)");
  wait->add_option("--poll", wopt->poll_seconds, "seconds between squeue calls")
      ->check(CLI::PositiveNumber);
  wait->callback([wdir, wopt] {
    const sweep::SweepCounts c = sweep::WaitSlurm(*wdir, *wopt);
    PrintCounts(c);
    if (c.failed > 0) PrintFailures(*wdir);
    if (c.failed > 0 || c.left() > 0) ExitWith(1);
  });
}

// dynid sweep report: tables, statistics and figures of a sweep folder.
void AddReportCommand(CLI::App* sweep_cmd) {
  auto rdir = std::make_shared<std::string>();
  auto ropt = std::make_shared<sweep::ReportOptions>();
  auto rout = std::make_shared<std::string>();
  auto no_figures = std::make_shared<bool>(false);
  CLI::App* report = sweep_cmd->add_subcommand(
      "report",
      "Write DIR/report/README.md and figures (PNG + SVG, drawn by matplotlib): per point and\n"
      "per axis value n, mean ± std and the five-number summary of --metric on one evaluation\n"
      "set, within each combination of the other axes and pooled; with repeats, one-way ANOVA,\n"
      "Tukey HSD and compact letters (values sharing a letter do not differ). Figures: the\n"
      "metric against each numeric axis with error bars, box plots with the letters, training\n"
      "curves (history.csv), measured vs predicted outputs of the best run.");
  report->add_option("dir", *rdir, "sweep folder")->required();
  report->add_option("--metric", ropt->metric, "results.csv column (default mae_mean)");
  report->add_option("--group", ropt->group, "report only this axis (default: every axis)");
  report->add_option("--eval", ropt->eval,
                     "evaluation set: validation, test (loto folds) or an [evaluate] set's name "
                     "(default: the first after validation)");
  report->add_option("--alpha", ropt->alpha, "family-wise error rate of Tukey's test")
      ->check(CLI::Range(1e-12, 1.0 - 1e-12));
  report->add_option("--out", *rout, "report folder (default DIR/report)");
  report->add_flag("--no-figures", *no_figures, "the markdown only");
  report->callback([rdir, ropt, rout, no_figures] {
    ropt->out_dir = *rout;
    ropt->figures = !*no_figures;
    const sweep::ReportSummary s = sweep::WriteReport(*rdir, *ropt);
    Print(fmt::format("wrote {} ({} rows of '{}', {} figure files)\n", s.markdown.string(), s.rows,
                      s.eval, s.figures.size()));
  });
}

void SetupSweepCommand(CLI::App& app) {
  CLI::App* sweep_cmd = app.add_subcommand(
      "sweep",
      "Sweeps: train a configuration over axes of its keys (grid or zip), with repeats and\n"
      "optional leave-one-trajectory-out folds, on this machine's cores or on a Slurm cluster;\n"
      "gather every run into DIR/results.csv (one row per run and evaluation set) and report it\n"
      "with statistics and figures. The spec format is in docs/sweeps.md.");
  sweep_cmd->require_subcommand(1);
  AddRunCommand(sweep_cmd);
  AddRunOneCommand(sweep_cmd);
  AddStatusCommand(sweep_cmd);
  AddWaitCommand(sweep_cmd);
  AddReportCommand(sweep_cmd);
}

}  // namespace

DYNID_REGISTER_COMMAND(30, SetupSweepCommand);

}  // namespace dynid::cli
