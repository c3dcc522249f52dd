// The Slurm backend of `dynid sweep run`: the pending runs of a prepared sweep folder become one
// job array (`sbatch --array=...%M`), each task running `dynid sweep run-one DIR --index
// $SLURM_ARRAY_TASK_ID`; the folder must be on a file system that the compute nodes share.
// Status comes from `squeue` (queued and running tasks, found by the sweep's job name) and from
// the run folders (finished runs), so it survives the controller forgetting old jobs.
// Resubmitting submits only what is neither finished nor queued.
#ifndef DYNID_SWEEP_SLURM_H_
#define DYNID_SWEEP_SLURM_H_

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "dynid/sweep/runner.h"

namespace dynid::sweep {

struct SlurmOptions {
  std::string partition;     // --partition ("" = the cluster's default)
  int max_parallel = 0;      // tasks running at once (%M of --array; 0 = no limit)
  int threads = 1;           // --cpus-per-task, and each run's training threads
  std::filesystem::path program;          // dynid as the nodes see it ("" = this executable)
  std::vector<std::string> sbatch_args;   // extra sbatch options (--time=1:00:00, --mem=4G)

  bool IsValid(std::string* error) const;
};

struct SlurmSubmission {
  std::vector<std::string> job_ids;  // one per array (large sweeps need several)
  int tasks = 0;                     // runs submitted
  std::vector<std::filesystem::path> scripts;
};

// The job name that marks this sweep's jobs in squeue ("dynid-" + a digest of the folder path).
std::string SlurmJobName(const std::filesystem::path& dir);

// The runs of `dir` that Slurm holds now, with their squeue state (PENDING, RUNNING, ...).
std::map<int, std::string> SlurmQueuedRuns(const std::filesystem::path& dir);

// Writes the array script(s) under DIR/slurm/ and submits them with sbatch. Runs that are
// finished, running or already queued are left out; nothing is submitted when none is left.
SlurmSubmission SubmitSlurm(const std::filesystem::path& dir, const SlurmOptions& options);

struct WaitOptions {
  double poll_seconds = 2.0;
  double timeout_seconds = 0.0;  // 0 = wait as long as it takes
  bool progress = true;
};

// Follows the sweep until Slurm holds none of its tasks and no run is running, then rebuilds
// results.csv when every run has finished. Returns the final counts; runs still left then
// ended without a result (cancelled, node failure) and are resubmitted by SubmitSlurm.
SweepCounts WaitSlurm(const std::filesystem::path& dir, const WaitOptions& options);

// Array index lists in sbatch's compressed form: {0,1,2,5,7,8} → "0-2,5,7-8".
std::string CompressIndices(const std::vector<int>& indices);

}  // namespace dynid::sweep

#endif  // DYNID_SWEEP_SLURM_H_
