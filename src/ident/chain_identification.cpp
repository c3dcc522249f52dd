// Compiled once the rbd module is in the tree (it is developed in parallel; this file was
// tested against its branch): without rbd's headers the translation unit is empty.
#if __has_include("dynid/rbd/base_parameters.h")
#include "dynid/ident/chain_identification.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "dynid/core/error.h"
#include "dynid/ident/least_squares.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"

namespace dynid::ident {
namespace {

// τ̂_k − τ_k for one sample: nq residuals, linear in π_b with the precomputed rows of W_b.
class ChainSampleCost : public ceres::CostFunction {
 public:
  ChainSampleCost(const Eigen::MatrixXd* W, const Eigen::VectorXd* y, Eigen::Index first, int rows)
      : W_(W), y_(y), first_(first) {
    set_num_residuals(rows);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(W->cols()));
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Index r = W_->cols(), n = num_residuals();
    const auto block = W_->middleRows(first_, n);
    Eigen::Map<Eigen::VectorXd>(residuals, n) =
        block * Eigen::Map<const Eigen::VectorXd>(parameters[0], r) - y_->segment(first_, n);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          jacobians[0], n, r) = block;
    }
    return true;
  }

 private:
  const Eigen::MatrixXd* W_;
  const Eigen::VectorXd* y_;
  Eigen::Index first_;
};

Eigen::VectorXd StackTorques(const Eigen::MatrixXd& tau) {
  // Sample-major, as StackBaseRegressor.
  Eigen::MatrixXd t = tau.transpose();
  return Eigen::Map<const Eigen::VectorXd>(t.data(), t.size());
}

void CheckSamples(const ChainModel& model, const ChainSamples& s, const char* what) {
  const int n = model.nq();
  if (s.q.cols() != n || s.qd.cols() != n || s.qdd.cols() != n || s.tau.cols() != n ||
      s.qd.rows() != s.q.rows() || s.qdd.rows() != s.q.rows() || s.tau.rows() != s.q.rows()) {
    throw Error(
        fmt::format("{} samples: q, qd, qdd, tau must be samples × {} (got {}×{}, {}×{}, "
                    "{}×{}, {}×{})",
                    what, n, s.q.rows(), s.q.cols(), s.qd.rows(), s.qd.cols(), s.qdd.rows(),
                    s.qdd.cols(), s.tau.rows(), s.tau.cols()));
  }
}

FitQuality Quality(const Eigen::VectorXd& y, const Eigen::VectorXd& y_hat) {
  return EvaluateFit(y, y_hat);
}

}  // namespace

ChainModel::ChainModel(rbd::Model m, rbd::RegressorLayout l,
                       const rbd::BaseParameterOptions& base_options)
    : model(std::move(m)),
      layout(std::move(l)),
      base(rbd::ComputeBaseParameters(model, layout, base_options)) {}

std::vector<std::string> ChainModel::BaseNames() const {
  std::vector<std::string> names;
  for (int k = 0; k < base.rank; ++k) names.push_back(fmt::format("base_{}", k));
  return names;
}

Eigen::MatrixXd StackBaseRegressor(const ChainModel& model, const Eigen::MatrixXd& q,
                                   const Eigen::MatrixXd& qd, const Eigen::MatrixXd& qdd) {
  const int n = model.nq();
  const Eigen::Index N = q.rows();
  rbd::Data data(model.model);
  Eigen::MatrixXd Y(n, model.layout.num_parameters()), Yb(n, model.base.rank);
  Eigen::MatrixXd W(N * n, model.base.rank);
  Eigen::VectorXd qk(n), qdk(n), qddk(n);
  for (Eigen::Index k = 0; k < N; ++k) {
    qk = q.row(k).transpose();
    qdk = qd.row(k).transpose();
    qddk = qdd.row(k).transpose();
    rbd::Regressor(model.model, data, model.layout, qk, qdk, qddk, Y);
    model.base.SelectColumns(Y, Yb);
    W.middleRows(k * n, n) = Yb;
  }
  return W;
}

RegressorFunction BaseRegressorFunction(const ChainModel& model) {
  // The callback owns its workspace; the excitation optimiser calls it from one thread.
  auto data = std::make_shared<rbd::Data>(model.model);
  auto Y = std::make_shared<Eigen::MatrixXd>(model.nq(), model.layout.num_parameters());
  return [&model, data, Y](const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                           const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows) {
    rbd::Regressor(model.model, *data, model.layout, q, qd, qdd, *Y);
    rows->resize(model.nq(), model.base.rank);
    model.base.SelectColumns(*Y, *rows);
  };
}

