// What the momentum observer needs to know of a robot: M(q), C(q, q̇), g(q) and a friction
// estimate τ̂_f(q, q̇), in the convention M q̈ + C q̇ + g + τ_f = τ + τ_ext with C built from
// Christoffel symbols (so Ṁ = C + Cᵀ, which the observer relies on). An rbd chain model, an
// analytic model in a test, or a single joint implement it. Implementations keep no per-call
// state (const methods; outputs are written into caller-owned storage).
#ifndef DYNID_OBSERVER_DYNAMICS_MODEL_H_
#define DYNID_OBSERVER_DYNAMICS_MODEL_H_

#include <Eigen/Core>

namespace dynid::observer {

class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  // Number of joints n.
  virtual int dof() const = 0;
  // \param[out] M the joint-space inertia matrix (n × n).
  virtual void MassMatrix(const Eigen::VectorXd& q, Eigen::MatrixXd* M) const = 0;
  // \param[out] C the Coriolis/centrifugal matrix (n × n), Christoffel form.
  virtual void Coriolis(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                        Eigen::MatrixXd* C) const = 0;
  // \param[out] g the gravity torque (n).
  virtual void Gravity(const Eigen::VectorXd& q, Eigen::VectorXd* g) const = 0;
  // \param[out] tau_f the friction torque estimate (n), opposing motion.
  virtual void Friction(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                        Eigen::VectorXd* tau_f) const = 0;
};

// A single joint on a vertical axis (algorithms.md section 5): M = I, C = g = 0,
// τ̂_f = f_c sgn(q̇) + f_v q̇ (sgn(0) = 0).
class SingleJointModel final : public DynamicsModel {
 public:
  SingleJointModel(double inertia, double f_c, double f_v)
      : inertia_(inertia), f_c_(f_c), f_v_(f_v) {}
  int dof() const override { return 1; }
  void MassMatrix(const Eigen::VectorXd& /*q*/, Eigen::MatrixXd* M) const override {
    M->setConstant(1, 1, inertia_);
  }
  void Coriolis(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& /*qd*/,
                Eigen::MatrixXd* C) const override {
    C->setZero(1, 1);
  }
  void Gravity(const Eigen::VectorXd& /*q*/, Eigen::VectorXd* g) const override { g->setZero(1); }
  void Friction(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& qd,
                Eigen::VectorXd* tau_f) const override {
    const double v = qd(0);
    tau_f->resize(1);
    (*tau_f)(0) = f_c_ * (v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0)) + f_v_ * v;
  }

 private:
  double inertia_, f_c_, f_v_;
};

// A single joint with the Stribeck friction of `dynid identify` (docs/identification.md):
// τ̂_f = [f_c + (f_s − f_c) exp(−|q̇/v_s|^δ)] s(q̇) + f_v q̇, with s = tanh(q̇/ε) for ε > 0
// (as the joint-module simulator) or sgn (ε = 0), plus a constant offset. f_s = f_c gives
// Coulomb–viscous friction.
class StribeckJointModel final : public DynamicsModel {
 public:
  struct Parameters {
    double inertia = 0.0;
    double f_c = 0.0;
    double f_v = 0.0;
    double f_s = 0.0;
    double v_s = 1.0;
    double delta = 2.0;
    double sign_epsilon = 0.0;
    double offset = 0.0;  // a constant bias of the motor signal (identify's `offset = true`)
  };
  explicit StribeckJointModel(const Parameters& p) : p_(p) {}
  int dof() const override { return 1; }
  void MassMatrix(const Eigen::VectorXd& /*q*/, Eigen::MatrixXd* M) const override {
    M->setConstant(1, 1, p_.inertia);
  }
  void Coriolis(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& /*qd*/,
                Eigen::MatrixXd* C) const override {
    C->setZero(1, 1);
  }
  void Gravity(const Eigen::VectorXd& /*q*/, Eigen::VectorXd* g) const override { g->setZero(1); }
  void Friction(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& qd,
                Eigen::VectorXd* tau_f) const override;
  const Parameters& parameters() const { return p_; }

 private:
  Parameters p_;
};

}  // namespace dynid::observer

#endif  // DYNID_OBSERVER_DYNAMICS_MODEL_H_
