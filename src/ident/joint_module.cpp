#include "dynid/ident/joint_module.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/ident/least_squares.h"

namespace dynid::ident {
namespace {

// Positions of the parameters in θ for given options; -1 when absent.
struct Layout {
  int I = 0, f_c = 1, f_s = -1, f_v = 2, v_s = -1, delta = -1, offset = -1, size = 3;
};

Layout MakeLayout(const JointModuleOptions& options) {
  Layout l;
  if (options.friction == FrictionKind::kStribeck) {
    l.f_s = 2;
    l.f_v = 3;
    l.v_s = 4;
    l.delta = 5;
    l.size = 6;
  }
  if (options.offset) l.offset = l.size++;
  return l;
}

// Model torque of one sample and, if `gradient` is not null, its gradient in θ.
double SampleTorque(const JointModuleOptions& options, const Layout& l, const double* theta,
                    double qd, double qdd, double* gradient) {
  const double s = Sign(qd, options.sign);
  double tau = theta[l.I] * qdd + theta[l.f_v] * qd;
  if (gradient != nullptr) {
    gradient[l.I] = qdd;
    gradient[l.f_v] = qd;
  }
  if (options.friction == FrictionKind::kCoulombViscous) {
    tau += theta[l.f_c] * s;
    if (gradient != nullptr) gradient[l.f_c] = s;
  } else {
    const double f_c = theta[l.f_c], f_s = theta[l.f_s], v_s = theta[l.v_s];
    const double delta = theta[l.delta];
    const double u = std::abs(qd) / v_s;
    const double w = u == 0.0 ? 0.0 : std::pow(u, delta);
    const double E = std::exp(-w);
    tau += (f_c + (f_s - f_c) * E) * s;
    if (gradient != nullptr) {
      gradient[l.f_c] = (1.0 - E) * s;
      gradient[l.f_s] = E * s;
      // w = (|q̇|/v_s)^δ: ∂w/∂v_s = −δw/v_s, ∂w/∂δ = w ln u; ∂E/∂(·) = −E ∂w/∂(·).
      gradient[l.v_s] = (f_s - f_c) * s * E * delta * w / v_s;
      gradient[l.delta] = u == 0.0 ? 0.0 : -(f_s - f_c) * s * E * w * std::log(u);
    }
  }
  if (l.offset >= 0) {
    tau += theta[l.offset];
    if (gradient != nullptr) gradient[l.offset] = 1.0;
  }
  return tau;
}

// r = τ̂(θ) − τ for one sample; one residual block per sample so robust losses act per sample.
class JointSampleCost : public ceres::CostFunction {
 public:
  JointSampleCost(const JointModuleOptions* options, const Layout* layout, double qd, double qdd,
                  double tau)
      : options_(options), layout_(layout), qd_(qd), qdd_(qdd), tau_(tau) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(layout->size);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    double* gradient = jacobians != nullptr ? jacobians[0] : nullptr;
    residuals[0] = SampleTorque(*options_, *layout_, parameters[0], qd_, qdd_, gradient) - tau_;
    return std::isfinite(residuals[0]);
  }

 private:
  const JointModuleOptions* options_;
  const Layout* layout_;
  double qd_, qdd_, tau_;
};

void CheckSamples(const JointModuleSamples& samples, const char* what) {
  const Eigen::Index n = samples.tau.size();
  if (samples.qd.size() != n || samples.qdd.size() != n) {
    throw Error(
        fmt::format("{} samples: qd, qdd and tau have {}, {} and {} entries (must be "
                    "equal)",
                    what, samples.qd.size(), samples.qdd.size(), n));
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(samples.qd(i)) || !std::isfinite(samples.qdd(i)) ||
        !std::isfinite(samples.tau(i))) {
      throw Error(fmt::format("{} samples: sample {} is not finite", what, i));
    }
  }
}

}  // namespace

