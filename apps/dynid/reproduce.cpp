// dynid reproduce: the four studies' tables and figures, our numbers beside the paper's. Thin:
// parse, call dynid::reproduce, print.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/reproduce/study.h"
#include "dynid/sweep/backend.h"
#include "dynid/sweep/runner.h"

#ifndef DYNID_DEFAULT_EXPERIMENTS
#define DYNID_DEFAULT_EXPERIMENTS ""
#endif

namespace dynid::cli {
namespace {

namespace fs = std::filesystem;

std::atomic<bool> g_reproduce_stop{false};
extern "C" void OnReproduceStopSignal(int /*signal*/) { g_reproduce_stop.store(true); }

// The flags bind straight into the library's options (no second copy of its fields).
struct ReproduceArgs {
  ReproduceArgs() { options.out = "runs/reproduce"; }
  std::string study;
  std::string experiments;
  std::string backend = "local";  // reproduce::StringToSweepBackend's spellings
  bool quiet = false;
  reproduce::ReproduceOptions options;
};

// The experiments folder: --experiments, $DYNID_EXPERIMENTS, <prefix>/share/dynid/experiments
// beside an installed program, else the source tree this program was built from.
fs::path ExperimentsDir(const std::string& flag) {
  if (!flag.empty()) return flag;
  // NOLINTNEXTLINE(concurrency-mt-unsafe): read once by the CLI before any thread starts
  if (const char* env = std::getenv("DYNID_EXPERIMENTS"); env != nullptr && *env != 0) {
    return env;
  }
  fs::path installed = sweep::SelfExecutable().parent_path() / "../share/dynid/experiments";
  if (fs::is_directory(installed)) return installed;
  return DYNID_DEFAULT_EXPERIMENTS;
}

// Exit codes beyond main's 0/1/2: 130 for an interrupted reproduction.
[[noreturn]] void ExitReproduce(int code) {
  std::exit(code);  // NOLINT(concurrency-mt-unsafe): the CLI's only thread, studies finished
}

void Run(const ReproduceArgs& a) {
  const fs::path experiments = ExperimentsDir(a.experiments);
  std::vector<std::string> studies;
  if (a.study == "all") {
    studies = reproduce::StudyNames();
  } else {
    studies.push_back(a.study);
  }
  reproduce::ReproduceOptions o = a.options;
  o.progress = !a.quiet;
  o.stop = &g_reproduce_stop;
  o.backend = reproduce::StringToSweepBackend(a.backend);
  std::string error;
  if (!o.IsValid(&error)) throw Error(error);
  // Every manifest is read before anything runs: a typo fails in a second, not after an hour.
  std::vector<reproduce::Study> loaded;
  loaded.reserve(studies.size());
  for (const std::string& s : studies) {
    loaded.push_back(reproduce::Study::FromFile(reproduce::FindStudy(s, experiments)));
  }
  // SIGINT and SIGTERM are valid signals: std::signal cannot fail here.
  (void)std::signal(SIGINT, OnReproduceStopSignal);
  (void)std::signal(SIGTERM, OnReproduceStopSignal);
  int failed = 0;
  bool interrupted = false;
  for (const reproduce::Study& study : loaded) {
    const reproduce::ReproduceSummary s = reproduce::Reproduce(study, o);
    int ran = 0;
    for (const reproduce::ItemSummary& i : s.items) ran += i.ran ? 1 : 0;
    Print(fmt::format("{}: {} items run, {} failed, {:.1f} s; wrote {}\n", study.name, ran,
                      s.failed(), s.seconds, s.readme.string()));
    failed += s.failed();
    if (s.interrupted) {
      interrupted = true;
      break;
    }
  }
  (void)std::signal(SIGINT, SIG_DFL);
  (void)std::signal(SIGTERM, SIG_DFL);
  // The summaries before stderr's last word; main checks the final flush of a successful run,
  // and a failed one exits non-zero anyway.
  (void)std::fflush(stdout);
  if (interrupted) {
    Print("dynid: interrupted; run the same command again to resume\n", stderr);
    ExitReproduce(130);
  }
  if (failed > 0) {
    Print(fmt::format("dynid: {} items failed (their errors are in the READMEs)\n", failed),
          stderr);
    ExitReproduce(1);
  }
}

void SetupReproduceCommand(CLI::App& app) {
  auto a = std::make_shared<ReproduceArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reproduce",
      "Reproduce a study's tables and figures: runs (or resumes) every item of\n"
      "experiments/<study>/reproduce.toml (simulations, trainings, identifications, sweeps) and\n"
      "writes DIR/<study>/README.md with the paper's numbers beside ours, the figures, the exact\n"
      "commands and one line per deviation. Interrupted? Run the same command again: finished\n"
      "steps and runs are kept. Exit: 0 all items done, 1 an item failed, 130 interrupted.\n"
      "Example: dynid reproduce joint-module --quick --out runs/reproduce");
  cmd->add_option("study", a->study,
                  "baxter-brnn, lstm-hydraulic, hexapod-leg, joint-module, all, or a "
                  "reproduce.toml")
      ->required();
  cmd->add_option("--out", a->options.out, "output folder (default runs/reproduce): DIR/<study>/");
  cmd->add_flag("--quick", a->options.quick,
                "reduced sizes (few epochs, repeats, samples): tests the whole pipeline in "
                "minutes; the numbers are not the paper's");
  cmd->add_option("--backend", a->backend, "sweeps: local (default) or slurm")
      ->check(CLI::IsMember(NamesOf(sweep::kAllSweepBackends, sweep::SweepBackendToString)));
  cmd->add_option("--only", a->options.only, "run one item (its id, e.g. fig4)");
  cmd->add_option("--baxter-test", a->options.baxter_test,
                  "the released Baxter test trajectories (as datasets/fetch_baxter.sh lays them "
                  "out); without it Table 2 is leave-one-trajectory-out on the training files");
  cmd->add_option("--jobs", a->options.jobs, "sweeps: runs at once (default: one per core)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--experiments", a->experiments,
                  "folder of the study manifests (default: $DYNID_EXPERIMENTS, the installed "
                  "share/dynid/experiments, or the source tree's experiments/)");
  cmd->add_option("--shared", a->options.shared,
                  "shared data folder for {shared} (default: $DYNID_SHARED_DIR)");
  cmd->add_option("--program", a->options.program,
                  "the dynid executable steps run (default: this one)");
  cmd->add_flag("--quiet", a->quiet, "no progress lines");
  cmd->callback([a] { Run(*a); });
}

}  // namespace

DYNID_REGISTER_COMMAND(95, SetupReproduceCommand);

}  // namespace dynid::cli
