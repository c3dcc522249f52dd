// Simulated joint module on a test bench (the joint-module study): motor and harmonic reducer
// driving a link through a torque sensor into a magnetic-powder brake, under a position
// controller with a current loop, following a 3rd-order Fourier excitation at 1 kHz.
//
// Plant (output side, rigid reducer; I = J_m N² + J_l):
//   I q̈ = K_t i − τ_f(q̇, τ_b) + τ_b
//   τ_f = [f_c' + (f_s' − f_c') e^{−|q̇/v_s|^δ}] tanh(q̇/ε) + f_v q̇,
//         f_c' = f_c + μ |τ_b|, f_s' = f_s + μ |τ_b|  (load-dependent Coulomb, μ = 0 by default)
//   di/dt = (sat(i_cmd) − i)/T_i                       (current loop)
//   τ_b = −C_b(t) tanh(q̇/ε_b),  dC_b/dt = (k_b V − C_b)/T_b   (brake at control voltage V)
// Controller (1 kHz, on the measured signals): K_t i_cmd = Î q̈_d + f̂_v q̇_d + f̂_c tanh(q̇_d/ε)
//   + K_p (q_d − q_m) + K_d (q̇_d − q̇_m).
// Sensors: q quantised by the encoder; q̇, q̈ the drive's estimates (true + white noise); the
// current and the torque sensor with white noise. Logged at the control rate:
//   t, q_joint, qd_joint, qdd_joint, current, brake_torque, brake_voltage.
// The friction is ident::Sign with SignMode::kTanh, so `dynid identify` with friction =
// "stribeck", sign = "tanh", sign_epsilon = ε fits the model class the data come from.
#ifndef DYNID_SIM_JOINT_MODULE_H_
#define DYNID_SIM_JOINT_MODULE_H_

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "dynid/data/trajectory.h"
#include "dynid/ident/fourier_trajectory.h"
#include "dynid/sim/common.h"

namespace dynid::sim {

struct JointModulePlant {
  double motor_inertia = 2.0e-5;        // J_m [kg m²], motor side
  double gear_ratio = 100.0;            // N of the harmonic reducer
  double link_inertia = 0.05;           // J_l [kg m²]: link, flange, sensor and brake rotor
  double torque_constant = 5.0;         // K_t [Nm/A], output side (motor constant × N)
  double coulomb = 1.5;                 // f_c [Nm]
  double static_friction = 2.0;         // f_s [Nm] (= f_c: no Stribeck effect)
  double stribeck_velocity = 0.05;      // v_s [rad/s]
  double stribeck_exponent = 2.0;       // δ
  double viscous = 3.0;                 // f_v [Nm s/rad]
  double load_friction = 0.0;           // μ: Coulomb and static friction rise by μ |τ_b|
  double sign_epsilon = 1e-2;           // ε [rad/s] of tanh(q̇/ε)
  double current_time_constant = 5e-4;  // T_i [s]
  double max_current = 10.0;            // [A]
  double brake_torque_per_volt = 1.0;   // k_b [Nm/V]
  double brake_time_constant = 0.05;    // T_b [s]
  double brake_slip_velocity = 0.01;    // ε_b [rad/s]

  double Inertia() const { return motor_inertia * gear_ratio * gear_ratio + link_inertia; }
};

struct JointModuleSensors {
  double encoder_counts = 1.0e6;     // per output revolution (2500 lines × 4 × N = 100)
  double velocity_noise = 2e-4;      // σ [rad/s], the drive's filtered estimate
  double acceleration_noise = 1e-2;  // σ [rad/s²]
  double current_noise = 5e-3;       // σ [A]
  double torque_noise = 1e-2;        // σ [Nm] of the torque sensor
};

struct JointModuleController {
  double kp = 400.0;        // [Nm/rad]
  double kd = 40.0;         // [Nm s/rad]
  bool feedforward = true;  // Î q̈_d + friction feedforward with the nominal (true) parameters
};

// One Fourier excitation (ident::FourierTrajectory, 1 joint) or a `dynid excite` CSV
// (t, q_*, qd_*, qdd_*), repeated periodically.
struct JointModuleExcitation {
  double period = 10.0;
  std::vector<double> a, b;  // harmonics 1..N
  double q_start = 0.0;
  std::string file;  // a `dynid excite` output; replaces period/a/b/q_start when set
};

struct JointModuleOptions {
  JointModulePlant plant;
  JointModuleSensors sensors;
  JointModuleController controller;
  JointModuleExcitation identification;  // max |q̇| = π/3 by default
  JointModuleExcitation validation;      // max |q̇| = π/6 by default
  bool write_validation = true;
  std::vector<double> brake_voltages = {1, 2, 3, 4, 5, 6};  // one recording each
  double duration = 30.0;                                   // [s] per recording
  double rate = 1000.0;                                     // control and log rate [Hz]
  int substeps = 2;  // RK4 steps of (q, q̇) per control period
  std::uint64_t seed = 1;
  OutputOptions output;

  JointModuleOptions();
  // Binds every key (for reading a configuration and for --help).
  void Bind(Keys* keys);
  bool IsValid(std::string* error) const;
};

struct JointModuleResult {
  data::Dataset dataset;  // identification, [validation], brake_<V>V ...
  // null, by json's value_t constructor: json's noexcept default constructor calls that
  // (possibly throwing) one, so bugprone-exception-escape would fault this struct's implicit
  // noexcept default constructor; this one is not noexcept.
  nlohmann::json truth = nlohmann::json(nlohmann::json::value_t::null);
  double simulated_seconds = 0.0;
};

// Simulates every recording. `progress` may be empty.
JointModuleResult SimulateJointModule(const JointModuleOptions& options,
                                      const ProgressCallback& progress = {});

// The desired motion (q, q̇, q̈ at time t) of an excitation; periodic in its period.
class ExcitationSignal {
 public:
  explicit ExcitationSignal(const JointModuleExcitation& excitation);
  void Evaluate(double t, double* q, double* qd, double* qdd) const;
  double period() const { return period_; }

 private:
  ident::FourierTrajectory fourier_;
  bool from_file_ = false;
  double period_ = 0.0;
  Eigen::VectorXd t_, q_, qd_, qdd_;
};

}  // namespace dynid::sim

#endif  // DYNID_SIM_JOINT_MODULE_H_
