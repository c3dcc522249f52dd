#include "dynid/sim/joint_module.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/ident/friction.h"

namespace dynid::sim {
namespace {

// Fourier coefficients (T_f = 10 s, 3 harmonics, rest at both ends) chosen for this simulator:
// the study's Table II is an image in the available text. They were scaled so that the largest
// velocity over a period is π/3 rad/s (identification) and π/6 rad/s (validation), the study's
// two limits; a_1 = −a_2 − a_3 and b_1 = −2 b_2 − 3 b_3 make q̇ = q̈ = 0 at both ends.
const std::vector<double> kIdentA = {0.2147, 0.3006, -0.5153};
const std::vector<double> kIdentB = {0.0859, 0.3436, -0.2577};
const std::vector<double> kValidA = {0.0439, -0.1097, 0.0658};
const std::vector<double> kValidB = {-0.3182, 0.0439, 0.0768};

ident::SignOptions TanhSign(double epsilon) {
  ident::SignOptions s;
  s.mode = ident::SignMode::kTanh;
  s.epsilon = epsilon;
  return s;
}

// Friction torque of the plant (opposes q̇), with the Coulomb level raised by the brake load.
double FrictionTorque(const JointModulePlant& p, double qd, double load) {
  const double fc = p.coulomb + p.load_friction * std::abs(load);
  const double fs = p.static_friction + p.load_friction * std::abs(load);
  // ident::StribeckDecay, with δ = 2 as a product (pow(u, 2) is u·u exactly, and slower).
  const double u = std::abs(qd) / p.stribeck_velocity;
  const double decay = p.stribeck_exponent == 2.0
                           ? std::exp(-u * u)
                           : ident::StribeckDecay(qd, p.stribeck_velocity, p.stribeck_exponent);
  return (fc + (fs - fc) * decay) * ident::Sign(qd, TanhSign(p.sign_epsilon)) + p.viscous * qd;
}

// A first-order lag with a constant input over one control period, solved exactly: the current
// loop and the powder brake (so only q, q̇ need the integrator). `decay[m]` = exp(−m (h/2)/τ),
// the same in every period, so the RK4 stages need no exponential.
struct Lag {
  double start, target;
  const std::vector<double>* decay;
  double At(int m) const { return target + (start - target) * (*decay)[static_cast<size_t>(m)]; }
};

std::vector<double> Decays(double tau, double half_step, int count) {
  std::vector<double> d(static_cast<size_t>(count));
  for (int m = 0; m < count; ++m) d[static_cast<size_t>(m)] = std::exp(-m * half_step / tau);
  return d;
}

double BrakeTorque(const JointModulePlant& p, double qd, double capacity) {
  return capacity == 0.0 ? 0.0 : -capacity * std::tanh(qd / p.brake_slip_velocity);
}

double Acceleration(const JointModulePlant& p, double qd, double current, double capacity) {
  const double tau_b = BrakeTorque(p, qd, capacity);
  return (p.torque_constant * current - FrictionTorque(p, qd, tau_b) + tau_b) / p.Inertia();
}

// One classical Runge–Kutta step of (q, q̇) over substep j of the control period.
void Rk4Step(const JointModulePlant& p, const Lag& current, const Lag& brake, int j, double h,
             double* q, double* qd) {
  const double i0 = current.At(2 * j), ih = current.At(2 * j + 1), i1 = current.At(2 * j + 2);
  const double c0 = brake.At(2 * j), ch = brake.At(2 * j + 1), c1 = brake.At(2 * j + 2);
  const double v1 = *qd, a1 = Acceleration(p, v1, i0, c0);
  const double v2 = *qd + h / 2 * a1, a2 = Acceleration(p, v2, ih, ch);
  const double v3 = *qd + h / 2 * a2, a3 = Acceleration(p, v3, ih, ch);
  const double v4 = *qd + h * a3, a4 = Acceleration(p, v4, i1, c1);
  *q += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
  *qd += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
}

void BindExcitation(Keys* keys, const std::string& section, JointModuleExcitation* e) {
  keys->Positive(section + ".period", &e->period, "Fourier period T_f [s]");
  keys->Doubles(section + ".a", &e->a,
                "cosine coefficients a_l of q̇ [rad/s], l = 1..N (Σ a_l = 0 for rest at both ends)");
  keys->Doubles(section + ".b", &e->b,
                "sine coefficients b_l of q̇ [rad/s] (Σ l b_l = 0 for rest at both ends)");
  keys->Double(section + ".q_start", &e->q_start, "position at t = 0 [rad]");
  keys->Path(section + ".file", &e->file,
             "a `dynid excite` CSV (t, q_*, qd_*, qdd_*) instead of the coefficients, repeated");
}

nlohmann::json ExcitationJson(const JointModuleExcitation& e) {
  if (!e.file.empty()) return {{"file", e.file}};
  return {{"period", e.period}, {"a", e.a}, {"b", e.b}, {"q_start", e.q_start}};
}

}  // namespace

ExcitationSignal::ExcitationSignal(const JointModuleExcitation& e) {
  if (e.file.empty()) {
    const auto n = static_cast<Eigen::Index>(e.a.size());
    fourier_ =
        ident::FourierTrajectory(e.period, Eigen::Map<const Eigen::MatrixXd>(e.a.data(), 1, n),
                                 Eigen::Map<const Eigen::MatrixXd>(e.b.data(), 1, n),
                                 Eigen::VectorXd::Constant(1, e.q_start));
    period_ = e.period;
    return;
  }
  from_file_ = true;
  const std::vector<data::Trajectory> read = data::ReadFile(e.file, data::ReadOptions(), nullptr);
  if (read.size() != 1) throw Error(e.file + ": expected one trajectory");
  const data::Trajectory& tr = read.front();
  auto first = [&](const std::string& prefix) -> Eigen::VectorXd {
    for (const std::string& c : tr.columns) {
      if (c.rfind(prefix, 0) == 0) return tr.Column(c);
    }
    throw Error(
        fmt::format("{}: no column named {}* (a `dynid excite` output has t, q_<joint>, "
                    "qd_<joint>, qdd_<joint>)",
                    e.file, prefix));
  };
  t_ = tr.Column("t");
  q_ = first("q_");
  qd_ = first("qd_");
  qdd_ = first("qdd_");
  if (t_.size() < 2) throw Error(e.file + ": needs at least 2 rows");
  for (Eigen::Index k = 1; k < t_.size(); ++k) {
    if (!(t_(k) > t_(k - 1)))
      throw Error(fmt::format("{}: t does not increase at row {}", e.file, k + 1));
  }
  t_.array() -= t_(0);
  period_ = t_(t_.size() - 1);
}

void ExcitationSignal::Evaluate(double t, double* q, double* qd, double* qdd) const {
  if (!from_file_) {
    // The series of fourier_trajectory.h written out (no allocation per call), within one period
    // to keep the arguments small.
    const double tp = std::fmod(t, period_), w = fourier_.omega();
    double x = fourier_.q0()(0), v = 0.0, a = 0.0;
    for (int l = 1; l <= fourier_.harmonics(); ++l) {
      const double al = fourier_.a()(0, l - 1), bl = fourier_.b()(0, l - 1), wl = w * l;
      const double sn = std::sin(wl * tp), cs = std::cos(wl * tp);
      x += al / wl * sn - bl / wl * cs;
      v += al * cs + bl * sn;
      a += wl * (-al * sn + bl * cs);
    }
    *q = x;
    *qd = v;
    *qdd = a;
    return;
  }
  // Cubic Hermite interpolation of q (with q̇) and of q̇ (with q̈); q̈ linear.
  const double tp = std::fmod(t, period_);
  const Eigen::Index n = t_.size();
  Eigen::Index k = std::upper_bound(t_.data(), t_.data() + n, tp) - t_.data() - 1;
  k = std::clamp<Eigen::Index>(k, 0, n - 2);
  const double h = t_(k + 1) - t_(k), s = (tp - t_(k)) / h;
  const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
  const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
  *q = h00 * q_(k) + h10 * h * qd_(k) + h01 * q_(k + 1) + h11 * h * qd_(k + 1);
  *qd = h00 * qd_(k) + h10 * h * qdd_(k) + h01 * qd_(k + 1) + h11 * h * qdd_(k + 1);
  *qdd = (1 - s) * qdd_(k) + s * qdd_(k + 1);
}

JointModuleOptions::JointModuleOptions() {
  identification.a = kIdentA;
  identification.b = kIdentB;
  validation.a = kValidA;
  validation.b = kValidB;
}

void JointModuleOptions::Bind(Keys* keys) {
  JointModulePlant& p = plant;
  keys->Positive("plant.motor_inertia", &p.motor_inertia, "J_m [kg m²], motor side");
  keys->Positive("plant.gear_ratio", &p.gear_ratio, "N of the harmonic reducer");
  keys->Double("plant.link_inertia", &p.link_inertia,
               "J_l [kg m²]: link, flange, torque sensor and brake rotor", 0.0);
  keys->Positive("plant.torque_constant", &p.torque_constant, "K_t [Nm/A], output side");
  keys->Double("plant.coulomb", &p.coulomb, "f_c [Nm]", 0.0);
  keys->Double("plant.static_friction", &p.static_friction,
               "f_s [Nm], Stribeck peak (= coulomb: none)", 0.0);
  keys->Positive("plant.stribeck_velocity", &p.stribeck_velocity, "v_s [rad/s]");
  keys->Positive("plant.stribeck_exponent", &p.stribeck_exponent, "δ");
  keys->Double("plant.viscous", &p.viscous, "f_v [Nm s/rad]", 0.0);
  keys->Double("plant.load_friction", &p.load_friction,
               "μ: f_c and f_s rise by μ |brake torque| (load-dependent friction)", 0.0, 1.0);
  keys->Positive("plant.sign_epsilon", &p.sign_epsilon, "ε [rad/s]: sgn(q̇) = tanh(q̇/ε)");
  keys->Positive("plant.current_time_constant", &p.current_time_constant,
                 "T_i [s] of the first-order current loop");
  keys->Positive("plant.max_current", &p.max_current, "current limit [A]");
  keys->Double("brake.torque_per_volt", &p.brake_torque_per_volt,
               "k_b [Nm/V]: brake torque capacity per control volt", 0.0);
  keys->Positive("brake.time_constant", &p.brake_time_constant, "T_b [s] of the powder brake");
  keys->Positive("brake.slip_velocity", &p.brake_slip_velocity,
                 "ε_b [rad/s]: brake torque −C_b tanh(q̇/ε_b)");
  keys->Doubles("brake.voltages", &brake_voltages,
                "control voltages [V], one recording brake_<V>V along the identification "
                "excitation each (the study's 1..6 V); [] for none",
                0.0, 24.0);
  keys->Positive("sensors.encoder_counts", &sensors.encoder_counts,
                 "encoder counts per output revolution (q quantisation 2π/counts)");
  keys->Double("sensors.velocity_noise", &sensors.velocity_noise, "σ of q̇ [rad/s]", 0.0);
  keys->Double("sensors.acceleration_noise", &sensors.acceleration_noise, "σ of q̈ [rad/s²]", 0.0);
  keys->Double("sensors.current_noise", &sensors.current_noise, "σ of the current [A]", 0.0);
  keys->Double("sensors.torque_noise", &sensors.torque_noise, "σ of the torque sensor [Nm]", 0.0);
  keys->Double("controller.kp", &controller.kp, "K_p [Nm/rad]", 0.0);
  keys->Double("controller.kd", &controller.kd, "K_d [Nm s/rad]", 0.0);
  keys->Bool("controller.feedforward", &controller.feedforward,
             "inertia and friction feedforward with the nominal parameters");
  BindExcitation(keys, "identification", &identification);
  BindExcitation(keys, "validation", &validation);
  keys->Bool("recordings.validation", &write_validation,
             "write the validation recording (brake off)");
  keys->Positive("recordings.duration", &duration, "length of each recording [s]");
  keys->Positive("recordings.rate", &rate, "control and log rate [Hz]");
  keys->Int("recordings.substeps", &substeps, "RK4 steps of (q, q̇) per control period", 1, 1000);
  keys->Seed("recordings.seed", &seed, "seed of every noise source");
  output.Bind(keys);
}

bool JointModuleOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  for (const JointModuleExcitation* e : {&identification, &validation}) {
    if (e->file.empty() && (e->a.empty() || e->a.size() != e->b.size())) {
      return fail(fmt::format("an excitation needs as many a as b coefficients (got {} and {})",
                              e->a.size(), e->b.size()));
    }
  }
  if (plant.Inertia() <= 0.0) return fail("the total inertia must be positive");
  if (plant.static_friction < 0.0 || plant.coulomb < 0.0) return fail("friction must be >= 0");
  // RK4 stability of the fastest pole of (q, q̇): the friction and brake slopes at q̇ = 0 (the
  // current loop and the brake lag are solved exactly).
  const double h = 1.0 / (rate * substeps);
  double top_voltage = 0.0;
  for (double v : brake_voltages) top_voltage = std::max(top_voltage, v);
  const double brake = plant.brake_torque_per_volt * top_voltage;
  const double friction_slope =
      (plant.static_friction + plant.load_friction * brake) / plant.sign_epsilon + plant.viscous;
  const double fastest =
      std::max(friction_slope, brake / plant.brake_slip_velocity) / plant.Inertia();
  if (h * fastest > 2.5) {
    return fail(
        fmt::format("the integration step 1/(rate·substeps) = {:g} s is too long for the "
                    "fastest time constant {:g} s; raise recordings.substeps",
                    h, 1.0 / fastest));
  }
  return true;
}

