// dynid excite: optimal Fourier excitation trajectories for identification.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <string>

#include "command.h"
#include "dynid/core/atomic_file.h"
#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/data/text_io.h"
#include "dynid/ident/excitation.h"
#include "dynid/ident/excite.h"
#include "dynid/ident/joint_module.h"

namespace {

// The command's description; the algorithm and option names come from their enums' tables
// (what the loader accepts).
std::string ExciteDescription() {
  using dynid::JoinedNamesOf;
  namespace ident = dynid::ident;
  std::string unconstrained;
  for (const ident::LocalAlgorithm a : ident::kAllLocalAlgorithms) {
    if (!ident::IsUnconstrainedAlgorithm(a)) continue;
    unconstrained +=
        (unconstrained.empty() ? "" : ", ") + std::string(ident::LocalAlgorithmToString(a));
  }
  return fmt::format(
      "Design a periodic excitation trajectory (finite Fourier series, rest at both ends) "
      "that minimises the condition number (or -log det) of the identification regressor "
      "within joint position/velocity/acceleration limits, with NLopt (global: {global}; "
      "then local: {local}; the LD_ ones with analytic gradients for chains, {free} on "
      "limit-scaled candidates).\n"
      "Input: a TOML configuration ([trajectory] harmonics, period, rate, start, "
      "free_offsets (the start position as a design variable); [joints] "
      "names, q_min, q_max, qd_max, qdd_max; [model] kind = {kinds} "
      "(chain: urdf, base, tip, coulomb, viscous, offset, spring_joints: the base regressor "
      "of a URDF chain, joints and position/velocity limits from the URDF); [optimizer] "
      "criterion ({criteria}), seed, global, local, formulation ({formulations}), "
      "log_criterion, local_starts, continuation (powers of the soft condition number "
      "minimised before cond), polish_evaluations, polish (the polish run's algorithm, one "
      "of {polish}; {free}: a direct search of the exact criterion on limit-scaled "
      "candidates), hops, hop_size, hop_continuation (basin hopping from the best "
      "design), hop_round, hop_joints, threads (the result does not depend on threads), "
      "coulomb_smoothing (chains, formulation linear: the optimiser sees tanh(qd/eps) for "
      "sgn(qd) in the Coulomb columns; reported criteria stay exact), polish_smoothing, "
      "evaluations; see docs/identification.md).\n"
      "Output: a CSV with t, q_<joint>, qd_<joint>, qdd_<joint> over one period at the "
      "rate; prints the criterion of the best random feasible start and of the optimum. "
      "With --json, the design as JSON: criteria, the scaled regressor's condition number, "
      "per joint the limits, the peaks reached, and the coefficients (q0, a, b, and the "
      "position form q = a + sum b_n sin(n w t) + c_n cos(n w t) of the joint-module "
      "study's Table II).\n"
      "Draw it with `dynid plot excite FILE.csv`.",
      fmt::arg("global", JoinedNamesOf(ident::kAllGlobalStages, ident::GlobalStageToString, " | ")),
      fmt::arg("local",
               JoinedNamesOf(ident::kAllLocalStages, ident::LocalAlgorithmToString, " | ")),
      fmt::arg("polish",
               JoinedNamesOf(ident::kAllLocalAlgorithms, ident::LocalAlgorithmToString, " | ")),
      fmt::arg("free", unconstrained),
      fmt::arg("kinds", JoinedNamesOf(ident::kAllModelKinds, ident::ModelKindToString, " | ")),
      fmt::arg("criteria", JoinedNamesOf(ident::kAllExcitationCriteria,
                                         ident::ExcitationCriterionToString, " | ")),
      fmt::arg("formulations", JoinedNamesOf(ident::kAllExcitationFormulations,
                                             ident::ExcitationFormulationToString, " | ")));
}

void SetupExciteCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("excite", ExciteDescription());
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto json = std::make_shared<std::string>();
  cmd->add_option("--config", *config, "TOML configuration file")->required();
  cmd->add_option("--out", *out, "CSV file to write the trajectory to")->required();
  cmd->add_option("--json", *json, "also write the design (coefficients, criteria) to this file");
  cmd->callback([config, out, json]() {
    const dynid::ident::ExciteConfig c = dynid::ident::LoadExciteConfig(*config);
    const std::filesystem::path input[] = {*config};
    dynid::CheckNotAnInput(*out, input);
    if (!json->empty()) {
      dynid::CheckNotAnInput(*json, input);
      if (std::filesystem::absolute(*json) == std::filesystem::absolute(*out)) {
        throw dynid::Error("--json and --out name the same file");
      }
    }
    const dynid::ident::ExciteResult result = dynid::ident::RunExcite(c);
    // Both files or neither: a failed JSON write removes the CSV this run wrote.
    const std::string json_text =
        json->empty() ? std::string() : dynid::ident::ExciteJson(c, result).dump(2) + "\n";
    dynid::data::WriteTextFile(*out, result.samples);
    if (!json->empty()) {
      try {
        dynid::WriteFileAtomic(*json, json_text);
      } catch (...) {
        std::error_code ec;
        std::filesystem::remove(*out, ec);
        throw;
      }
    }
    dynid::cli::Print(result.report);
    dynid::cli::Print(fmt::format("wrote {} samples to {}\n", result.samples.rows(), *out));
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(80, SetupExciteCommand);
