// `dynid rbd`: rigid-body inverse dynamics of recorded trajectories from a URDF. Appends
// tau_rbd_<joint> columns to every file and, on request, compares them with the measured
// torques. The work is physics::RunInverseDynamics; this file parses options and prints.
#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/physics/rigid_body_torques.h"
#include "dynid/stats/metrics.h"

namespace dynid::cli {
namespace {

struct RbdArguments {
  std::string urdf;
  std::string base = "left_arm_mount";
  std::string tip = "left_hand";
  std::vector<std::string> data;
  std::string out;
  std::string params;
  std::string q_pattern = "ang_{joint}";
  std::string qd_pattern = "vel_{joint}";
  std::string tau_pattern = "torq_{joint}";
  double filter_hz = 0.0;
  double kinematics_delay = 0.0;
  double dt = 0.0;
  std::string on_bad_row = "error";
  bool report = false;
  bool json = false;
};

void PrintReport(const std::vector<std::string>& joints, const stats::RegressionMetrics& m,
                 const std::string& title, std::FILE* to) {
  std::string text = title + "\n";
  text += fmt::format("  {:<12} {:>10} {:>10} {:>10}\n", "joint", "MAE [Nm]", "RMSE [Nm]", "r2");
  for (size_t j = 0; j < joints.size(); ++j) {
    text += fmt::format("  {:<12} {:10.4f} {:10.4f} {:10.4f}\n", joints[j], m.mae[j], m.rmse[j],
                        m.r2[j]);
  }
  text += fmt::format("  {:<12} {:10.4f} {:10.4f} {:10.4f}   (r2 global {:.4f})\n", "mean",
                      m.mae_mean, m.rmse_mean, m.r2_mean, m.r2_global);
  Print(text, to);
}

void RunRbd(const RbdArguments& args) {
  physics::InverseDynamicsOptions o;
  o.physics.urdf = args.urdf;
  o.physics.base = args.base;
  o.physics.tip = args.tip;
  o.physics.parameters = args.params;
  o.physics.q = args.q_pattern;
  o.physics.qd = args.qd_pattern;
  o.physics.filter_hz = args.filter_hz;
  o.physics.kinematics_delay = args.kinematics_delay;
  o.physics = physics::LoadPhysicsFiles(o.physics);
  o.data = args.data;
  o.out = args.out;
  o.tau = args.tau_pattern;
  o.compare = args.report || args.json;
  o.dt = args.dt;
  o.on_bad_row = data::StringToOnBadRow(args.on_bad_row);
  const physics::InverseDynamicsResult r = physics::RunInverseDynamics(o);
  for (const std::string& m : r.skipped_rows) Print("dynid rbd: skipped " + m + "\n", stderr);
  Print(fmt::format("dynid rbd: {}; qdd: {}\n", r.model_description, r.acceleration_description),
        stderr);
  if (!r.total) return;
  if (args.report) {
    // With --json stdout holds the JSON document alone.
    std::FILE* to = args.json ? stderr : stdout;
    for (const auto& [name, m] : r.per_file) PrintReport(r.joints, m, name, to);
    PrintReport(r.joints, *r.total,
                fmt::format("all {} files ({} samples)", r.per_file.size(), r.samples), to);
  }
  if (args.json) Print(r.Json().dump(2) + "\n");
}

void SetupRbdCommand(CLI::App& app) {
  auto args = std::make_shared<RbdArguments>();
  CLI::App* command = app.add_subcommand(
      "rbd",
      "Rigid-body inverse dynamics of recorded trajectories from a URDF.\n"
      "Loads the serial chain --base → --tip (fixed links merged), computes\n"
      "tau = M(q) qdd + C(q, qd) qd + g(q) (RNEA) for every sample, with qdd from central\n"
      "differences of the velocities (optionally low-passed first), appends columns\n"
      "tau_rbd_<joint> and writes each file to --out under its own name, in its own\n"
      "delimiter. --report / --json compare with the measured torques (MAE, RMSE, r2).\n"
      "Columns map to URDF joint names through patterns: {joint} is the joint name.");
  command->add_option("--urdf", args->urdf, "URDF file of the robot")->required();
  command->add_option("--base", args->base, "base link of the chain")->capture_default_str();
  command->add_option("--tip", args->tip, "tip link of the chain")->capture_default_str();
  command->add_option("--data", args->data, "recorded trajectories: files or folders")->required();
  command->add_option("--out", args->out,
                      "folder for the trajectories with tau_rbd_<joint> appended (created)");
  command->add_option("--params", args->params,
                      "identified parameters (JSON, see docs/rbd.md) instead of the URDF's");
  command->add_option("--q", args->q_pattern, "joint position column pattern")
      ->capture_default_str();
  command->add_option("--qd", args->qd_pattern, "joint velocity column pattern")
      ->capture_default_str();
  command->add_option("--tau", args->tau_pattern, "measured torque column pattern")
      ->capture_default_str();
  command
      ->add_option("--filter-hz", args->filter_hz,
                   "low-pass the velocities (2nd-order Butterworth, zero phase) at this "
                   "cut-off before differentiating; 0 = no filter")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  command
      ->add_option("--kinematics-delay", args->kinematics_delay,
                   "how much later [s] the q, q̇ columns are recorded than the torques (dynid "
                   "identify's kinematics_delay): tau_rbd of a row is computed from the "
                   "kinematics this much later, interpolated between rows; 0 = none")
      ->capture_default_str();
  command
      ->add_option("--dt", args->dt,
                   "sampling period [s]; 0 = estimate from positions and velocities")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddOnBadRowOption(command, &args->on_bad_row,
                    "a malformed row (e.g. truncated) is an error or is skipped (listed on "
                    "stderr)")
      ->capture_default_str();
  command->add_flag("--report", args->report,
                    "print MAE, RMSE and r2 per joint, per file and overall (on stderr with "
                    "--json)");
  command->add_flag("--json", args->json,
                    "print one JSON object: outputs, mae, mae_mean, rmse, r2, r2_mean, r2_global, "
                    "per_file");
  command->callback([args] {
    if (args->out.empty() && !args->report && !args->json) {
      throw CLI::RequiredError("--out, --report or --json");
    }
    RunRbd(*args);
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(60, SetupRbdCommand);

}  // namespace dynid::cli
