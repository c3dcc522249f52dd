#include "dynid/rbd/base_parameters.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "dynid/core/error.h"
#include "dynid/rbd/data.h"

namespace dynid::rbd {

bool BaseParameterOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (num_samples < 25)
    return fail("num_samples must be at least 25, got " + std::to_string(num_samples));
  if (!(tolerance > 0.0 && tolerance < 1.0)) return fail("tolerance must be in (0, 1)");
  if (!(max_velocity > 0.0) || !(max_acceleration > 0.0)) {
    return fail("max_velocity and max_acceleration must be positive");
  }
  return true;
}

Eigen::VectorXd BaseParameters::BaseFromFull(const Eigen::VectorXd& pi) const {
  if (pi.size() != num_parameters) {
    throw Error("parameter vector has " + std::to_string(pi.size()) + " entries, expected " +
                std::to_string(num_parameters));
  }
  return K * pi;
}

Eigen::VectorXd BaseParameters::FullFromBase(const Eigen::VectorXd& pi_b) const {
  if (pi_b.size() != rank) {
    throw Error("base parameter vector has " + std::to_string(pi_b.size()) + " entries, expected " +
                std::to_string(rank));
  }
  Eigen::VectorXd pi = Eigen::VectorXd::Zero(num_parameters);
  for (int k = 0; k < rank; ++k) pi[independent[static_cast<size_t>(k)]] = pi_b[k];
  return pi;
}

void BaseParameters::SelectColumns(const Eigen::Ref<const Eigen::MatrixXd>& W,
                                   Eigen::Ref<Eigen::MatrixXd> W_b) const {
  if (W.cols() != num_parameters || W_b.rows() != W.rows() || W_b.cols() != rank) {
    throw Error("SelectColumns: regressor is " + std::to_string(W.rows()) + " × " +
                std::to_string(W.cols()) + " and output " + std::to_string(W_b.rows()) + " × " +
                std::to_string(W_b.cols()) + ", expected p = " + std::to_string(num_parameters) +
                " columns in and r = " + std::to_string(rank) + " out");
  }
  for (int k = 0; k < rank; ++k) W_b.col(k) = W.col(independent[static_cast<size_t>(k)]);
}

namespace {

// Step 1: the regressor stacked over num_samples random states (positions within the joint
// limits, or [−π, π] for unbounded joints; velocities and accelerations within the options'
// bounds).
Eigen::MatrixXd SampleRegressor(const Model& model, const RegressorLayout& layout,
                                const BaseParameterOptions& options) {
  const int n = model.nq();
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::MatrixXd W(static_cast<Eigen::Index>(options.num_samples) * n, layout.num_parameters());
  Data data(model);
  Eigen::VectorXd q(n), qd(n), qdd(n);
  for (int s = 0; s < options.num_samples; ++s) {
    for (int j = 0; j < n; ++j) {
      const auto& limits = model.body(j).limits;
      const bool bounded = std::isfinite(limits.lower) && std::isfinite(limits.upper);
      const double lo = bounded ? limits.lower : -M_PI;
      const double hi = bounded ? limits.upper : M_PI;
      q[j] = lo + (hi - lo) * unit(rng);
      qd[j] = options.max_velocity * (2.0 * unit(rng) - 1.0);
      qdd[j] = options.max_acceleration * (2.0 * unit(rng) - 1.0);
    }
    Regressor<double>(model, data, layout, q, qd, qdd,
                      W.middleRows(static_cast<Eigen::Index>(s) * n, n));
  }
  return W;
}

// Step 3: the name of base parameter k: the kept parameter plus the dependent ones it absorbs
// (|β| > 1e-10).
std::string BaseParameterName(const BaseParameters& out, const std::vector<std::string>& names,
                              int k) {
  const int p = out.num_parameters;
  std::string name = names[static_cast<size_t>(out.independent[static_cast<size_t>(k)])];
  for (int d = 0; d < p - out.rank; ++d) {
    const double b = out.beta(k, d);
    if (std::abs(b) <= 1e-10) continue;
    char coefficient[32];
    if (std::snprintf(coefficient, sizeof(coefficient), "%.6g", std::abs(b)) < 0) {
      throw Error("base parameters: cannot format a coefficient");
    }
    name += (b > 0 ? " + " : " - ") + std::string(coefficient) + "*" +
            names[static_cast<size_t>(out.dependent[static_cast<size_t>(d)])];
  }
  return name;
}

}  // namespace

BaseParameters ComputeBaseParameters(const Model& model, const RegressorLayout& layout,
                                     const BaseParameterOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("BaseParameterOptions: " + error);
  const int n = model.nq();
  const int p = layout.num_parameters();
  if (layout.num_joints() != n) {
    throw Error("regressor layout has " + std::to_string(layout.num_joints()) +
                " joints, the model has " + std::to_string(n) + " joints");
  }
  const Eigen::MatrixXd W = SampleRegressor(model, layout, options);
  // Step 2: the rank and the column split of a column-pivoted QR of W.
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(W);
  const Eigen::MatrixXd R = qr.matrixR()
                                .topRows(std::min<Eigen::Index>(W.rows(), p))
                                .template triangularView<Eigen::Upper>();
  const Eigen::Index diag = std::min<Eigen::Index>(W.rows(), p);
  BaseParameters out;
  out.num_parameters = p;
  out.r_diagonal.resize(diag);
  const double r11 = std::abs(R(0, 0));
  if (!(r11 > 0.0)) throw Error("the regressor is zero at every sampled state");
  int rank = 0;
  for (Eigen::Index k = 0; k < diag; ++k) {
    out.r_diagonal[k] = std::abs(R(k, k)) / r11;
    if (out.r_diagonal[k] > options.tolerance && rank == k) ++rank;
  }
  out.rank = rank;
  const auto& perm = qr.colsPermutation().indices();
  for (int k = 0; k < p; ++k) {
    (k < rank ? out.independent : out.dependent).push_back(perm[k]);
  }
  const Eigen::MatrixXd R1 = R.topLeftCorner(rank, rank);
  const Eigen::MatrixXd R2 = R.topRightCorner(rank, p - rank);
  out.beta = R1.triangularView<Eigen::Upper>().solve(R2);
  out.K = Eigen::MatrixXd::Zero(rank, p);
  for (int k = 0; k < rank; ++k) out.K(k, out.independent[static_cast<size_t>(k)]) = 1.0;
  for (int d = 0; d < p - rank; ++d) {
    out.K.col(out.dependent[static_cast<size_t>(d)]) = out.beta.col(d);
  }
  for (int k = 0; k < rank; ++k) out.names.push_back(BaseParameterName(out, layout.names(), k));
  return out;
}

}  // namespace dynid::rbd
