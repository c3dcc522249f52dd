// Generalized-momentum observer for external joint torques (De Luca & Mattone 2005; Haddadin,
// De Luca & Albu-Schäffer 2017), discrete form of algorithms.md section 5:
//   p = M(q) q̇,
//   S_k = S_{k−1} + T_s (τ_{k−1} + C(q_{k−1}, q̇_{k−1})ᵀ q̇_{k−1} − g(q_{k−1}) − τ̂_f,k−1 + r_{k−1}),
//   r_k = K_O (p_k − p_0 − S_k),   S_0 = 0, r_0 = 0,
// so that r follows τ_ext through a first-order filter ṙ = K_O (τ_ext − r); K_O T_s < 1.
// Contact is flagged at the first sample where |r_j| exceeds the joint's threshold.
#ifndef DYNID_OBSERVER_MOMENTUM_OBSERVER_H_
#define DYNID_OBSERVER_MOMENTUM_OBSERVER_H_

#include <Eigen/Core>

#include <cstdint>
#include <string>

#include "dynid/observer/dynamics_model.h"

namespace dynid::observer {

struct MomentumObserverOptions {
  // Diagonal gain K_O [1/s]: one value per joint, or a single value for every joint.
  Eigen::VectorXd gain = Eigen::VectorXd::Constant(1, 50.0);
  double dt = 1e-3;  // sampling period T_s [s]
  // Contact threshold on |r| per joint (or one for all) [N·m]; empty disables detection.
  Eigen::VectorXd threshold;

  // Checks sizes against `dof`, positivity and K_O T_s < 1.
  bool IsValid(int dof, std::string* error) const;
};

// The observer's state lives here; the model is only read (it must outlive the observer).
class MomentumObserver {
 public:
  // Throws dynid::Error if the options are invalid for model.dof().
  MomentumObserver(const DynamicsModel& model, const MomentumObserverOptions& options);

  // Feeds sample k (q_k, q̇_k, τ_k: measured position, velocity and commanded/measured motor
  // torque). The first call after construction or Reset() sets p_0 and returns r_0 = 0.
  const Eigen::VectorXd& Update(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                const Eigen::VectorXd& tau);
  void Reset();

  const Eigen::VectorXd& residual() const { return r_; }
  // Number of samples fed since the last reset (the index of the last one is samples() − 1).
  std::int64_t samples() const { return k_; }
  // Contact detection: sample index and joint of the first threshold crossing, −1 if none yet.
  std::int64_t contact_sample() const { return contact_sample_; }
  int contact_joint() const { return contact_joint_; }

 private:
  const DynamicsModel& model_;
  Eigen::VectorXd gain_, threshold_;
  double dt_;
  std::int64_t k_ = 0;
  std::int64_t contact_sample_ = -1;
  int contact_joint_ = -1;
  Eigen::VectorXd p0_, S_, r_, q_prev_, qd_prev_, tau_prev_;
  // Scratch, preallocated so that Update does not allocate after the first call.
  Eigen::MatrixXd M_, C_;
  Eigen::VectorXd g_, tau_f_, p_;
};

struct ObserverRun {
  Eigen::MatrixXd r;                 // samples × dof residuals
  bool contact = false;              // a threshold was crossed
  std::int64_t contact_sample = -1;  // first sample with |r_j| > threshold_j
  double contact_time = 0.0;         // contact_sample · dt [s]
  int contact_joint = -1;
};

// Runs the observer over recorded samples (rows = samples, columns = joints). Throws
// dynid::Error for mismatched shapes.
ObserverRun RunMomentumObserver(const DynamicsModel& model, const MomentumObserverOptions& options,
                                const Eigen::MatrixXd& q, const Eigen::MatrixXd& qd,
                                const Eigen::MatrixXd& tau);

}  // namespace dynid::observer

#endif  // DYNID_OBSERVER_MOMENTUM_OBSERVER_H_
