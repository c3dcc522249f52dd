#include "dynid/sweep/slurm.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <pwd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "dynid/core/error.h"
#include "dynid/core/process.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/file_lock.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// For the submission script, which bash reads.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (const char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

// The array offset in a task's comment "offset=N" (our submission scripts write it).
int ParseOffset(const std::string& comment) {
  const char* first = comment.data() + 7;
  const char* last = comment.data() + comment.size();
  int offset = 0;
  const auto [end, ec] = std::from_chars(first, last, offset);
  if (ec != std::errc() || end != last) {
    throw Error(fmt::format("squeue: comment '{}' of a dynid task: expected offset=N", comment));
  }
  return offset;
}

std::string UserName() {
  // getpwuid_r: getpwuid's static result is not thread-safe.
  passwd pw{};
  passwd* found = nullptr;
  std::vector<char> buffer(16384);
  if (::getpwuid_r(::getuid(), &pw, buffer.data(), buffer.size(), &found) == 0 &&
      found != nullptr) {
    return pw.pw_name;
  }
  return std::to_string(::getuid());
}

// MaxArraySize of the cluster (highest array index + 1); Slurm's default when unknown.
int MaxArraySize() {
  const CapturedOutput r = RunCaptured({"scontrol", "show", "config"}, /*stderr_to_null=*/true);
  std::istringstream in(r.out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("MaxArraySize", 0) != 0) continue;
    const size_t eq = line.find('=');
    if (eq != std::string::npos) {
      try {
        return std::stoi(line.substr(eq + 1));
      } catch (const std::exception&) {
        break;
      }
    }
  }
  return 1001;
}

}  // namespace

bool SlurmOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (max_parallel < 0) return fail("--max-parallel must be >= 0 (0: no limit)");
  if (threads < 1) return fail("--threads must be >= 1 for the Slurm backend");
  for (const std::string& a : sbatch_args) {
    if (a.rfind("--array", 0) == 0 || a.rfind("--job-name", 0) == 0 || a.rfind("-J", 0) == 0) {
      return fail("--sbatch '" + a + "': dynid sets the array and the job name itself");
    }
  }
  return true;
}

std::string SlurmJobName(const fs::path& dir) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const char c : fs::absolute(dir).lexically_normal().string()) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return fmt::format("dynid-{:08x}", static_cast<std::uint32_t>(h ^ (h >> 32)));
}

std::string CompressIndices(const std::vector<int>& indices) {
  std::string out;
  for (size_t i = 0; i < indices.size();) {
    size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += j == i ? std::to_string(indices[i]) : fmt::format("{}-{}", indices[i], indices[j]);
    i = j + 1;
  }
  return out;
}

std::map<int, std::string> SlurmQueuedRuns(const fs::path& dir) {
  // One line per array task (-r); the task id in %K, the offset of its array in the comment.
  const CapturedOutput r = RunCaptured(
      {"squeue", "-h", "-r", "-u", UserName(), "-n", SlurmJobName(dir), "-o", "%K|%k|%T"});
  if (r.status != 0) {
    throw Error(fmt::format(
        "squeue failed (exit {}): is Slurm reachable from here (SLURM_CONF, munge)?", r.status));
  }
  std::map<int, std::string> queued;
  std::istringstream in(r.out);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string task, comment, state;
    std::getline(fields, task, '|');
    std::getline(fields, comment, '|');
    std::getline(fields, state, '|');
    int offset = 0;
    if (comment.rfind("offset=", 0) == 0) offset = ParseOffset(comment);
    if (task.empty() || task.find_first_not_of("0123456789") != std::string::npos) continue;
    queued[std::stoi(task) + offset] = state;
  }
  return queued;
}

namespace {

// The sbatch script of one array: the runs `ids` (offset + id is the run number).
std::string SubmissionScript(const SweepInfo& info, const fs::path& abs_dir,
                             const fs::path& program, const SlurmOptions& options,
                             const std::vector<int>& ids, int offset) {
  std::string script = "#!/bin/bash\n";
  script +=
      fmt::format("# dynid sweep '{}': {} runs of {}\n", info.title, ids.size(), abs_dir.string());
  script += fmt::format("#SBATCH --job-name={}\n", SlurmJobName(abs_dir));
  script += fmt::format("#SBATCH --comment=offset={}\n", offset);
  script += fmt::format("#SBATCH --array={}{}\n", CompressIndices(ids),
                        options.max_parallel > 0 ? fmt::format("%{}", options.max_parallel) : "");
  script += fmt::format("#SBATCH --cpus-per-task={}\n", options.threads);
  script += fmt::format("#SBATCH --output={}/slurm/%A_%a.log\n", abs_dir.string());
  if (!options.partition.empty())
    script += fmt::format("#SBATCH --partition={}\n", options.partition);
  for (const std::string& a : options.sbatch_args) script += "#SBATCH " + a + "\n";
  script += fmt::format(
      "exec {} sweep run-one {} --index $((SLURM_ARRAY_TASK_ID + {})) "
      "--threads {}\n",
      ShellQuote(program.string()), ShellQuote(abs_dir.string()), offset, options.threads);
  return script;
}

// Appends the submitted jobs to slurm/jobs.json (an unreadable record starts again).
void RecordJobs(const fs::path& jobs, const SlurmSubmission& s) {
  nlohmann::json record = nlohmann::json::array();
  if (fs::exists(jobs)) {
    std::ifstream in(jobs);
    try {
      record = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
      record = nlohmann::json::array();
    }
  }
  for (size_t i = 0; i < s.job_ids.size(); ++i) {
    record.push_back({{"job_id", s.job_ids[i]}, {"script", s.scripts[i].string()}});
  }
  io::WriteFileAtomic(jobs, record.dump(2) + "\n");
}

}  // namespace

