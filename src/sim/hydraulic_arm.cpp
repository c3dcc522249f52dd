#include "dynid/sim/hydraulic_arm.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "dynid/core/error.h"
#include "dynid/ident/chain_identification.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/regressor.h"
#include "dynid/rbd/urdf.h"

namespace dynid::sim {
namespace {

const char kUrdf[] =
#include "hydraulic_arm_urdf.inc"
    ;

// Quintic minimum-jerk profile s(u), u ∈ [0, 1]: peak s' = 1.875, peak |s''| = 10/√3.
constexpr double kPeakVelocity = 1.875;
constexpr double kPeakAcceleration = 5.773502691896258;

// One joint's start-stop schedule: dwell at `from` until `move_start`, then move to `to` over
// `duration`, then draw the next dwell and target.
struct JointSchedule {
  double from = 0.0, to = 0.0, move_start = 0.0, duration = 1.0;
};

double Sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

}  // namespace

const char* HydraulicArmUrdf() { return kUrdf; }

rbd::Model LoadHydraulicArm(const HydraulicArmOptions& options) {
  if (options.urdf.empty()) {
    return rbd::ParseUrdfChain(kUrdf, options.base, options.tip, rbd::UrdfOptions(),
                               "hydraulic_arm.urdf (built in)");
  }
  return rbd::LoadUrdfChain(options.urdf, options.base, options.tip);
}

void HydraulicArmOptions::Bind(Keys* keys) {
  keys->Path("robot.urdf", &urdf,
             "URDF of the arm; \"\": the built-in copy of datasets/robots/hydraulic_arm.urdf");
  keys->String("robot.base", &base, "base link of the chain");
  keys->String("robot.tip", &tip, "tip link of the chain");
  keys->Doubles("actuators.coulomb", &coulomb, "f_c per joint [Nm]", 0.0);
  keys->Doubles("actuators.viscous", &viscous, "f_v per joint [Nm s/rad]", 0.0);
  keys->Doubles("sensors.torque_noise", &torque_noise, "σ of each torque sensor [Nm]", 0.0);
  keys->Double("sensors.position_noise", &position_noise,
               "σ added to the logged q [rad] (0: the commanded trajectory exactly)", 0.0);
  keys->Positive("trajectory.acceleration_limit", &acceleration_limit,
                 "|q̈| limit as a multiple of the joint's velocity limit [1/s]");
  keys->Positive("trajectory.max_step", &max_step, "largest |Δq| of one move [rad]");
  keys->Positive("trajectory.min_move_time", &min_move_time, "shortest move [s]");
  keys->Double("trajectory.dwell_min", &dwell_min, "shortest dwell between moves [s]", 0.0);
  keys->Double("trajectory.dwell_max", &dwell_max, "longest dwell between moves [s]", 0.0);
  keys->Int("recordings.series", &series, "number of series (recordings)", 1, 100000);
  keys->Int("recordings.min_samples", &min_samples, "shortest series [samples]", 2, 10000000);
  keys->Int("recordings.max_samples", &max_samples, "longest series [samples]", 2, 10000000);
  keys->Positive("recordings.rate", &rate, "sampling rate [Hz] (the study's 50 Hz)");
  keys->Seed("recordings.seed", &seed, "seed of the trajectories and the noise");
  output.Bind(keys);
}

bool HydraulicArmOptions::IsValid(std::string* error) const {
  if (min_samples > max_samples) {
    *error = fmt::format("recordings.min_samples ({}) exceeds recordings.max_samples ({})",
                         min_samples, max_samples);
    return false;
  }
  if (dwell_min > dwell_max) {
    *error = fmt::format("trajectory.dwell_min ({}) exceeds trajectory.dwell_max ({})", dwell_min,
                         dwell_max);
    return false;
  }
  return true;
}

namespace {

// The per-joint options' sizes and the limits every joint needs; returns the velocity limits.
Eigen::VectorXd CheckArm(const HydraulicArmOptions& options, const rbd::Model& model) {
  const int n = model.nq();
  const auto per_joint = [&](const std::vector<double>& v, const char* key) {
    if (static_cast<int>(v.size()) != n) {
      throw Error(fmt::format("key '{}' has {} entries, the arm has {} joints", key, v.size(), n));
    }
  };
  per_joint(options.coulomb, "actuators.coulomb");
  per_joint(options.viscous, "actuators.viscous");
  per_joint(options.torque_noise, "sensors.torque_noise");
  const std::vector<std::string> joints = model.JointNames();
  const Eigen::VectorXd lower = model.LowerLimits(), upper = model.UpperLimits();
  Eigen::VectorXd vmax(n);
  for (int j = 0; j < n; ++j) {
    vmax(j) = model.body(j).limits.velocity;
    if (!(vmax(j) > 0.0) || !std::isfinite(lower(j)) || !std::isfinite(upper(j))) {
      throw Error(fmt::format("{}: joint '{}' needs finite position limits and a velocity limit",
                              model.source(), joints[static_cast<size_t>(j)]));
    }
  }
  return vmax;
}

// The recordings of one run: quintic minimum-jerk moves between random dwells per joint, the
// torques by RNEA plus friction and noise. One random generator for the whole run.
class HydraulicSeries {
 public:
  HydraulicSeries(const HydraulicArmOptions& options, const rbd::Model& model, Eigen::VectorXd vmax)
      : options_(options),
        model_(model),
        n_(model.nq()),
        lower_(model.LowerLimits()),
        upper_(model.UpperLimits()),
        vmax_(std::move(vmax)),
        data_(model),
        rng_(options.seed),
        q_(n_),
        qd_(n_),
        qdd_(n_) {}