const char* LossKindToString(LossKind kind) {
  switch (kind) {
    case LossKind::kNone:
      return "none";
    case LossKind::kHuber:
      return "huber";
    case LossKind::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

const char* ModelKindToString(ModelKind kind) {
  return kind == ModelKind::kChain ? "chain" : "single_joint";
}

bool StringToModelKind(const std::string& name, ModelKind* kind) {
  return FromName(name, kAllModelKinds, ModelKindToString, kind);
}

bool StringToLossKind(const std::string& name, LossKind* kind) {
  return FromName(name, kAllLossKinds, LossKindToString, kind);
}

bool JointModuleOptions::IsValid(std::string* error) const {
  if (!sign.IsValid(error)) return false;
  if (loss != LossKind::kNone && !(loss_scale > 0.0 && std::isfinite(loss_scale))) {
    *error = fmt::format("loss_scale must be positive, got {}", loss_scale);
    return false;
  }
  if (max_iterations < 1) {
    *error = fmt::format("max_iterations must be at least 1, got {}", max_iterations);
    return false;
  }
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    *error = "solver tolerances must be non-negative";
    return false;
  }
  if (friction == FrictionKind::kStribeck) {
    if (!(v_s_initial >= 0.0)) {
      *error =
          fmt::format("v_s_initial must be non-negative (0 = grid search), got {}", v_s_initial);
      return false;
    }
    if (!(delta_initial > 0.0)) {
      *error = fmt::format("delta_initial must be positive, got {}", delta_initial);
      return false;
    }
    if (v_s_initial == 0.0 && stribeck_grid < 2) {
      *error = fmt::format("stribeck_grid must be at least 2, got {}", stribeck_grid);
      return false;
    }
  }
  if (!(min_reciprocal_condition_number > 0.0)) {
    *error = "min_reciprocal_condition_number must be positive";
    return false;
  }
  return true;
}

std::vector<std::string> JointModuleParameterNames(const JointModuleOptions& options) {
  std::vector<std::string> names = {"I", "f_c"};
  if (options.friction == FrictionKind::kStribeck) names.emplace_back("f_s");
  names.emplace_back("f_v");
  if (options.friction == FrictionKind::kStribeck) {
    names.emplace_back("v_s");
    names.emplace_back("delta");
  }
  if (options.offset) names.emplace_back("offset");
  return names;
}

Eigen::VectorXd PredictJointModule(const JointModuleOptions& options, const Eigen::VectorXd& theta,
                                   const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
  const Layout l = MakeLayout(options);
  if (theta.size() != l.size) {
    throw Error(
        fmt::format("joint module: {} parameters given, the model has {}", theta.size(), l.size));
  }
  if (qd.size() != qdd.size()) {
    throw Error(fmt::format("joint module: qd has {} samples, qdd {}", qd.size(), qdd.size()));
  }
  Eigen::VectorXd tau(qd.size());
  for (Eigen::Index i = 0; i < qd.size(); ++i) {
    tau(i) = SampleTorque(options, l, theta.data(), qd(i), qdd(i), nullptr);
  }
  return tau;
}

Eigen::MatrixXd JointModuleJacobian(const JointModuleOptions& options, const Eigen::VectorXd& theta,
                                    const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd) {
  const Layout l = MakeLayout(options);
  if (theta.size() != l.size || qd.size() != qdd.size()) {
    throw Error(
        fmt::format("joint module: Jacobian needs {} parameters and equal qd/qdd lengths", l.size));
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J(qd.size(), l.size);
  for (Eigen::Index i = 0; i < qd.size(); ++i) {
    SampleTorque(options, l, theta.data(), qd(i), qdd(i), J.row(i).data());
  }
  return J;
}

Eigen::MatrixXd JointModuleRegressor(const JointModuleOptions& options, const Eigen::VectorXd& qd,
                                     const Eigen::VectorXd& qdd, double v_s, double delta) {
  const bool stribeck = options.friction == FrictionKind::kStribeck;
  const Eigen::Index p = (stribeck ? 4 : 3) + (options.offset ? 1 : 0);
  Eigen::MatrixXd X(qd.size(), p);
  for (Eigen::Index i = 0; i < qd.size(); ++i) {
    const double s = Sign(qd(i), options.sign);
    Eigen::Index c = 0;
    X(i, c++) = qdd(i);
    if (stribeck) {
      const double E = StribeckDecay(qd(i), v_s, delta);
      X(i, c++) = s * (1.0 - E);
      X(i, c++) = s * E;
    } else {
      X(i, c++) = s;
    }
    X(i, c++) = qd(i);
    if (options.offset) X(i, c++) = 1.0;
  }
  return X;
}

FitQuality EvaluateFit(const Eigen::VectorXd& tau, const Eigen::VectorXd& tau_hat) {
  FitQuality q;
  q.num_samples = tau.size();
  if (tau.size() == 0) return q;
  const double ss_res = (tau - tau_hat).squaredNorm();
  const double ss_tot = (tau.array() - tau.mean()).matrix().squaredNorm();
  q.rmse = std::sqrt(ss_res / static_cast<double>(tau.size()));
  q.r2 = ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : std::numeric_limits<double>::quiet_NaN();
  return q;
}

std::string JointModuleSummary::Report() const {
  std::string out = ceres_report + "\n";
  out += fmt::format("{:<8} {:>16} {:>14}\n", "param", "value", "std_error");
  for (size_t i = 0; i < names.size(); ++i) {
    out +=
        fmt::format("{:<8} {:>16.9g} {:>14.6g}\n", names[i], values(static_cast<Eigen::Index>(i)),
                    std_errors(static_cast<Eigen::Index>(i)));
  }
  out += fmt::format("identification: N = {}, RMSE = {:.6g}, R2 = {:.6f}, sigma = {:.6g}\n",
                     fit.num_samples, fit.rmse, fit.r2, std::sqrt(sigma2));
  if (has_validation) {
    out += fmt::format("validation:     N = {}, RMSE = {:.6g}, R2 = {:.6f}\n",
                       validation.num_samples, validation.rmse, validation.r2);
  }
  return out;
}

namespace {

// Stribeck start: the model is linear for fixed v_s, δ; the v_s of a log grid (or
// options.v_s_initial) with the least residual sum of squares, and its linear fit.
void StribeckGridStart(const JointModuleOptions& options, const Layout& layout,
                       const JointModuleSamples& samples, Eigen::VectorXd* theta) {
  const double qd_max = samples.qd.cwiseAbs().maxCoeff();
  if (!(qd_max > 0.0)) throw Error("joint module: velocity is zero everywhere");
  std::vector<double> grid;
  if (options.v_s_initial > 0.0) {
    grid.push_back(options.v_s_initial);
  } else {
    for (int k = 0; k < options.stribeck_grid; ++k) {
      grid.push_back(qd_max * std::pow(10.0, -3.0 + 3.0 * k / (options.stribeck_grid - 1)));
    }
  }
  double best_rss = std::numeric_limits<double>::infinity();
  for (double v_s : grid) {
    LinearFit ls;
    try {
      ls = FitLinear(
          JointModuleRegressor(options, samples.qd, samples.qdd, v_s, options.delta_initial),
          samples.tau);
    } catch (const Error&) {
      continue;  // a v_s at which the Stribeck columns are collinear
    }
    if (ls.rss < best_rss) {
      best_rss = ls.rss;
      (*theta)(layout.I) = ls.theta(0);
      (*theta)(layout.f_c) = ls.theta(1);
      (*theta)(layout.f_s) = ls.theta(2);
      (*theta)(layout.f_v) = ls.theta(3);
      if (layout.offset >= 0) (*theta)(layout.offset) = ls.theta(4);
      (*theta)(layout.v_s) = v_s;
      (*theta)(layout.delta) = options.delta_initial;
    }
  }
  if (!std::isfinite(best_rss)) {
    throw Error("joint module: the Stribeck regressor is rank deficient for every v_s tried");
  }
}

// The start of the nonlinear fit: the OLS solution with Coulomb–viscous friction (used as the
// start only with a robust loss); with Stribeck friction, the linear fit for fixed v_s, δ at the
// best v_s of a log grid.
void LinearStart(const JointModuleOptions& options, const Layout& layout,
                 const JointModuleSamples& samples, Eigen::VectorXd* theta,
                 JointModuleSummary* summary) {
  if (options.friction != FrictionKind::kCoulombViscous) {
    StribeckGridStart(options, layout, samples, theta);
    return;
  }
  const LinearFit ls =
      FitLinear(JointModuleRegressor(options, samples.qd, samples.qdd), samples.tau);
  summary->has_least_squares = true;
  summary->ls_values = ls.theta;
  summary->ls_std_errors = ls.std_error;
  // Without a robust loss Ceres starts from zero, so that its agreement with QR checks the
  // cost function; with one it starts from the OLS solution (as IRLS does).
  if (options.loss != LossKind::kNone) *theta = ls.theta;
}

// Minimises the residuals of every sample from *theta with Ceres (robust loss, Stribeck bounds);
// the problem stays for the covariance.
void SolveWithCeres(const JointModuleOptions& options, const Layout& layout,
                    const JointModuleSamples& samples, ceres::Problem* problem,
                    Eigen::VectorXd* theta, JointModuleSummary* summary) {
  const Eigen::Index n = samples.tau.size();
  ceres::LossFunction* loss = nullptr;
  if (options.loss == LossKind::kHuber) loss = new ceres::HuberLoss(options.loss_scale);
  if (options.loss == LossKind::kCauchy) loss = new ceres::CauchyLoss(options.loss_scale);
  // The problem owns the loss once; Ceres deletes shared loss functions only once.
  for (Eigen::Index i = 0; i < n; ++i) {
    problem->AddResidualBlock(
        new JointSampleCost(&options, &layout, samples.qd(i), samples.qdd(i), samples.tau(i)), loss,
        theta->data());
  }
  if (options.friction == FrictionKind::kStribeck) {
    problem->SetParameterLowerBound(theta->data(), layout.v_s, 1e-12);
    problem->SetParameterLowerBound(theta->data(), layout.delta, 0.1);
    problem->SetParameterUpperBound(theta->data(), layout.delta, 20.0);
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, problem, &ceres_summary);
  summary->termination = ceres::TerminationTypeToString(ceres_summary.termination_type);
  // Ceres's BriefReport counts iteration 0 (the initial evaluation) too; the report and the
  // JSON both give the iterations after it.
  summary->iterations = static_cast<int>(ceres_summary.iterations.size()) - 1;
  summary->ceres_report = fmt::format(
      "Ceres Solver Report: Iterations: {} (after the initial evaluation), Initial cost: {:e}, "
      "Final cost: {:e}, Termination: {}",
      summary->iterations, ceres_summary.initial_cost, ceres_summary.final_cost,
      summary->termination);
  summary->converged = ceres_summary.termination_type == ceres::CONVERGENCE;
  summary->initial_cost = ceres_summary.initial_cost;
  summary->final_cost = ceres_summary.final_cost;
  if (ceres_summary.termination_type == ceres::FAILURE ||
      ceres_summary.termination_type == ceres::USER_FAILURE) {
    throw Error("joint module: Ceres failed: " + ceres_summary.message);
  }
}

// The parameter covariance σ²(JᵀJ)⁻¹ at the solution, and the standard errors.
void SetCovariance(const JointModuleOptions& options, const Layout& layout, ceres::Problem* problem,
                   Eigen::VectorXd* theta, JointModuleSummary* summary) {
  ceres::Covariance::Options cov_options;
  cov_options.algorithm_type = ceres::DENSE_SVD;
  cov_options.min_reciprocal_condition_number = options.min_reciprocal_condition_number;
  ceres::Covariance covariance(cov_options);
  std::vector<std::pair<const double*, const double*>> blocks = {{theta->data(), theta->data()}};
  if (!covariance.Compute(blocks, problem)) {
    throw Error(
        "joint module: covariance is singular (parameters not identifiable from these "
        "data: is the excitation rich enough?)");
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cov(layout.size,
                                                                             layout.size);
  covariance.GetCovarianceBlock(theta->data(), theta->data(), cov.data());
  // Ceres returns (JᵀJ)⁻¹ for the cost ½Σr²; the parameter covariance is σ² times that.
  summary->covariance = summary->sigma2 * cov;
  summary->std_errors = summary->covariance.diagonal().cwiseSqrt();
}

}  // namespace

JointModuleSummary IdentifyJointModule(const JointModuleOptions& options,
                                       const JointModuleSamples& samples,
                                       const JointModuleSamples* validation) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("joint module options: " + error);
  CheckSamples(samples, "identification");
  if (validation != nullptr) CheckSamples(*validation, "validation");
  const Layout layout = MakeLayout(options);
  const Eigen::Index n = samples.tau.size();
  if (n <= layout.size) {
    throw Error(fmt::format("joint module: {} samples for {} parameters", n, layout.size));
  }

  JointModuleSummary summary;
  summary.names = JointModuleParameterNames(options);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(layout.size);
  LinearStart(options, layout, samples, &theta, &summary);
  ceres::Problem problem;
  SolveWithCeres(options, layout, samples, &problem, &theta, &summary);
  summary.values = theta;

  const Eigen::VectorXd tau_hat = PredictJointModule(options, theta, samples.qd, samples.qdd);
  summary.rss = (samples.tau - tau_hat).squaredNorm();
  summary.sigma2 = summary.rss / static_cast<double>(n - layout.size);
  summary.fit = EvaluateFit(samples.tau, tau_hat);
  SetCovariance(options, layout, &problem, &theta, &summary);

  if (validation != nullptr) {
    summary.has_validation = true;
    summary.validation = EvaluateFit(
        validation->tau, PredictJointModule(options, theta, validation->qd, validation->qdd));
  }
  return summary;
}

}  // namespace dynid::ident
