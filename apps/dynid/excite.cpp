// dynid excite: optimal Fourier excitation trajectories for identification.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <string>

#include "command.h"
#include "dynid/core/atomic_file.h"
#include "dynid/data/text_io.h"
#include "dynid/ident/excite.h"

namespace {

void SetupExciteCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "excite",
      "Design a periodic excitation trajectory (finite Fourier series, rest at both ends) that "
      "minimises the condition number (or -log det) of the identification regressor within "
      "joint position/velocity/acceleration limits, with NLopt (global GN_ISRES or multistart, "
      "then local LN_COBYLA, LD_SLSQP/LD_MMA with analytic gradients for chains, or "
      "LN_BOBYQA/LN_SBPLX on limit-scaled candidates).\n"
      "Input: a TOML configuration ([trajectory] harmonics, period, rate, start, free_offsets "
      "(the start position as a design variable); [joints] "
      "names, q_min, q_max, qd_max, qdd_max; [model] kind = \"single_joint\" or \"chain\" "
      "(urdf, base, tip, coulomb, viscous, offset, spring_joints: the base regressor of a URDF "
      "chain, joints and position/velocity limits from the URDF); [optimizer] criterion, seed, "
      "global, local, formulation (constrained | linear | scaled), log_criterion, "
      "local_starts, continuation (powers of the soft condition number minimised before "
      "cond), polish_evaluations, polish (the polish run's algorithm; LN_SBPLX, LN_BOBYQA or "
      "LN_NELDERMEAD: a direct search of the exact criterion on limit-scaled candidates), hops, "
      "hop_size, hop_continuation (basin hopping from the best "
      "design), hop_round, hop_joints, threads (the result does not depend on threads), "
      "coulomb_smoothing (chains, formulation linear: the optimiser sees tanh(qd/eps) for "
      "sgn(qd) in the Coulomb columns; reported criteria stay exact), polish_smoothing, "
      "evaluations; see "
      "docs/identification.md).\n"
      "Output: a CSV with t, q_<joint>, qd_<joint>, qdd_<joint> over one period at the rate; "
      "prints the criterion of the best random feasible start and of the optimum.");
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("--config", *config, "TOML configuration file")->required();
  cmd->add_option("--out", *out, "CSV file to write the trajectory to")->required();
  cmd->callback([config, out]() {
    const dynid::ident::ExciteResult result =
        dynid::ident::RunExcite(dynid::ident::LoadExciteConfig(*config));
    const std::filesystem::path input[] = {*config};
    dynid::CheckNotAnInput(*out, input);
    dynid::data::WriteTextFile(*out, result.samples);
    std::fputs(result.report.c_str(), stdout);
    std::printf("wrote %ld samples to %s\n", static_cast<long>(result.samples.rows()),
                out->c_str());
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(80, SetupExciteCommand);
