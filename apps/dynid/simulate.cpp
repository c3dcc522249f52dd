// dynid simulate: simulated robots of the studies whose recordings were not published.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/sim/simulate.h"

namespace {

std::string RobotHelp() {
  std::string s = "Robots and their configuration keys (defaults; docs/simulate.md):\n";
  for (const dynid::sim::RobotInfo& r : dynid::sim::Robots()) {
    s += "\n" + r.name + ": " + r.description + "\n";
    for (const dynid::sim::KeyDoc& k : dynid::sim::RobotKeys(r.name)) {
      s += "  " + k.key + " = " + k.value + "  # " + k.help + "\n";
    }
  }
  return s;
}

void SetupSimulateCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Simulate a robot of a study whose recordings were not published and write recordings in "
      "the formats of real ones (text and/or HDF5, the study's columns and rate), "
      "deterministically from a seed, with the true parameters in DIR/truth.json.");
  auto robot = std::make_shared<std::string>();
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto overrides = std::make_shared<std::vector<std::string>>();
  auto quick = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  std::string robots;
  for (const dynid::sim::RobotInfo& r : dynid::sim::Robots()) {
    robots += (robots.empty() ? "" : ", ") + r.name;
  }
  cmd->add_option("robot", *robot, "one of: " + robots)->required();
  cmd->add_option("--config", *config, "TOML configuration (default: every key's default)");
  cmd->add_option("--out", *out, "output folder")->required();
  cmd->add_option("--set", *overrides, "override a key: --set recordings.seed=2");
  cmd->add_flag("--quick", *quick, "a short run (demos, smoke tests)");
  cmd->add_flag("--quiet", *quiet, "no progress on stderr");
  cmd->footer(RobotHelp());
  cmd->callback([robot, config, out, overrides, quick, quiet]() {
    dynid::sim::SimulateRequest request{*robot, *config, *overrides, *out, *quick};
    int last = -1;
    const bool show = !*quiet;
    dynid::sim::ProgressCallback progress = [&last, show](double f, const std::string& label) {
      const int percent = static_cast<int>(f * 100.0);
      if (show && percent != last) {
        last = percent;
        // Progress is best-effort: a terminal that went away must not fail the simulation.
        (void)std::fprintf(stderr, "\rsimulate: %3d%% (%s)        ", percent, label.c_str());
        if (percent >= 100) (void)std::fputc('\n', stderr);
      }
    };
    const dynid::sim::SimulateSummary s = dynid::sim::RunSimulate(request, progress);
    dynid::cli::Print(s.report);
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(90, SetupSimulateCommand);