const char* ChainSolverToString(ChainSolver solver) {
  switch (solver) {
    case ChainSolver::kOrdinary:
      return "ols";
    case ChainSolver::kWeighted:
      return "wls";
    case ChainSolver::kCeres:
      return "ceres";
  }
  return "unknown";
}

bool StringToChainSolver(const std::string& name, ChainSolver* solver) {
  if (name == "ols") {
    *solver = ChainSolver::kOrdinary;
  } else if (name == "wls") {
    *solver = ChainSolver::kWeighted;
  } else if (name == "ceres") {
    *solver = ChainSolver::kCeres;
  } else {
    return false;
  }
  return true;
}

bool ChainIdentificationOptions::IsValid(std::string* error) const {
  if (loss != LossKind::kNone && !(loss_scale > 0.0)) {
    *error = fmt::format("loss_scale must be positive, got {}", loss_scale);
    return false;
  }
  if (max_iterations < 1) {
    *error = fmt::format("max_iterations must be at least 1, got {}", max_iterations);
    return false;
  }
  if (sparse_from_rows < 1) {
    *error = fmt::format("sparse_from_rows must be at least 1, got {}", sparse_from_rows);
    return false;
  }
  return true;
}

ChainIdentificationSummary IdentifyChain(const ChainModel& model,
                                         const ChainIdentificationOptions& options,
                                         const ChainSamples& samples,
                                         const ChainSamples* validation) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("chain identification options: " + error);
  CheckSamples(model, samples, "identification");
  if (validation != nullptr) CheckSamples(model, *validation, "validation");
  const int n = model.nq();
  const Eigen::Index N = samples.q.rows();
  const Eigen::MatrixXd W = StackBaseRegressor(model, samples.q, samples.qd, samples.qdd);
  const Eigen::VectorXd y = StackTorques(samples.tau);

  ChainIdentificationSummary s;
  s.names = model.BaseNames();
  s.descriptions = model.base.names;

  // First pass: OLS, and the per-joint residual variances that weight the second.
  const LinearFit ols = FitLinear(W, y);
  s.joint_sigma.resize(n);
  for (int j = 0; j < n; ++j) {
    double rss = 0.0;
    for (Eigen::Index k = 0; k < N; ++k) rss += ols.residual(k * n + j) * ols.residual(k * n + j);
    s.joint_sigma(j) = std::sqrt(rss / static_cast<double>(N));
  }

  if (options.solver == ChainSolver::kOrdinary) {
    s.values = ols.theta;
    s.covariance = ols.covariance;
    s.solver_report =
        fmt::format("ols: {} rows, {} base parameters (rank {})", W.rows(), W.cols(), ols.rank);
  } else if (options.solver == ChainSolver::kWeighted) {
    Eigen::VectorXd w(W.rows());
    const double floor = 1e-12 * std::max(1.0, s.joint_sigma.maxCoeff());
    for (Eigen::Index k = 0; k < N; ++k) {
      for (int j = 0; j < n; ++j) {
        const double sj = std::max(s.joint_sigma(j), floor);
        w(k * n + j) = 1.0 / (sj * sj);
      }
    }
    const LinearFit wls = FitLinear(W, y, &w);
    s.values = wls.theta;
    s.covariance = wls.covariance;
    s.solver_report = fmt::format("wls: {} rows, {} base parameters, weights 1/sigma_j^2 from OLS",
                                  W.rows(), W.cols());
  } else {
    Eigen::VectorXd theta = Eigen::VectorXd::Zero(W.cols());
    ceres::Problem problem;
    ceres::LossFunction* loss = nullptr;
    if (options.loss == LossKind::kHuber) loss = new ceres::HuberLoss(options.loss_scale);
    if (options.loss == LossKind::kCauchy) loss = new ceres::CauchyLoss(options.loss_scale);
    for (Eigen::Index k = 0; k < N; ++k) {
      problem.AddResidualBlock(new ChainSampleCost(&W, &y, k * n, n), loss, theta.data());
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type =
        W.rows() >= options.sparse_from_rows ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.function_tolerance = 1e-15;
    solver_options.gradient_tolerance = 1e-16;
    solver_options.parameter_tolerance = 1e-15;
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (summary.termination_type == ceres::FAILURE) {
      throw Error("chain identification: Ceres failed: " + summary.message);
    }
    s.solver_report = summary.BriefReport();
    s.values = theta;
    const Eigen::VectorXd r = y - W * theta;
    const double sigma2 = r.squaredNorm() / static_cast<double>(W.rows() - W.cols());
    ceres::Covariance::Options cov_options;
    // SPARSE_QR (SuiteSparse), not DENSE_SVD: Debian links Ceres statically and its Eigen SVD
    // instantiations, built for SSE2, clash with ours built with -march=native (the same
    // template symbols with different blocking/stack rules corrupted the heap in BDCSVD).
    cov_options.algorithm_type = ceres::SPARSE_QR;
    ceres::Covariance covariance(cov_options);
    std::vector<std::pair<const double*, const double*>> blocks = {{theta.data(), theta.data()}};
    if (!covariance.Compute(blocks, &problem)) {
      throw Error("chain identification: covariance is singular (base parameters not excited)");
    }
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cov(W.cols(), W.cols());
    covariance.GetCovarianceBlock(theta.data(), theta.data(), cov.data());
    s.covariance = sigma2 * cov;
  }
  s.std_errors = s.covariance.diagonal().cwiseSqrt();
  const Eigen::VectorXd y_hat = W * s.values;
  s.fit = Quality(y, y_hat);
  s.joint_rmse.resize(n);
  for (int j = 0; j < n; ++j) {
    double sse = 0.0;
    for (Eigen::Index k = 0; k < N; ++k) {
      const double e = y(k * n + j) - y_hat(k * n + j);
      sse += e * e;
    }
    s.joint_rmse(j) = std::sqrt(sse / static_cast<double>(N));
  }
  if (validation != nullptr) {
    s.has_validation = true;
    const Eigen::MatrixXd Wv =
        StackBaseRegressor(model, validation->q, validation->qd, validation->qdd);
    s.validation = Quality(StackTorques(validation->tau), Wv * s.values);
  }
  s.full_parameters = model.base.FullFromBase(s.values);
  return s;
}

