#include "dynid/observer/momentum_observer.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "dynid/core/error.h"

namespace dynid::observer {
namespace {

// Planar two-link arm in a vertical plane (Siciliano et al., Robotics, section 7.3.2): point
// masses at distances lc from the joints plus link inertias about their COM. C from the
// Christoffel symbols, so Ṁ = C + Cᵀ. Viscous + Coulomb friction per joint.
class TwoLinkModel final : public DynamicsModel {
 public:
  int dof() const override { return 2; }
  void MassMatrix(const Eigen::VectorXd& q, Eigen::MatrixXd* M) const override {
    const double c2 = std::cos(q(1));
    M->resize(2, 2);
    (*M) << a_ + 2 * b_ * c2, d_ + b_ * c2, d_ + b_ * c2, d_;
  }
  void Coriolis(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                Eigen::MatrixXd* C) const override {
    const double h = -b_ * std::sin(q(1));
    C->resize(2, 2);
    (*C) << h * qd(1), h * (qd(0) + qd(1)), -h * qd(0), 0.0;
  }
  void Gravity(const Eigen::VectorXd& q, Eigen::VectorXd* g) const override {
    const double c1 = std::cos(q(0)), c12 = std::cos(q(0) + q(1));
    g->resize(2);
    (*g) << (m1_ * lc1_ + m2_ * l1_) * kG * c1 + m2_ * lc2_ * kG * c12, m2_ * lc2_ * kG * c12;
  }
  void Friction(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& qd,
                Eigen::VectorXd* tau_f) const override {
    tau_f->resize(2);
    for (int j = 0; j < 2; ++j) {
      (*tau_f)(j) = f_c_ * (qd(j) > 0 ? 1.0 : (qd(j) < 0 ? -1.0 : 0.0)) + f_v_ * qd(j);
    }
  }

