// Running a sweep: the sweep folder, one run (`dynid sweep run-one`, what every backend
// executes), the local backend (child processes on this machine's cores) and the folder's
// status. docs/sweeps.md describes the folder:
//
//   DIR/sweep.json            what the folder holds (spec, fingerprint, runs, axis columns)
//   DIR/spec.toml             the effective spec (after --set)
//   DIR/runs/r0007/run.json   the run: point, repeat, fold, labels, seeds, evaluation sets
//   DIR/runs/r0007/config.toml  its resolved training configuration (dynid train --config)
//   DIR/runs/r0007/{model.h5, metrics.json, history.csv, eval-<set>.json, timing.json, log.txt}
//   DIR/runs/r0007/rows.csv   its rows of the results table, written last: the run is finished
//   DIR/results.csv           every finished run's rows
//
// A run is pending until its rows.csv exists; an interrupted run (SIGINT, kill -9, power loss)
// is pending and, run again, resumes from its checkpoint to the result of an uninterrupted run.
#ifndef DYNID_SWEEP_RUNNER_H_
#define DYNID_SWEEP_RUNNER_H_

#include <atomic>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "dynid/sweep/spec.h"

namespace dynid::sweep {

enum class RunState { kPending, kRunning, kDone, kFailed };
const char* RunStateToString(RunState s);

struct SweepCounts {
  int total = 0;
  int done = 0;
  int failed = 0;
  int running = 0;  // a process holds the run's lock (this machine, or a shared file system)
  int pending = 0;  // everything else (queued on Slurm or not started)
  int left() const { return total - done - failed; }
};

// What DIR/sweep.json records.
struct SweepInfo {
  std::string title;
  std::filesystem::path spec;
  std::string fingerprint;
  int runs = 0;
  std::vector<std::string> axis_columns;  // axes, then ties
  std::vector<std::string> axes;          // the axes alone
};

// Creates the sweep folder for `runs` (run folders with run.json and config.toml, spec.toml,
// sweep.json), or checks that `dir` already holds exactly this sweep. Refuses a folder that
// holds another sweep (another fingerprint) or other files. With `retry_failed`, failed runs are
// made pending again (their outputs removed). Rebuilds results.csv from the run folders.
void PrepareFolder(const SweepSpec& spec, const std::vector<RunSpec>& runs,
                   const std::filesystem::path& dir, bool retry_failed);

SweepInfo ReadSweepInfo(const std::filesystem::path& dir);
RunState StateOf(const std::filesystem::path& dir, int index);
SweepCounts CountRuns(const std::filesystem::path& dir);
// The error message of a failed run ("" otherwise).
std::string FailureOf(const std::filesystem::path& dir, int index);

// results.csv from every finished run's rows.csv, in run order (atomic). Appends as runs end
// keep the file current; this makes it canonical (e.g. when a sweep completes).
void RebuildResults(const std::filesystem::path& dir);

struct RunOneOptions {
  int threads = 0;  // training threads; 0 = the configuration's training.threads
  const std::atomic<bool>* stop = nullptr;  // checkpoint and return when it becomes true
};

enum class RunOneOutcome {
  kDone,         // trained, evaluated, rows written
  kFailed,       // the error is recorded in the rows; the sweep goes on
  kInterrupted,  // stopped with a checkpoint; still pending
  kAlreadyDone,  // rows.csv existed
};

// Runs run `index` of the sweep in `dir`: trains (resuming a checkpoint), evaluates on each
// evaluation set, times single-window inference, writes the run's rows and appends them to
// results.csv. Throws dynid::Error when the run cannot be started (no such run, another process
// runs it); errors of the run itself are recorded as a failed run.
RunOneOutcome RunOne(const std::filesystem::path& dir, int index, const RunOneOptions& options);

struct LocalOptions {
  int jobs = 0;     // runs at once; 0 = cores / threads
  int threads = 0;  // training threads of each run; 0 = cores / jobs
  bool progress = true;
  std::filesystem::path program;  // the dynid executable for runs ("" = this process's own)
  const std::atomic<bool>* stop = nullptr;  // stop runs (they checkpoint) and return

  bool IsValid(std::string* error) const;
};

struct LocalSummary {
  SweepCounts counts;  // at the end
  int jobs = 0;
  int threads = 0;
  int started = 0;
  bool interrupted = false;
  double seconds = 0.0;
  // Per run started here: wall time of the child process minus the training, evaluation and
  // inference-timing time it reports (spawn, configuration, CSV append, exit).
  double overhead_mean_seconds = 0.0;
  double overhead_max_seconds = 0.0;
  std::string BriefReport() const;
};

// Runs the pending runs of the prepared folder `dir` as child processes (`dynid sweep run-one`),
// `jobs` at a time. Children die with the coordinator (kill -9 included). Holds DIR/.sweep.lock
// so that two coordinators never share a folder.
LocalSummary RunLocal(const std::filesystem::path& dir, const LocalOptions& options);

// Processor cores this process may use (sched_getaffinity).
int AvailableCores();

// The jobs x threads layout RunLocal uses for `options` (0 = automatic) with `runs_left` runs
// to do on `cores` cores: runs side by side first (1 thread each while runs_left >= cores),
// threads (at most 2, the BRNN's directions) for the cores fewer runs leave idle.
std::pair<int, int> LocalLayout(const LocalOptions& options, int cores, int runs_left);

// The path of the running executable (/proc/self/exe).
std::filesystem::path SelfExecutable();

}  // namespace dynid::sweep

#endif  // DYNID_SWEEP_RUNNER_H_
