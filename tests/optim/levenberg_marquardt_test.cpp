// Before any Eigen include (see the header).
#include "optim/avx512_warnings_internal.h"

#include "dynid/optim/levenberg_marquardt.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dynid/core/error.h"

namespace dynid::optim {
namespace {

// A 1-S-1 MLP, tanh hidden layer, linear output, with residuals e = t − y and the analytic
// Jacobian of Hagan & Menhaj 1994: ∂e_q/∂w^m_ij = S̃^m_i a^{m−1}_j with S̃² = −Ḟ²(n²) = −1 (linear)
// and S̃¹ = Ḟ¹(n¹)(W²)ᵀS̃², Ḟ¹ = diag(1 − a¹²).
// Parameters w = [W1 (S), b1 (S), W2 (S), b2].
class TinyMlpResiduals : public ResidualFunction {
 public:
  TinyMlpResiduals(std::vector<double> x, std::vector<double> t, int hidden)
      : x_(std::move(x)), t_(std::move(t)), s_(hidden) {}
  int NumResiduals() const override { return static_cast<int>(x_.size()); }
  int NumParameters() const override { return 3 * s_ + 1; }
  bool Evaluate(const Eigen::VectorXd& w, Eigen::VectorXd* e, Eigen::MatrixXd* J) const override {
    const auto W1 = w.segment(0, s_);
    const auto b1 = w.segment(s_, s_);
    const auto W2 = w.segment(2 * s_, s_);
    const double b2 = w(3 * s_);
    for (int q = 0; q < NumResiduals(); ++q) {
      const Eigen::VectorXd a1 = (W1 * x_[q] + b1).array().tanh().matrix();
      const double y = W2.dot(a1) + b2;
      (*e)(q) = t_[q] - y;
      if (J != nullptr) {
        const double S2 = -1.0;
        const Eigen::VectorXd S1 = (1.0 - a1.array().square()).matrix().cwiseProduct(W2 * S2);
        J->block(q, 0, 1, s_) = (S1 * x_[q]).transpose();  // a⁰ = x
        J->block(q, s_, 1, s_) = S1.transpose();           // bias: a = 1
        J->block(q, 2 * s_, 1, s_) = (S2 * a1).transpose();
        (*J)(q, 3 * s_) = S2;
      }
    }
    return true;
  }

 private:
  std::vector<double> x_, t_;
  int s_;
};

TinyMlpResiduals HaganMenhajExample() {
  std::vector<double> x = {-1.0, -0.5, 0.0, 0.5, 1.0}, t;
  for (double xi : x) t.push_back(std::sin(2.0 * xi));
  return TinyMlpResiduals(x, t, 2);
}

Eigen::VectorXd HaganMenhajStart() {
  Eigen::VectorXd w(7);
  w << 0.5, -0.3, 0.1, 0.2, 0.4, -0.6, 0.05;  // W1, b1, W2, b2
  return w;
}

TEST(LevenbergMarquardtTest, MlpJacobianMatchesCentralDifferences) {
  const TinyMlpResiduals f = HaganMenhajExample();
  const Eigen::VectorXd w = HaganMenhajStart();
  Eigen::VectorXd e(5), ep(5), em(5);
  Eigen::MatrixXd J(5, 7);
  ASSERT_TRUE(f.Evaluate(w, &e, &J));
  for (int j = 0; j < 7; ++j) {
    const double h = 1e-6;
    Eigen::VectorXd wp = w, wm = w;
    wp(j) += h;
    wm(j) -= h;
    f.Evaluate(wp, &ep, nullptr);
    f.Evaluate(wm, &em, nullptr);
    EXPECT_LT(((ep - em) / (2 * h) - J.col(j)).norm(), 1e-8) << "column " << j;
  }
}

// Test vector of algorithms.md section 3 (computed with scipy 1.10 / numpy on Debian by the
// reference author: trainlm iteration on this 1-2-1 network).
TEST(LevenbergMarquardtTest, TrainlmOneTwoOneTestVector) {
  const TinyMlpResiduals f = HaganMenhajExample();
  Eigen::VectorXd w = HaganMenhajStart();
  LevenbergMarquardtOptions options;  // trainlm defaults
  options.epochs = 3;
  LevenbergMarquardtSummary summary;
  Solve(options, {&f, nullptr}, &w, &summary);

  ASSERT_EQ(summary.termination_type, TerminationType::kMaxEpochs) << summary.FullReport();
  ASSERT_EQ(summary.num_epochs, 3);
  ASSERT_EQ(summary.history.size(), 4u);
  const double mse[] = {2.984908471812090e-01, 2.029868946423319e-02, 3.450346065269789e-03,
                        1.614575334560843e-05};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(summary.history[k].performance, mse[k], 1e-10 * mse[k]) << "epoch " << k;
    EXPECT_EQ(summary.history[k].epoch, k);
    EXPECT_LE(summary.history[k].time_seconds, summary.wall_time_seconds);
    if (k > 0) {
      EXPECT_GE(summary.history[k].time_seconds, summary.history[k - 1].time_seconds);
    }
  }
  // μ after epochs 0..3: the start value, then 1e-3, 1e-3, 1e-4.
  const double mu[] = {1e-3, 1e-3, 1e-3, 1e-4};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(summary.history[k].mu, mu[k], 1e-15) << "epoch " << k;
  }
  // Epochs 1 and 2 failed their first trial (μ ×10, then ×0.1); epoch 3 succeeded at once.
  EXPECT_EQ(summary.history[1].num_trials, 2);
  EXPECT_EQ(summary.history[2].num_trials, 2);
  EXPECT_EQ(summary.history[3].num_trials, 1);
  EXPECT_EQ(summary.num_residual_evaluations, 5);
  EXPECT_EQ(summary.num_jacobian_evaluations, 4);
  EXPECT_NEAR(summary.initial_performance, mse[0], 1e-10 * mse[0]);
  EXPECT_NEAR(summary.final_performance, mse[3], 1e-10 * mse[3]);
  EXPECT_FALSE(summary.has_validation);
  EXPECT_TRUE(std::isnan(summary.best_validation_performance));