namespace {

struct JointModuleRecording {
  std::string name;
  const JointModuleExcitation* excitation;
  double voltage;
};

// What every recording of a run shares: the sign function, the steps and the lags' decays.
struct JointModuleStepping {
  ident::SignOptions sign;
  double dt = 0.0, h = 0.0, resolution = 0.0;
  Eigen::Index steps = 0;
  std::vector<double> current_decay, brake_decay;
};

const std::vector<std::string>& JointModuleColumns() {
  static const std::vector<std::string> columns = {
      "t", "q_joint", "qd_joint", "qdd_joint", "current", "brake_torque", "brake_voltage"};
  return columns;
}

// One recording: the measurements at each control step, then the control for the period and
// the RK4 substeps of (q, q̇) with the exactly solved current and brake lags. Reports progress
// as recording r of `count`.
Eigen::MatrixXd SimulateJointModuleRecording(const JointModuleOptions& options,
                                             const JointModuleStepping& stepping,
                                             const JointModuleRecording& rec, Random rng, size_t r,
                                             size_t count, const ProgressCallback& progress) {
  const JointModulePlant& p = options.plant;
  const JointModuleSensors& s = options.sensors;
  const ident::SignOptions& sign = stepping.sign;
  const double dt = stepping.dt, h = stepping.h, resolution = stepping.resolution;
  const Eigen::Index steps = stepping.steps;
  const std::vector<double>& current_decay = stepping.current_decay;
  const std::vector<double>& brake_decay = stepping.brake_decay;
  const ExcitationSignal desired(*rec.excitation);
  Eigen::MatrixXd log(steps, static_cast<Eigen::Index>(JointModuleColumns().size()));
  double q0, qd0, qdd0;
  desired.Evaluate(0.0, &q0, &qd0, &qdd0);
  double q = q0, qd = qd0, current = 0.0, capacity = 0.0;
  for (Eigen::Index k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    // Measurements at t.
    const double qdd = Acceleration(p, qd, current, capacity);
    const double q_m = Quantize(q, resolution);
    const double qd_m = qd + rng.Normal(s.velocity_noise);
    const double qdd_m = qdd + rng.Normal(s.acceleration_noise);
    const double i_m = current + rng.Normal(s.current_noise);
    const double tau_b_m = BrakeTorque(p, qd, capacity) + rng.Normal(s.torque_noise);
    log.row(k) << t, q_m, qd_m, qdd_m, i_m, tau_b_m, rec.voltage;
    // Control for [t, t + dt).
    double qd_d, qdd_d, q_d;
    desired.Evaluate(t, &q_d, &qd_d, &qdd_d);
    double tau_cmd = options.controller.kp * (q_d - q_m) + options.controller.kd * (qd_d - qd_m);
    if (options.controller.feedforward) {
      tau_cmd += p.Inertia() * qdd_d + p.viscous * qd_d + p.coulomb * ident::Sign(qd_d, sign);
    }
    const double i_cmd = std::clamp(tau_cmd / p.torque_constant, -p.max_current, p.max_current);
    const Lag current_lag{current, i_cmd, &current_decay};
    const Lag brake_lag{capacity, p.brake_torque_per_volt * rec.voltage, &brake_decay};
    for (int j = 0; j < options.substeps; ++j) Rk4Step(p, current_lag, brake_lag, j, h, &q, &qd);
    current = current_lag.At(2 * options.substeps);
    capacity = brake_lag.At(2 * options.substeps);
    if (progress && (k % 5000 == 0 || k + 1 == steps)) {
      progress((static_cast<double>(r) + static_cast<double>(k + 1) / static_cast<double>(steps)) /
                   static_cast<double>(count),
               rec.name);
    }
  }
  return log;
}

nlohmann::json JointModuleTruth(const JointModuleOptions& options,
                                const std::vector<JointModuleRecording>& recordings,
                                double resolution) {
  const JointModulePlant& p = options.plant;
  const JointModuleSensors& s = options.sensors;
  const double kt = p.torque_constant;
  const double I = p.Inertia();
  nlohmann::json recs = nlohmann::json::array();
  for (const JointModuleRecording& rec : recordings) {
    recs.push_back({{"name", rec.name},
                    {"excitation",
                     rec.excitation == &options.identification ? "identification" : "validation"},
                    {"brake_voltage", rec.voltage}});
  }
  return {{"robot", "joint_module"},
          {"model",
           "I q̈ = K_t i − [f_c + (f_s − f_c) exp(−|q̇/v_s|^δ)] tanh(q̇/ε) − f_v q̇ + τ_b, "
           "I = J_m N² + J_l (docs/simulate.md)"},
          {"plant",
           {{"motor_inertia", p.motor_inertia},
            {"gear_ratio", p.gear_ratio},
            {"link_inertia", p.link_inertia},
            {"inertia", I},
            {"torque_constant", kt},
            {"coulomb", p.coulomb},
            {"static_friction", p.static_friction},
            {"stribeck_velocity", p.stribeck_velocity},
            {"stribeck_exponent", p.stribeck_exponent},
            {"viscous", p.viscous},
            {"load_friction", p.load_friction},
            {"sign_epsilon", p.sign_epsilon},
            {"current_time_constant", p.current_time_constant},
            {"max_current", p.max_current},
            {"brake_torque_per_volt", p.brake_torque_per_volt},
            {"brake_time_constant", p.brake_time_constant},
            {"brake_slip_velocity", p.brake_slip_velocity}}},
          // The parameters `dynid identify` estimates (single_joint, stribeck, tau = "current"):
          // every torque divided by K_t, so they are in current units; brake off.
          {"identify_current_units",
           {{"I", I / kt},
            {"f_c", p.coulomb / kt},
            {"f_s", p.static_friction / kt},
            {"f_v", p.viscous / kt},
            {"v_s", p.stribeck_velocity},
            {"delta", p.stribeck_exponent},
            {"offset", 0.0}}},
          {"sensors",
           {{"encoder_counts", s.encoder_counts},
            {"position_resolution", resolution},
            {"velocity_noise", s.velocity_noise},
            {"acceleration_noise", s.acceleration_noise},
            {"current_noise", s.current_noise},
            {"torque_noise", s.torque_noise}}},
          {"controller",
           {{"kp", options.controller.kp},
            {"kd", options.controller.kd},
            {"feedforward", options.controller.feedforward}}},
          {"identification_excitation", ExcitationJson(options.identification)},
          {"validation_excitation", ExcitationJson(options.validation)},
          {"recordings", recs},
          {"rate", options.rate},
          {"duration", options.duration},
          {"substeps", options.substeps},
          {"seed", options.seed}};
}

}  // namespace