  // The next series: its length drawn first, then its schedule and samples.
  Eigen::MatrixXd Next(Eigen::Index columns) {
    const int rows =
        options_.min_samples +
        static_cast<int>(rng_.Uniform() * (options_.max_samples - options_.min_samples + 1));
    // Each joint starts at rest at a random position inside its limits (5% margin) and waits a
    // random part of the longest dwell before its first move.
    std::vector<JointSchedule> schedule(static_cast<size_t>(n_));
    for (int j = 0; j < n_; ++j) {
      JointSchedule& js = schedule[static_cast<size_t>(j)];
      const double margin = 0.05 * (upper_(j) - lower_(j));
      js.to = rng_.Uniform(lower_(j) + margin, upper_(j) - margin);
      NextMove(j, &js, 0.0);
      js.move_start = rng_.Uniform(0.0, options_.dwell_max);
    }
    const double dt = 1.0 / options_.rate;
    Eigen::MatrixXd log(rows, columns);
    for (int k = 0; k < rows; ++k) {
      const double t = k * dt;
      for (int j = 0; j < n_; ++j) {
        JointSchedule& js = schedule[static_cast<size_t>(j)];
        while (t >= js.move_start + js.duration) NextMove(j, &js, js.move_start + js.duration);
        const double delta = js.to - js.from;
        if (t <= js.move_start) {
          q_(j) = js.from;
          qd_(j) = 0.0;
          qdd_(j) = 0.0;
        } else {
          const double u = (t - js.move_start) / js.duration, T = js.duration;
          q_(j) = js.from + delta * u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
          qd_(j) = delta / T * u * u * (30.0 + u * (-60.0 + 30.0 * u));
          qdd_(j) = delta / (T * T) * u * (60.0 + u * (-180.0 + 120.0 * u));
        }
      }
      const Eigen::VectorXd& tau = rbd::Rnea(model_, data_, q_, qd_, qdd_);
      log(k, 0) = t;
      for (int j = 0; j < n_; ++j) {
        const auto i = static_cast<size_t>(j);
        log(k, 1 + j) = q_(j) + rng_.Normal(options_.position_noise);
        log(k, 1 + n_ + j) = qd_(j);
        log(k, 1 + 2 * n_ + j) = qdd_(j);
        log(k, 1 + 3 * n_ + j) = tau(j) + options_.coulomb[i] * Sgn(qd_(j)) +
                                 options_.viscous[i] * qd_(j) +
                                 rng_.Normal(options_.torque_noise[i]);
      }
    }
    return log;
  }

 private:
  // Joint j's next move from where it is to a random target, starting a random dwell after now.
  void NextMove(int j, JointSchedule* js, double now) {
    const double margin = 0.05 * (upper_(j) - lower_(j));
    js->from = js->to;
    js->to = std::clamp(js->from + rng_.Uniform(-options_.max_step, options_.max_step),
                        lower_(j) + margin, upper_(j) - margin);
    const double step = std::abs(js->to - js->from);
    const double amax = options_.acceleration_limit * vmax_(j);
    js->duration = std::max({options_.min_move_time, kPeakVelocity * step / vmax_(j),
                             std::sqrt(kPeakAcceleration * step / amax)});
    js->move_start = now + rng_.Uniform(options_.dwell_min, options_.dwell_max);
  }