  // The gradient norm reported is ‖Jᵀe‖₂ at the recorded weights.
  Eigen::VectorXd e(5);
  Eigen::MatrixXd J(5, 7);
  f.Evaluate(w, &e, &J);
  EXPECT_NEAR(summary.final_gradient_norm, (J.transpose() * e).norm(), 1e-14);
  EXPECT_NE(summary.BriefReport().find("MAX_EPOCHS"), std::string::npos);
  EXPECT_NE(summary.FullReport().find("final MSE              1.614575334561e-05"),
            std::string::npos)
      << summary.FullReport();
}

TEST(LevenbergMarquardtTest, TrainlmConvergesToMinGradientOrGoal) {
  const TinyMlpResiduals f = HaganMenhajExample();
  Eigen::VectorXd w = HaganMenhajStart();
  LevenbergMarquardtSummary summary;
  Solve(LevenbergMarquardtOptions(), {&f, nullptr}, &w, &summary);
  // 7 weights, 5 samples: the net interpolates; MATLAB would stop on min_grad or mu_max.
  EXPECT_TRUE(summary.termination_type == TerminationType::kMinGradient ||
              summary.termination_type == TerminationType::kMaxMu ||
              summary.termination_type == TerminationType::kGoalMet)
      << summary.FullReport();
  EXPECT_LT(summary.final_performance, 1e-12);
  EXPECT_LT(summary.num_epochs, 1000);
}

// e(w) = w − c: with trainlm's μ rule every first trial is accepted (the error always falls), so
// the iterates are w_{k+1} = w_k + (c − w_k)/(1 + μ_k), μ_{k+1} = μ_k·mu_dec, all on the segment
// from w_0 to c. The validation residuals v(w) = w − p with p a tenth of the way along make the
// validation MSE fall until the iterate passes p, then rise every epoch: MATLAB stops after
// max_fail rises and returns the best-validation weights.
class ShiftResiduals : public ResidualFunction {
 public:
  explicit ShiftResiduals(Eigen::VectorXd c) : c_(std::move(c)) {}
  int NumResiduals() const override { return static_cast<int>(c_.size()); }
  int NumParameters() const override { return static_cast<int>(c_.size()); }
  bool Evaluate(const Eigen::VectorXd& w, Eigen::VectorXd* e, Eigen::MatrixXd* J) const override {
    *e = w - c_;
    if (J != nullptr) J->setIdentity();
    return true;
  }

 private:
  Eigen::VectorXd c_;
};