JointModuleResult SimulateJointModule(const JointModuleOptions& options,
                                      const ProgressCallback& progress) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const JointModulePlant& p = options.plant;
  JointModuleStepping stepping;
  stepping.sign = TanhSign(p.sign_epsilon);
  stepping.dt = 1.0 / options.rate;
  stepping.h = stepping.dt / options.substeps;
  stepping.steps = static_cast<Eigen::Index>(std::floor(options.duration * options.rate)) + 1;
  stepping.resolution = 2.0 * std::numbers::pi / options.sensors.encoder_counts;
  stepping.current_decay =
      Decays(p.current_time_constant, stepping.h / 2, 2 * options.substeps + 1);
  stepping.brake_decay = Decays(p.brake_time_constant, stepping.h / 2, 2 * options.substeps + 1);

  std::vector<JointModuleRecording> recordings = {{"identification", &options.identification, 0.0}};
  if (options.write_validation) recordings.push_back({"validation", &options.validation, 0.0});
  for (double v : options.brake_voltages) {
    recordings.push_back({fmt::format("brake_{:g}V", v), &options.identification, v});
  }

  Random seeds(options.seed);
  JointModuleResult result;
  for (size_t r = 0; r < recordings.size(); ++r) {
    const JointModuleRecording& rec = recordings[r];
    const Eigen::MatrixXd log = SimulateJointModuleRecording(
        options, stepping, rec, Random(seeds.Fork()), r, recordings.size(), progress);
    result.dataset.trajectories.push_back(
        MakeTrajectory(rec.name, stepping.dt, JointModuleColumns(), log));
    result.simulated_seconds += static_cast<double>(stepping.steps - 1) * stepping.dt;
  }
  result.truth = JointModuleTruth(options, recordings, stepping.resolution);
  return result;
}

}  // namespace dynid::sim