std::string ChainIdentificationSummary::Report() const {
  std::string out = solver_report + "\n";
  out += fmt::format("{:<9} {:>16} {:>14}  {}\n", "param", "value", "std_error", "combination");
  for (size_t k = 0; k < names.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    out += fmt::format("{:<9} {:>16.9g} {:>14.6g}  {}\n", names[k], values(i), std_errors(i),
                       descriptions[k]);
  }
  out += fmt::format("identification: N = {}, RMSE = {:.6g}, R2 = {:.6f}\n", fit.num_samples,
                     fit.rmse, fit.r2);
  if (has_validation) {
    out += fmt::format("validation:     N = {}, RMSE = {:.6g}, R2 = {:.6f}\n",
                       validation.num_samples, validation.rmse, validation.r2);
  }
  return out;
}

nlohmann::json ChainIdentificationSummary::ToJson() const {
  nlohmann::json parameters = nlohmann::json::object();
  for (size_t k = 0; k < names.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    parameters[names[k]] = {
        {"value", values(i)}, {"std_error", std_errors(i)}, {"description", descriptions[k]}};
  }
  nlohmann::json out = {{"parameters", parameters},
                        {"rmse", fit.rmse},
                        {"r2", fit.r2},
                        {"num_samples", fit.num_samples},
                        {"joint_rmse", std::vector<double>(joint_rmse.data(),
                                                           joint_rmse.data() + joint_rmse.size())}};
  if (has_validation) {
    out["validation"] = {
        {"rmse", validation.rmse}, {"r2", validation.r2}, {"num_samples", validation.num_samples}};
  }
  return out;
}

bool IsPhysicallyConsistent(const Eigen::Matrix<double, 10, 1>& pi, std::string* why) {
  const double m = pi(0);
  if (!(m > 0.0)) {
    if (why != nullptr) *why = fmt::format("mass {} is not positive", m);
    return false;
  }
  const Eigen::Vector3d c = pi.segment<3>(1) / m;
  Eigen::Matrix3d I_O;
  I_O << pi(4), pi(5), pi(7), pi(5), pi(6), pi(8), pi(7), pi(8), pi(9);
  Eigen::Matrix3d S;
  S << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
  const Eigen::Matrix3d I_c = I_O - m * S.transpose() * S;
  const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I_c).eigenvalues();
  if (!(eig.minCoeff() > 0.0)) {
    if (why != nullptr) {
      *why = fmt::format("inertia about the COM is not positive definite (smallest eigenvalue {})",
                         eig.minCoeff());
    }
    return false;
  }
  return true;
}

}  // namespace dynid::ident

#endif  // __has_include("dynid/rbd/base_parameters.h")