TEST(LevenbergMarquardtTest, ValidationStopReturnsBestWeights) {
  Eigen::VectorXd w0(2), c(2);
  w0 << 0.0, 0.0;
  c << 10.0, -20.0;
  const Eigen::VectorXd p = w0 + 0.1 * (c - w0);
  const ShiftResiduals train(c), val(p);
  LevenbergMarquardtOptions options;
  options.mu = 100.0;
  options.mu_dec = 0.8;

  // The expected path, computed independently of the solver.
  std::vector<Eigen::VectorXd> path = {w0};
  std::vector<double> val_mse = {(w0 - p).squaredNorm() / 2};
  double mu = options.mu;
  for (int k = 0; k < 60; ++k) {
    path.push_back(path.back() + (c - path.back()) / (1.0 + mu));
    val_mse.push_back((path.back() - p).squaredNorm() / 2);
    mu *= options.mu_dec;
  }
  int best = 0;
  for (int k = 1; k < 60; ++k) {
    if (val_mse[k] < val_mse[best]) best = k;
  }
  ASSERT_GE(best, 3);
  ASSERT_GT(val_mse[best + 1], val_mse[best]);

  Eigen::VectorXd w = w0;
  LevenbergMarquardtSummary summary;
  Solve(options, {&train, &val}, &w, &summary);
  ASSERT_EQ(summary.termination_type, TerminationType::kValidationStop) << summary.FullReport();
  EXPECT_EQ(summary.num_epochs, best + options.max_fail);
  EXPECT_EQ(summary.best_validation_epoch, best);
  EXPECT_TRUE(summary.has_validation);
  EXPECT_NEAR(summary.best_validation_performance, val_mse[best], 1e-12);
  EXPECT_LT((w - path[best]).norm(), 1e-12);
  EXPECT_NEAR(summary.final_performance, (path[best] - c).squaredNorm() / 2, 1e-10);
  for (int k = 1; k <= options.max_fail; ++k) {
    EXPECT_EQ(summary.history[best + k].validation_failures, k);
    EXPECT_NEAR(summary.history[best + k].validation_performance, val_mse[best + k], 1e-10);
  }
  EXPECT_EQ(summary.message, "validation MSE rose 6 epochs in a row");

  // Without returning the best weights, the last accepted ones come back.
  options.return_best_validation_weights = false;
  w = w0;
  Solve(options, {&train, &val}, &w, &summary);
  EXPECT_EQ(summary.termination_type, TerminationType::kValidationStop);
  EXPECT_LT((w - path[best + options.max_fail]).norm(), 1e-12);
}

// A residual that cannot be evaluated where w(0) > 1: the solver must reject such trial steps and
// raise μ instead of accepting NaNs.
class GuardedResiduals : public ResidualFunction {
 public:
  int NumResiduals() const override { return 1; }
  int NumParameters() const override { return 1; }
  bool Evaluate(const Eigen::VectorXd& w, Eigen::VectorXd* e, Eigen::MatrixXd* J) const override {
    if (w(0) > 1.0) return false;
    (*e)(0) = w(0) - 3.0;
    if (J != nullptr) (*J)(0, 0) = 1.0;
    return true;
  }
};

TEST(LevenbergMarquardtTest, FailedEvaluationsAreRejectedTrials) {
  GuardedResiduals f;
  Eigen::VectorXd w(1);
  w << 0.0;
  LevenbergMarquardtSummary summary;
  Solve(LevenbergMarquardtOptions(), {&f, nullptr}, &w, &summary);
  EXPECT_LE(w(0), 1.0);
  EXPECT_GT(w(0), 0.99);
  EXPECT_EQ(summary.termination_type, TerminationType::kMaxMu) << summary.FullReport();

  w << 2.0;
  Solve(LevenbergMarquardtOptions(), {&f, nullptr}, &w, &summary);
  EXPECT_EQ(summary.termination_type, TerminationType::kFailure);
  EXPECT_EQ(w(0), 2.0);
  EXPECT_FALSE(summary.IsSolutionUsable());
}

TEST(LevenbergMarquardtTest, ScaledModeStopsOnTolerances) {
  const TinyMlpResiduals f = HaganMenhajExample();
  Eigen::VectorXd w = HaganMenhajStart();
  LevenbergMarquardtOptions options = ScaledLevenbergMarquardtOptions();
  ASSERT_TRUE(options.IsValid(nullptr));
  EXPECT_EQ(options.damping, DampingType::kJacobianDiagonal);
  EXPECT_EQ(options.mu_update, MuUpdateType::kGainRatio);
  LevenbergMarquardtSummary summary;
  Solve(options, {&f, nullptr}, &w, &summary);
  EXPECT_TRUE(summary.termination_type == TerminationType::kFunctionTolerance ||
              summary.termination_type == TerminationType::kParameterTolerance)
      << summary.FullReport();
  EXPECT_LT(summary.final_performance, 1e-10);
}

TEST(LevenbergMarquardtTest, EnumStrings) {
  for (TerminationType t : {TerminationType::kGoalMet, TerminationType::kMaxEpochs,
                            TerminationType::kMinGradient, TerminationType::kMaxMu,
                            TerminationType::kValidationStop, TerminationType::kFunctionTolerance,
                            TerminationType::kParameterTolerance, TerminationType::kFailure}) {
    TerminationType back;
    ASSERT_TRUE(StringToTerminationType(TerminationTypeToString(t), &back));
    EXPECT_EQ(back, t);
  }
  TerminationType t;
  EXPECT_FALSE(StringToTerminationType("done", &t));
  DampingType d;
  EXPECT_TRUE(StringToDampingType("jacobian_diagonal", &d));
  EXPECT_EQ(d, DampingType::kJacobianDiagonal);
  EXPECT_FALSE(StringToDampingType("diag", &d));
  MuUpdateType u;
  EXPECT_TRUE(StringToMuUpdateType("gain_ratio", &u));
  EXPECT_EQ(u, MuUpdateType::kGainRatio);
  EXPECT_FALSE(StringToMuUpdateType("nielsen", &u));
}

