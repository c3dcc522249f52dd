// Simulated heavy-duty hydraulic 7-DoF manipulator (the LSTM study): start-stop step
// trajectories in joint space (each joint dwells, then moves to a random new target along a
// quintic minimum-jerk profile within its velocity and acceleration limits), sampled at 50 Hz;
// torques by Newton–Euler (rbd::Rnea) on dynid's own URDF (datasets/robots/hydraulic_arm.urdf)
// plus actuator friction f_c sgn(q̇) + f_v q̇ and white torque-sensor noise:
//   τ_j = RNEA(q, q̇, q̈)_j + f_c,j sgn(q̇_j) + f_v,j q̇_j + n_j,  n_j ~ N(0, σ_j²).
// By default the study's scale: 500 series of 300..393 samples (≈ 173,000 samples).
// Columns: t, q_<joint>, qd_<joint>, qdd_<joint>, tau_<joint> (joints j1..j7).
#ifndef DYNID_SIM_HYDRAULIC_ARM_H_
#define DYNID_SIM_HYDRAULIC_ARM_H_

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "dynid/data/trajectory.h"
#include "dynid/rbd/model.h"
#include "dynid/sim/common.h"

namespace dynid::sim {

struct HydraulicArmOptions {
  std::string urdf;  // empty: the built-in copy of datasets/robots/hydraulic_arm.urdf
  std::string base = "base_link";
  std::string tip = "tool_tip";
  std::vector<double> coulomb = {400, 600, 400, 150, 100, 60, 40};   // f_c [Nm] per joint
  std::vector<double> viscous = {800, 1200, 800, 200, 150, 80, 50};  // f_v [Nm s/rad]
  std::vector<double> torque_noise = {20, 40, 20, 5, 3, 2, 1};       // σ [Nm]
  double position_noise = 0.0;      // σ [rad] added to the logged q (0: the exact trajectory)
  double acceleration_limit = 1.0;  // |q̈| ≤ this × the joint's velocity limit per second
  double max_step = 0.6;            // |Δq| of one move ≤ this [rad] (and within the limits)
  double min_move_time = 0.5;       // [s]
  double dwell_min = 0.3, dwell_max = 1.5;  // [s]
  int series = 500;
  int min_samples = 300, max_samples = 393;  // per series (uniform)
  double rate = 50.0;                        // [Hz]
  std::uint64_t seed = 1;
  OutputOptions output;

  void Bind(Keys* keys);
  bool IsValid(std::string* error) const;
};

struct HydraulicArmResult {
  data::Dataset dataset;  // series_000 … (one trajectory per series)
  // URDF inertials, friction, noise, base parameters.
  // null, by json's value_t constructor: json's noexcept default constructor calls that
  // (possibly throwing) one, so bugprone-exception-escape would fault this struct's implicit
  // noexcept default constructor; this one is not noexcept.
  nlohmann::json truth = nlohmann::json(nlohmann::json::value_t::null);
  double simulated_seconds = 0.0;
};

// The URDF text built into dynid (identical to datasets/robots/hydraulic_arm.urdf).
const char* HydraulicArmUrdf();
// The arm's model from options.urdf (or the built-in copy).
rbd::Model LoadHydraulicArm(const HydraulicArmOptions& options);

HydraulicArmResult SimulateHydraulicArm(const HydraulicArmOptions& options,
                                        const ProgressCallback& progress = {});

}  // namespace dynid::sim

#endif  // DYNID_SIM_HYDRAULIC_ARM_H_
