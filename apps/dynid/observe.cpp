// dynid observe: the momentum observer's external-torque estimate over a recording. Thin:
// parse, call dynid::observer, print.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/observer/observe_file.h"

namespace dynid::cli {
namespace {

struct ObserveArgs {
  observer::ObserveFileOptions o;
  std::string on_bad_row = "error";  // --on-bad-row, parsed into o.on_bad_row
  std::string params;
  bool json = false;
};

void SetupObserveCommand(CLI::App& app) {
  auto a = std::make_shared<ObserveArgs>();
  CLI::App* cmd = app.add_subcommand(
      "observe",
      "Estimate the external torque on a single joint with the generalized-momentum observer\n"
      "(r_k = K_O (p_k - p_0 - S_k), algorithms.md section 5) over a recording of q, qd and the\n"
      "motor signal, with the inertia and friction of `dynid identify` (--params its JSON, or\n"
      "--inertia/--fc/--fv/...). Writes t, r, r*scale (and the measured external torque) per\n"
      "sample to --out; with --external, RMSE and R2 of r*scale against it.\n"
      "Example: dynid observe --data brake_4V.csv --params identify.json --sign-epsilon 0.01\n"
      "  --external brake_torque --scale 5 --out residual.csv");
  cmd->add_option("--data", a->o.data, "recording (text or HDF5): one trajectory")->required();
  cmd->add_option("--params", a->params,
                  "identified parameters: `dynid identify --json` (or --out) of a single joint");
  cmd->add_option("--inertia", a->o.model.inertia, "I (in the motor signal's units per rad/s2)");
  cmd->add_option("--fc", a->o.model.f_c, "Coulomb friction f_c");
  cmd->add_option("--fv", a->o.model.f_v, "viscous friction f_v");
  cmd->add_option("--fs", a->o.model.f_s, "static (Stribeck) friction f_s (default: f_c)");
  cmd->add_option("--vs", a->o.model.v_s, "Stribeck velocity v_s");
  cmd->add_option("--delta", a->o.model.delta, "Stribeck exponent");
  cmd->add_option("--sign-epsilon", a->o.model.sign_epsilon,
                  "friction sign tanh(qd/eps); 0 = sgn (default)");
  cmd->add_option("--q", a->o.q, "position column (default q_joint)");
  cmd->add_option("--qd", a->o.qd, "velocity column (default qd_joint)");
  cmd->add_option("--tau", a->o.tau,
                  "motor signal column, in the parameters' units (default current)");
  cmd->add_option("--external", a->o.external, "measured external torque column to compare with");
  cmd->add_option(
      "--scale", a->o.scale,
      "r * scale is compared and thresholded (e.g. the torque constant: current -> Nm)");
  cmd->add_option("--gain", a->o.gain, "observer gain K_O [1/s] (default 50; K_O dt < 1)");
  cmd->add_option("--dt", a->o.dt, "sampling period [s] (default: the recording's)");
  cmd->add_option("--threshold", a->o.threshold,
                  "contact when |r * scale| exceeds this (default 0: no detection)");
  AddOnBadRowOption(cmd, &a->on_bad_row, "error (default) or skip");
  cmd->add_option("--out", a->o.out, "CSV of t, r, r_scaled[, external], written atomically");
  cmd->add_flag("--json", a->json, "print the summary as one JSON document");
  cmd->callback([a] {
    observer::ObserveFileOptions o = a->o;
    o.on_bad_row = data::StringToOnBadRow(a->on_bad_row);
    const bool fs_given = a->o.model.f_s != 0.0;
    if (!a->params.empty()) {
      const double eps = o.model.sign_epsilon;
      observer::ReadIdentifiedParameters(a->params, &o.model);
      o.model.sign_epsilon = eps;
    } else if (!fs_given) {
      o.model.f_s = o.model.f_c;
    }
    const observer::ObserveFileSummary s = observer::ObserveFile(o);
    if (a->json) {
      Print(s.ToJson().dump(2) + "\n");
    } else {
      Print(s.Report());
      if (!o.out.empty()) Print("wrote " + o.out + "\n");
    }
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(75, SetupObserveCommand);

}  // namespace dynid::cli