TEST(LevenbergMarquardtTest, InvalidOptionsMessages) {
  struct Case {
    void (*set)(LevenbergMarquardtOptions*);
    const char* message;
  };
  const Case cases[] = {
      {[](LevenbergMarquardtOptions* o) { o->epochs = -1; }, "epochs must be >= 0, got -1"},
      {[](LevenbergMarquardtOptions* o) { o->goal = -1; }, "goal must be >= 0, got -1"},
      {[](LevenbergMarquardtOptions* o) { o->max_fail = 0; }, "max_fail must be >= 1, got 0"},
      {[](LevenbergMarquardtOptions* o) { o->min_grad = -1; }, "min_grad must be >= 0, got -1"},
      {[](LevenbergMarquardtOptions* o) { o->mu = 0; }, "mu must be > 0, got 0"},
      {[](LevenbergMarquardtOptions* o) { o->mu_dec = 1; }, "mu_dec must be in (0, 1), got 1"},
      {[](LevenbergMarquardtOptions* o) { o->mu_inc = 1; }, "mu_inc must be > 1, got 1"},
      {[](LevenbergMarquardtOptions* o) { o->mu_max = 0; }, "mu_max must be > 0, got 0"},
      {[](LevenbergMarquardtOptions* o) { o->mu_min = 1e11; },
       "mu_min must be in [0, mu_max), got 100000000000"},
      {[](LevenbergMarquardtOptions* o) { o->min_diagonal = 0; },
       "min_diagonal must be in (0, max_diagonal], got 0"},
      {[](LevenbergMarquardtOptions* o) { o->min_relative_decrease = -0.5; },
       "min_relative_decrease must be in [0, 1), got -0.5"},
      {[](LevenbergMarquardtOptions* o) { o->function_tolerance = 1; },
       "function_tolerance must be in [0, 1), got 1"},
      {[](LevenbergMarquardtOptions* o) { o->parameter_tolerance = -1; },
       "parameter_tolerance must be >= 0, got -1"},
  };
  const TinyMlpResiduals f = HaganMenhajExample();
  for (const Case& c : cases) {
    LevenbergMarquardtOptions options;
    c.set(&options);
    std::string error;
    EXPECT_FALSE(options.IsValid(&error));
    EXPECT_EQ(error, c.message);
    Eigen::VectorXd w = HaganMenhajStart();
    LevenbergMarquardtSummary summary;
    try {
      Solve(options, {&f, nullptr}, &w, &summary);
      ADD_FAILURE() << "expected an error for " << c.message;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), std::string("Levenberg-Marquardt options: ") + c.message);
    }
  }
  EXPECT_TRUE(LevenbergMarquardtOptions().IsValid(nullptr));
}

TEST(LevenbergMarquardtTest, BadProblemMessages) {
  const TinyMlpResiduals f = HaganMenhajExample();
  const ShiftResiduals three(Eigen::VectorXd::Zero(3));
  LevenbergMarquardtSummary summary;
  Eigen::VectorXd w = HaganMenhajStart();
  auto message = [&](const LeastSquaresProblem& problem, Eigen::VectorXd* x) {
    try {
      Solve(LevenbergMarquardtOptions(), problem, x, &summary);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({nullptr, nullptr}, &w),
            "Levenberg-Marquardt: the problem has no residual function");
  EXPECT_EQ(message({&f, nullptr}, nullptr),
            "Levenberg-Marquardt: null parameter vector or summary");
  Eigen::VectorXd short_w(3);
  EXPECT_EQ(message({&f, nullptr}, &short_w),
            "Levenberg-Marquardt: the parameter vector has size 3 but the problem has 7 "
            "parameters");
  EXPECT_EQ(message({&f, &three}, &w),
            "Levenberg-Marquardt: the validation function has 3 parameters but the training "
            "function has 7");
  const ShiftResiduals empty(Eigen::VectorXd(0));
  Eigen::VectorXd none(0);
  EXPECT_EQ(message({&empty, nullptr}, &none),
            "Levenberg-Marquardt: the residual function has 0 residuals and 0 parameters; both "
            "must be >= 1");
}

}  // namespace
}  // namespace dynid::optim