  const HydraulicArmOptions& options_;
  const rbd::Model& model_;
  const int n_;
  const Eigen::VectorXd lower_, upper_, vmax_;
  rbd::Data data_;
  Random rng_;
  Eigen::VectorXd q_, qd_, qdd_;
};

// Truth: the URDF's inertial parameters, the friction, and the base parameters of the layout
// `dynid identify` uses for this arm (coulomb + viscous, no offset; ident::ChainModel with its
// default base-parameter options), with their meaning.
nlohmann::json HydraulicArmTruth(const HydraulicArmOptions& options, const rbd::Model& model,
                                 const std::vector<std::string>& joints) {
  const int n = model.nq();
  rbd::RegressorOptions ro;
  ro.coulomb = true;
  ro.viscous = true;
  const ident::ChainModel chain(model, rbd::RegressorLayout(model, ro));
  Eigen::VectorXd pi = rbd::DefaultParameters(model, chain.layout);
  for (int j = 0; j < n; ++j) {
    const auto i = static_cast<size_t>(j);
    pi(chain.layout.Find(joints[i] + ".fc")) = options.coulomb[i];
    pi(chain.layout.Find(joints[i] + ".fv")) = options.viscous[i];
  }
  nlohmann::json full = nlohmann::json::object();
  for (int c = 0; c < chain.layout.num_parameters(); ++c) {
    full[chain.layout.names()[static_cast<size_t>(c)]] = pi(c);
  }
  const Eigen::VectorXd base = chain.base.K * pi;
  nlohmann::json base_json = nlohmann::json::object();
  const std::vector<std::string> base_names = chain.BaseNames();
  for (int b = 0; b < chain.num_base(); ++b) {
    base_json[base_names[static_cast<size_t>(b)]] = {
        {"value", base(b)}, {"description", chain.base.names[static_cast<size_t>(b)]}};
  }
  return {{"robot", "hydraulic_arm"},
          {"model", "tau = RNEA(q, qd, qdd) + fc sgn(qd) + fv qd + N(0, sigma^2) per joint"},
          {"urdf",
           options.urdf.empty() ? "built in (datasets/robots/hydraulic_arm.urdf)" : options.urdf},
          {"base", options.base},
          {"tip", options.tip},
          {"joints", joints},
          {"parameters", full},
          {"base_parameters", base_json},
          {"base_layout",
           "inertial + coulomb + viscous per joint, no offset (dynid identify [model] "
           "kind = \"chain\", coulomb = true, viscous = true, offset = false)"},
          {"torque_noise", options.torque_noise},
          {"position_noise", options.position_noise},
          {"trajectory",
           {{"profile", "quintic minimum-jerk moves between dwells, per joint"},
            {"acceleration_limit", options.acceleration_limit},
            {"max_step", options.max_step},
            {"min_move_time", options.min_move_time},
            {"dwell_min", options.dwell_min},
            {"dwell_max", options.dwell_max}}},
          {"series", options.series},
          {"rate", options.rate},
          {"seed", options.seed}};
}

}  // namespace

HydraulicArmResult SimulateHydraulicArm(const HydraulicArmOptions& options,
                                        const ProgressCallback& progress) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const rbd::Model model = LoadHydraulicArm(options);
  HydraulicSeries series(options, model, CheckArm(options, model));
  const std::vector<std::string> joints = model.JointNames();
  std::vector<std::string> columns = {"t"};
  for (const char* prefix : {"q_", "qd_", "qdd_", "tau_"}) {
    for (const std::string& j : joints) columns.push_back(prefix + j);
  }
  const double dt = 1.0 / options.rate;
  HydraulicArmResult result;
  for (int s = 0; s < options.series; ++s) {
    const Eigen::MatrixXd log = series.Next(static_cast<Eigen::Index>(columns.size()));
    const auto rows = static_cast<int>(log.rows());
    result.dataset.trajectories.push_back(
        MakeTrajectory(fmt::format("series_{:03d}", s), dt, columns, log));
    result.simulated_seconds += (rows - 1) * dt;
    if (progress && (s % 10 == 9 || s + 1 == options.series)) {
      progress(static_cast<double>(s + 1) / options.series, fmt::format("series {}", s + 1));
    }
  }
  result.truth = HydraulicArmTruth(options, model, joints);
  return result;
}

}  // namespace dynid::sim
