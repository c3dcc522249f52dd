// dynid baseline: the studies' analytic baseline models as predictors over recordings. Thin:
// parse, call dynid::sim, print.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "command.h"
#include "dynid/data/reader.h"
#include "dynid/sim/hexapod_baseline.h"

namespace dynid::cli {
namespace {

struct BaselineArgs {
  sim::HexapodBaselineOptions o;
  std::string model;
  std::string on_bad_row = "error";  // --on-bad-row, parsed into o.on_bad_row
  bool json = false;
};

void SetupBaselineCommand(CLI::App& app) {
  auto a = std::make_shared<BaselineArgs>();
  CLI::App* cmd = app.add_subcommand(
      "baseline",
      "Run a study's analytic baseline model as a predictor over recordings and score it.\n"
      "hexapod_leg: the hexapod study's leg dynamics (eq. 1-2, Tables 1-2): from the --history\n"
      "most recent theta_real samples and the command theta_des, theta_real --horizon samples\n"
      "ahead (the windows of a regressor with past = history - 1, offset = horizon), by a\n"
      "quadratic state fit and Euler steps of the rigid-rod leg and its P-controlled servos at\n"
      "the control rate. Prints MAE and RMSE per joint, the cumulative MAE (their sum) and the\n"
      "time per prediction; --json as one document with per_file.\n"
      "The leg's parameters are `dynid simulate hexapod_leg`'s keys (--config, --set): the\n"
      "defaults are the study's Tables 1-2.\n"
      "Example: dynid baseline hexapod_leg --data runs/leg/vanilla --json");
  cmd->add_option("model", a->model, "the baseline: hexapod_leg")
      ->check(CLI::IsMember({"hexapod_leg"}))
      ->required();
  cmd->add_option("--data", a->o.data, "recordings (files or folders)")->required();
  cmd->add_option("--config", a->o.config,
                  "a `dynid simulate hexapod_leg` TOML for the leg's parameters");
  cmd->add_option("--set", a->o.overrides, "override a key: --set leg.tibia_mass=0.05");
  cmd->add_option("--history", a->o.history, "measurements the state is fitted to (default 4)");
  cmd->add_option("--horizon", a->o.horizon, "samples ahead predicted (default 2)");
  cmd->add_option("--des", a->o.des, "command column pattern (default theta_des_{joint})");
  cmd->add_option("--real", a->o.real, "measured column pattern (default theta_real_{joint})");
  AddOnBadRowOption(cmd, &a->on_bad_row, "error (default) or skip");
  cmd->add_option("--threshold", a->o.threshold,
                  "contact detection (the study's Fig. 7): per file, the first target row where "
                  "the error of any joint exceeds this [rad] (JSON: per_file.<file>.exceeds_row)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--json", a->json, "print the summary as one JSON document");
  cmd->callback([a] {
    a->o.on_bad_row = data::StringToOnBadRow(a->on_bad_row);
    const sim::HexapodBaselineSummary s = sim::RunHexapodBaseline(a->o);
    if (a->json) {
      Print(s.ToJson().dump(2) + "\n");
    } else {
      Print(s.Report());
    }
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(72, SetupBaselineCommand);

}  // namespace dynid::cli
