// dynid identify: physical parameter identification from a TOML configuration.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/ident/identify.h"
#include "dynid/io/atomic_file.h"

namespace {

void SetupIdentifyCommand(CLI::App& app) {
  namespace ident = dynid::ident;
  // The names of the choices come from their enums' tables (what the loader accepts).
  CLI::App* cmd = app.add_subcommand(
      "identify",
      fmt::format(
          "Identify physical parameters (inertia, friction, offsets) by least squares.\n"
          "Input: a TOML configuration (docs/identification.md). [model] kind = "
          "\"single_joint\" (friction = {frictions}, sign = {signs}, offset) or kind = "
          "\"chain\" (urdf, base, tip, coulomb, viscous, offset, spring_joints: the base "
          "inertial parameters of a URDF chain with per-joint friction and springs); [data] "
          "files (globs)/dir/exclude and the columns q, qd, qdd, tau (chain: patterns with "
          "{{joint}}, defaults ang_{{joint}}, vel_{{joint}}, torq_{{joint}}; qdd differentiated "
          "from qd, filter_hz low-passes first); optional [validation] files; [solver] method "
          "(chain: {solvers}; consistent: every link physically consistent, log-Cholesky, "
          "friction >= 0), loss ({losses}), loss_scale, max_iterations, prior_weight "
          "(consistent); [output] params, urdf (chain).\n"
          "Output: the solver summary, the parameters with standard errors, RMSE and R2 (chain: "
          "per joint too) on the identification and validation data; --json prints the same as "
          "JSON, --out writes it to a file; chain: [output] params writes a parameter file for "
          "`dynid rbd --params`, [output] urdf the URDF with identified inertials (warnings on "
          "stderr name the links left unchanged). --loto (chain): leave-one-trajectory-out over "
          "the data files, MAE per joint on each held-out file against the URDF model's.",
          fmt::arg("frictions", dynid::JoinedNamesOf(ident::kAllFrictionKinds,
                                                     ident::FrictionKindToString, " | ")),
          fmt::arg("signs",
                   dynid::JoinedNamesOf(ident::kAllSignModes, ident::SignModeToString, " | ")),
          fmt::arg("solvers", dynid::JoinedNamesOf(ident::kAllChainSolvers,
                                                   ident::ChainSolverToString, " | ")),
          fmt::arg("losses",
                   dynid::JoinedNamesOf(ident::kAllLossKinds, ident::LossKindToString, " | "))));
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto overrides = std::make_shared<std::vector<std::string>>();
  auto loto = std::make_shared<bool>(false);
  auto residuals = std::make_shared<std::string>();
  cmd->add_option("--config", *config, "TOML configuration file")->required();
  cmd->add_option("--out", *out, "write {\"parameters\": {name: {value, std_error}}, ...} here");
  cmd->add_flag("--json", *json, "print the result as JSON instead of the text report");
  cmd->add_option("--set", *overrides, "override a configuration key: --set solver.loss=huber");
  cmd->add_option("--residuals", *residuals,
                  "single_joint: write sample,validation,measured,fitted,residual per sample "
                  "(CSV; `dynid plot identify` draws it)");
  cmd->add_flag("--loto", *loto,
                "chain: leave-one-trajectory-out evaluation over the [data] files instead of one "
                "identification");
  cmd->callback([config, out, json, overrides, loto, residuals]() {
    const dynid::ident::IdentifyConfig cfg = dynid::ident::LoadIdentifyConfig(*config, *overrides);
    if (*loto) {
      const dynid::ident::LotoResult result = dynid::ident::RunIdentifyLoto(cfg);
      const std::string document = result.json.dump(2) + "\n";
      if (!out->empty()) dynid::io::WriteFileAtomic(*out, document);
      dynid::cli::Print(*json ? document : result.report);
      return;
    }
    const dynid::ident::IdentifyResult result = dynid::ident::RunIdentify(cfg);
    for (const std::string& w : result.warnings) {
      dynid::cli::Print("dynid identify: warning: " + w + "\n", stderr);
    }
    const std::string document = result.json.dump(2) + "\n";
    dynid::OutputSet outputs;  // both or neither
    if (!out->empty()) outputs.Write(*out, document);
    if (!residuals->empty()) outputs.Write(*residuals, dynid::ident::ResidualsCsv(result));
    outputs.Commit();
    dynid::cli::Print(*json ? document : result.report);
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(70, SetupIdentifyCommand);