 private:
  static constexpr double kG = 9.81;
  double m1_ = 2.0, m2_ = 1.5, l1_ = 0.5, lc1_ = 0.25, lc2_ = 0.2, I1_ = 0.05, I2_ = 0.03;
  double a_ = I1_ + I2_ + m1_ * lc1_ * lc1_ + m2_ * (l1_ * l1_ + lc2_ * lc2_);
  double b_ = m2_ * l1_ * lc2_, d_ = I2_ + m2_ * lc2_ * lc2_;
  double f_c_ = 0.2, f_v_ = 0.1;
};

// algorithms.md section 5 test vector (scipy 1.10 / numpy reference in that file): I = .05,
// K_O = 50, T_s = 1e-3, τ_ext = 0.2 from k = 100, τ = 0.3 sin(2π k T_s), f_c = .1, f_v = .02,
// plant integrated with the same Euler step.
TEST(MomentumObserver, SingleJointStepResponseMatchesReference) {
  const double I = 0.05, Ts = 1e-3;
  SingleJointModel model(I, 0.1, 0.02);
  MomentumObserverOptions options;
  options.gain = Eigen::VectorXd::Constant(1, 50.0);
  options.dt = Ts;
  options.threshold = Eigen::VectorXd::Constant(1, 0.1);
  MomentumObserver observer(model, options);
  Eigen::VectorXd q(1), qd(1), tau(1), tau_f(1);
  q << 0.0;
  qd << 0.0;
  double r101 = 0, r120 = 0, r200 = 0;
  for (int k = 0; k <= 200; ++k) {
    tau << 0.3 * std::sin(2 * M_PI * k * Ts);
    const double r = observer.Update(q, qd, tau)(0);
    if (k == 101) r101 = r;
    if (k == 120) r120 = r;
    if (k == 200) r200 = r;
    const double tau_ext = k >= 100 ? 0.2 : 0.0;
    model.Friction(q, qd, &tau_f);
    const double qdd = (tau(0) + tau_ext - tau_f(0)) / I;
    q(0) += Ts * qd(0);
    qd(0) += Ts * qdd;
  }
  EXPECT_NEAR(r101, 0.010000000000000, 1e-12);
  EXPECT_NEAR(r120, 0.128302815518292, 1e-12);
  EXPECT_NEAR(r200, 0.198815894155933, 1e-12);
  // First |r| > 0.1: r_k = 0.2 (1 − 0.95^{k−100}) gives 0.0973 at k = 113 and 0.1025 at 114
  // (same numpy script).
  EXPECT_EQ(observer.contact_sample(), 114);
  EXPECT_EQ(observer.contact_joint(), 0);
}

TEST(TwoLinkModel, MassMatrixDerivativeEqualsCPlusCTranspose) {
  TwoLinkModel model;
  Eigen::VectorXd q(2), qd(2);
  q << 0.3, -0.7;
  qd << 0.9, -1.4;
  const double h = 1e-6;
  Eigen::MatrixXd Mp, Mm, C;
  model.MassMatrix(q + h * qd, &Mp);
  model.MassMatrix(q - h * qd, &Mm);
  model.Coriolis(q, qd, &C);
  EXPECT_LT(((Mp - Mm) / (2 * h) - C - C.transpose()).norm(), 1e-8);
}

// Plant in momentum form, ṗ = τ + τ_ext + Cᵀq̇ − g − τ_f, integrated by explicit Euler with the
// observer's step. Then the discrete residual obeys r_k = r_{k−1} + K_O T_s (τ_ext,k−1 − r_{k−1})
// exactly, whatever M, C, g: a wrong C (e.g. C q̇ instead of Cᵀ q̇) breaks it at 1e-3.
TEST(MomentumObserver, ChainResidualIsFirstOrderFilterOfExternalTorque) {
  TwoLinkModel model;
  const double Ts = 1e-3;
  MomentumObserverOptions options;
  options.gain = (Eigen::VectorXd(2) << 40.0, 60.0).finished();
  options.dt = Ts;
  options.threshold = Eigen::VectorXd::Constant(2, 0.5);
  MomentumObserver observer(model, options);
  Eigen::VectorXd q(2), qd(2), p(2), tau(2), tau_ext(2), r_expected = Eigen::VectorXd::Zero(2);
  q << 0.2, 0.5;
  qd << 0.0, 0.0;
  Eigen::MatrixXd M, C;
  Eigen::VectorXd g, tau_f;
  model.MassMatrix(q, &M);
  p = M * qd;
  double max_error = 0.0;
  for (int k = 0; k <= 1500; ++k) {
    tau << 5.0 * std::sin(3.0 * k * Ts) + 8.0, 2.0 * std::cos(5.0 * k * Ts);
    tau_ext << 0.0, (k >= 600 ? -1.0 : 0.0);
    const Eigen::VectorXd r = observer.Update(q, qd, tau);
    max_error = std::max(max_error, (r - r_expected).cwiseAbs().maxCoeff());
    r_expected += Ts * options.gain.cwiseProduct(tau_ext - r_expected);
    model.Coriolis(q, qd, &C);
    model.Gravity(q, &g);
    model.Friction(q, qd, &tau_f);
    p += Ts * (tau + tau_ext + C.transpose() * qd - g - tau_f);
    q += Ts * qd;
    model.MassMatrix(q, &M);
    qd = M.lu().solve(p);
  }
  EXPECT_LT(max_error, 1e-10);
  // |r_2| = 1 − 0.94^{k−600} first exceeds 0.5 at k − 600 = 12 (0.9412^11 = 0.506, ^12 = 0.476).
  EXPECT_EQ(observer.contact_sample(), 612);
  EXPECT_EQ(observer.contact_joint(), 1);
  EXPECT_NEAR(observer.residual()(1), -1.0, 1e-12 + std::pow(0.94, 900));
}

TEST(MomentumObserver, RunReportsContactTime) {
  SingleJointModel model(0.05, 0.0, 0.0);
  MomentumObserverOptions options;
  options.threshold = Eigen::VectorXd::Constant(1, 0.1);
  const int n = 300;
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(n, 1), qd = q, tau = q;
  // τ = 0 and an external 0.2 from k = 100: q̇_{k+1} = q̇_k + T_s · 0.2 / I.
  for (int k = 1; k < n; ++k) qd(k, 0) = qd(k - 1, 0) + 1e-3 * (k - 1 >= 100 ? 0.2 : 0.0) / 0.05;
  const ObserverRun run = RunMomentumObserver(model, options, q, qd, tau);
  EXPECT_TRUE(run.contact);
  EXPECT_EQ(run.contact_sample, 114);
  EXPECT_DOUBLE_EQ(run.contact_time, 0.114);
  EXPECT_EQ(run.r.rows(), n);
  options.threshold = Eigen::VectorXd::Constant(1, 0.5);  // above the 0.2 step: no contact
  EXPECT_FALSE(RunMomentumObserver(model, options, q, qd, tau).contact);
}

TEST(MomentumObserver, RejectsBadOptionsAndShapes) {
  TwoLinkModel model;
  MomentumObserverOptions options;
  options.gain = Eigen::VectorXd::Ones(3);
  try {
    MomentumObserver observer(model, options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "observer gain has 3 entries, the model has 2 joints");
  }
  options.gain = Eigen::VectorXd::Constant(1, 2000.0);
  try {
    MomentumObserver observer(model, options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "observer gain 0 is 2000: need 0 < K_O and K_O·dt < 1 (dt = 0.001)");
  }
  options.gain = Eigen::VectorXd::Constant(1, 50.0);
  options.threshold = Eigen::VectorXd::Constant(1, -1.0);
  std::string error;
  EXPECT_FALSE(options.IsValid(2, &error));
  EXPECT_EQ(error, "observer threshold 0 is -1 (must be positive)");
  options.threshold.resize(0);
  MomentumObserver observer(model, options);
  try {
    observer.Update(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(1), Eigen::VectorXd::Zero(2));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "observer: sample 0 has q, qd, tau of sizes 2, 1, 2; the model has 2 joints");
  }
}

}  // namespace
}  // namespace dynid::observer