SlurmSubmission SubmitSlurm(const fs::path& dir, const SlurmOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  io::FileLock coordinator(dir / ".sweep.lock", io::FileLock::Mode::kTry);
  if (!coordinator.held()) {
    throw Error(
        fmt::format("{}: another 'dynid sweep run' is running on this folder", dir.string()));
  }
  const SweepInfo info = ReadSweepInfo(dir);
  const std::map<int, std::string> queued = SlurmQueuedRuns(dir);
  std::vector<int> todo;
  for (int i = 0; i < info.runs; ++i) {
    if (!queued.contains(i) && StateOf(dir, i) == RunState::kPending) todo.push_back(i);
  }
  SlurmSubmission s;
  if (todo.empty()) return s;
  const fs::path abs_dir = fs::absolute(dir).lexically_normal();
  const fs::path program = options.program.empty() ? SelfExecutable() : options.program;
  const int block = MaxArraySize();
  fs::create_directories(abs_dir / "slurm");
  int serial = 0;
  while (fs::exists(abs_dir / "slurm" / fmt::format("submit-{}.sh", serial))) ++serial;
  // Array indices must stay below MaxArraySize: cut the runs into blocks with an offset.
  for (size_t first = 0; first < todo.size();) {
    const int offset = (todo[first] / block) * block;
    std::vector<int> ids;
    size_t j = first;
    while (j < todo.size() && todo[j] < offset + block) ids.push_back(todo[j++] - offset);
    const std::string script = SubmissionScript(info, abs_dir, program, options, ids, offset);
    const fs::path path = abs_dir / "slurm" / fmt::format("submit-{}.sh", serial++);
    io::WriteFileAtomic(path, script);
    fs::permissions(path, fs::perms::owner_exec, fs::perm_options::add);
    const CapturedOutput r = RunCaptured({"sbatch", "--parsable", path.string()});
    std::string id = r.out.substr(0, r.out.find_first_of(";\n"));
    if (r.status != 0 || id.empty()) {
      throw Error(fmt::format("sbatch {} failed (exit {}){}", path.string(), r.status,
                              s.job_ids.empty() ? ""
                                                : fmt::format("; jobs {} were submitted before it",
                                                              fmt::join(s.job_ids, ", "))));
    }
    s.job_ids.push_back(id);
    s.scripts.push_back(path);
    s.tasks += static_cast<int>(ids.size());
    first = j;
  }
  RecordJobs(abs_dir / "slurm" / "jobs.json", s);
  return s;
}

SweepCounts WaitSlurm(const fs::path& dir, const WaitOptions& options) {
  const auto start = Clock::now();
  const bool tty = options.progress && ::isatty(2) == 1;
  std::string last_line;
  SweepCounts c;
  while (true) {
    const std::map<int, std::string> queued = SlurmQueuedRuns(dir);
    c = CountRuns(dir);
    int running = 0;
    for (const auto& [index, state] : queued) running += state == "RUNNING" ? 1 : 0;
    const std::string line =
        fmt::format("sweep: {} done / {} running / {} failed / {} queued / {} left of {}", c.done,
                    std::max(running, c.running), c.failed,
                    static_cast<int>(queued.size()) - running, c.left(), c.total);
    if (options.progress && line != last_line) {
      // Progress is best-effort: a terminal that went away must not stop the wait.
      (void)std::fprintf(stderr, tty ? "\r%s\033[K" : "%s\n", line.c_str());
      (void)std::fflush(stderr);
      last_line = line;
    }
    if (queued.empty() && c.running == 0) break;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
    if (options.timeout_seconds > 0.0 && elapsed > options.timeout_seconds) {
      if (tty) (void)std::fputs("\n", stderr);  // ends the progress line; best-effort
      throw Error(fmt::format("{}: still {} runs in Slurm after {:.0f} s", dir.string(),
                              queued.size(), elapsed));
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(options.poll_seconds));
  }
  if (tty) (void)std::fputs("\n", stderr);  // ends the progress line; best-effort
  if (c.left() == 0) RebuildResults(dir);
  return c;
}

}  // namespace dynid::sweep
