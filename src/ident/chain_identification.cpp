// Compiled once the rbd module is in the tree (it is developed in parallel; this file was
// tested against its branch): without rbd's headers the translation unit is empty.
#if __has_include("dynid/rbd/base_parameters.h")
#include "dynid/ident/chain_identification.h"

#include <ceres/ceres.h>
#include <ceres/jet.h>
#include <fmt/format.h>

#include <urdf_parser/urdf_parser.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <regex>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/ident/least_squares.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"

namespace dynid::ident {
namespace {

// Inertial parameters per body in π (m, m c, I; rbd::InertialParameters' order): body b's
// start at kPerBody · b (Eigen::Index, so that the product is formed in the index type).
constexpr Eigen::Index kPerBody = 10;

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

// Stacked (sample-major) torques back to samples × nq.
Eigen::MatrixXd Unstack(const Eigen::VectorXd& y, int n) {
  return Eigen::Map<const Eigen::MatrixXd>(y.data(), n, y.size() / n).transpose();
}

// The 10 parameters (rbd order) of a URDF link's own <inertial>, about the link origin in the
// link frame: I_O = R I_c Rᵀ + m S(c)ᵀ S(c) (algorithms.md section 8).
Eigen::Matrix<double, 10, 1> LinkParameters(const urdf::Link& link) {
  Eigen::Matrix<double, 10, 1> pi = Eigen::Matrix<double, 10, 1>::Zero();
  if (!link.inertial) return pi;
  const urdf::Inertial& in = *link.inertial;
  const Eigen::Matrix3d R = Eigen::Quaterniond(in.origin.rotation.w, in.origin.rotation.x,
                                               in.origin.rotation.y, in.origin.rotation.z)
                                .normalized()
                                .toRotationMatrix();
  const Eigen::Vector3d c(in.origin.position.x, in.origin.position.y, in.origin.position.z);
  Eigen::Matrix3d I_c;
  I_c << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  Eigen::Matrix3d S;
  S << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
  const Eigen::Matrix3d I_O = R * I_c * R.transpose() + in.mass * S.transpose() * S;
  pi << in.mass, in.mass * c.x(), in.mass * c.y(), in.mass * c.z(), I_O(0, 0), I_O(0, 1), I_O(1, 1),
      I_O(0, 2), I_O(1, 2), I_O(2, 2);
  return pi;
}

// The rotational inertia about the COM, I_c = I_O − m S(c)ᵀS(c) with c = h/m, of the inertial
// parameters π = [m, h, I_O(xx, xy, yy, xz, yz, zz)]; the COM into *com (may be null).
Eigen::Matrix3d InertiaAboutCom(const Eigen::Matrix<double, 10, 1>& pi, Eigen::Vector3d* com) {
  const double m = pi(0);
  const Eigen::Vector3d c = pi.segment<3>(1) / m;
  Eigen::Matrix3d I_O;
  I_O << pi(4), pi(5), pi(7), pi(5), pi(6), pi(8), pi(7), pi(8), pi(9);
  Eigen::Matrix3d S;
  S << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
  if (com != nullptr) *com = c;
  return I_O - m * S.transpose() * S;
}

std::string InertialXml(const Eigen::Matrix<double, 10, 1>& pi, const std::string& indent) {
  const double m = pi(0);
  Eigen::Vector3d c;
  const Eigen::Matrix3d I_c = InertiaAboutCom(pi, &c);
  return fmt::format(
      "<inertial>\n{0}  <origin xyz=\"{1:.17g} {2:.17g} {3:.17g}\" rpy=\"0 0 0\"/>\n"
      "{0}  <mass value=\"{4:.17g}\"/>\n"
      "{0}  <inertia ixx=\"{5:.17g}\" ixy=\"{6:.17g}\" ixz=\"{7:.17g}\" iyy=\"{8:.17g}\" "
      "iyz=\"{9:.17g}\" izz=\"{10:.17g}\"/>\n{0}</inertial>",
      indent, c.x(), c.y(), c.z(), m, I_c(0, 0), I_c(0, 1), I_c(0, 2), I_c(1, 1), I_c(1, 2),
      I_c(2, 2));
}

// The pseudo-inertia J(π) = [Σ h; hᵀ m] of one body's 10 parameters (rbd order), Σ = ½ tr(I_O) 1
// − I_O, h = m c (Wensing, Kim & Slotine, "Linear matrix inequalities for physically consistent
// inertial parameter identification", IEEE RA-L 2017): linear in π, J = Σ_i π_i E_i. J ≻ 0 is
// exactly a body that some positive mass density can make (m > 0, inertia about the COM
// positive definite with its triangle inequalities).
Eigen::Matrix4d PseudoInertia(const Eigen::Matrix<double, 10, 1>& pi) {
  Eigen::Matrix3d I_O;
  I_O << pi(4), pi(5), pi(7), pi(5), pi(6), pi(8), pi(7), pi(8), pi(9);
  Eigen::Matrix4d J;
  J.topLeftCorner<3, 3>() = 0.5 * I_O.trace() * Eigen::Matrix3d::Identity() - I_O;
  J.topRightCorner<3, 1>() = pi.segment<3>(1);
  J.bottomLeftCorner<1, 3>() = pi.segment<3>(1).transpose();
  J(3, 3) = pi(0);
  return J;
}

// E_i = ∂J/∂π_i.
std::array<Eigen::Matrix4d, 10> PseudoInertiaBasis() {
  std::array<Eigen::Matrix4d, 10> E;
  for (int i = 0; i < 10; ++i) {
    Eigen::Matrix<double, 10, 1> unit = Eigen::Matrix<double, 10, 1>::Zero();
    unit(i) = 1.0;
    E[static_cast<size_t>(i)] = PseudoInertia(unit);
  }
  return E;
}

// The consistent fit (ChainSolver::kConsistent): a convex problem in π (Lee, Wensing & Park,
// "Geometric robot dynamic identification: a convex programming approach", IEEE T-RO 2020),
//   F(π) = ‖A π − z‖² + γ Σ_b [tr(J0_b⁻¹ J_b) − log det J_b] − γ Σ_k log φ_k,
// A π − z the weighted data residual reduced to the base normal matrix's Cholesky factor, J_b the
// pseudo-inertia of body b's identified part (J0_b: the URDF's), φ_k the Coulomb and viscous
// coefficients. The bracket is the entropic (log-det) divergence from the URDF's body, ≥ 0 and 0
// only there: a prior of weight γ in the data's χ² units that is also a barrier, so every
// iterate is a body and friction stays positive. Damped Newton with a backtracking line search.
// The data term of the consistent fit: ‖Ω^½(W_b K π − y)‖² = ‖A π − z‖² + const with
// A = R K, R the Cholesky factor of W_bᵀ Ω W_b (W_b holds the base columns: full column rank), so
// the cost does not grow with the samples.
struct ConsistentDataTerm {
  Eigen::MatrixXd A;
  Eigen::VectorXd z;
};

ConsistentDataTerm MakeConsistentDataTerm(const ChainModel& model, const Eigen::MatrixXd& W,
                                          const Eigen::VectorXd& y, const Eigen::VectorXd& w) {
  const int r = model.base.rank;
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(r, r);
  normal.selfadjointView<Eigen::Lower>().rankUpdate((w.cwiseSqrt().asDiagonal() * W).transpose());
  const Eigen::VectorXd g_b = W.transpose() * w.cwiseProduct(y);
  const Eigen::LLT<Eigen::MatrixXd> llt(normal.selfadjointView<Eigen::Lower>());
  if (llt.info() != Eigen::Success) {
    throw Error("chain identification: the base regressor is rank deficient on these samples");
  }
  ConsistentDataTerm d;
  d.A = llt.matrixU() * model.base.K;
  d.z = llt.matrixL().solve(g_b);
  return d;
}

// F(π) of the consistent fit with barrier weight gamma, from its data term and prior.
class ConsistentObjective {
 public:
  ConsistentObjective(const ChainModel& model, const ChainIdentificationOptions& options,
                      ConsistentDataTerm data)
      : nq_(model.nq()),
        A_(std::move(data.A)),
        z_(std::move(data.z)),
        AtA2_(2.0 * A_.transpose() * A_),
        fixed_(Eigen::VectorXd::Zero(kPerBody * model.nq())),
        E_(PseudoInertiaBasis()),
        prior_trace_(static_cast<size_t>(model.nq())),
        prior_logdet_(static_cast<size_t>(model.nq())) {
    if (options.fixed_inertial.size() == kPerBody * nq_) fixed_ = options.fixed_inertial;
  }

  // The prior bodies J0 (the URDF's identified part), made positive definite where the URDF's
  // is not (a massless link), and the start: there, with friction at least 1e-3.
  Eigen::VectorXd SetPriorAndStart(const ChainModel& model, const Eigen::VectorXd& start) {
    const int p = model.layout.num_parameters();
    const Eigen::VectorXd urdf = model.model.InertialParameters();
    Eigen::VectorXd pi = start;
    for (int b = 0; b < nq_; ++b) {
      Eigen::Matrix<double, 10, 1> own =
          urdf.segment<10>(kPerBody * b) - fixed_.segment<10>(kPerBody * b);
      Eigen::LLT<Eigen::Matrix4d> j0(PseudoInertia(own));
      // Shifts 1e-9, 1e-8, ... (each the last times 10) until J0 is positive definite.
      double shift = 1e-9;
      while (j0.info() != Eigen::Success) {
        if (shift > 1e3) throw Error("chain identification: no consistent prior for a body");
        own(0) = std::max(own(0), 0.0) + shift;
        own(4) += shift;
        own(6) += shift;
        own(9) += shift;
        j0.compute(PseudoInertia(own));
        shift *= 10.0;
      }
      const Eigen::Matrix4d J0inv = j0.solve(Eigen::Matrix4d::Identity());
      for (int i = 0; i < 10; ++i) {
        prior_trace_[static_cast<size_t>(b)](i) = (J0inv * E_[static_cast<size_t>(i)]).trace();
      }
      prior_logdet_[static_cast<size_t>(b)] = 2.0 * j0.matrixLLT().diagonal().array().log().sum();
      pi.segment<10>(kPerBody * b) = own + fixed_.segment<10>(kPerBody * b);
    }
    for (int k = 10 * nq_; k < p; ++k) {
      const std::string& name = model.layout.names()[static_cast<size_t>(k)];
      if (name.ends_with(".fc") || name.ends_with(".fv")) {
        bounded_.push_back(k);
        pi(k) = std::max(pi(k), 1e-3);
      }
    }
    return pi;
  }

  // F, and its gradient and Hessian when asked; +inf outside the domain.
  double Evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* grad, Eigen::MatrixXd* hess) const {
    const Eigen::VectorXd res = A_ * x - z_;
    double F = res.squaredNorm();
    if (grad != nullptr) {
      *grad = 2.0 * A_.transpose() * res;  // from the residual: AᵀA x − Aᵀz cancels
      *hess = AtA2_;
    }
    for (int b = 0; b < nq_; ++b) {
      if (!AddBodyTerm(b, x, &F, grad, hess)) return HUGE_VAL;
    }
    for (int k : bounded_) {
      if (!(x(k) > 0.0)) return HUGE_VAL;
      F -= gamma * std::log(x(k));
      if (grad == nullptr) continue;
      (*grad)(k) -= gamma / x(k);
      (*hess)(k, k) += gamma / (x(k) * x(k));
    }
    return F;
  }

  double DataResidual(const Eigen::VectorXd& x) const { return (A_ * x - z_).squaredNorm(); }

  double gamma = 0.0;  // the barrier (prior) weight

 private:
  // Body b's divergence term (and its derivatives); false outside the domain.
  bool AddBodyTerm(int b, const Eigen::VectorXd& x, double* F_sum, Eigen::VectorXd* grad,
                   Eigen::MatrixXd* hess) const {
    const Eigen::Matrix<double, 10, 1> own =
        x.segment<10>(kPerBody * b) - fixed_.segment<10>(kPerBody * b);
    const Eigen::LLT<Eigen::Matrix4d> j(PseudoInertia(own));
    if (j.info() != Eigen::Success) return false;
    const double logdet = 2.0 * j.matrixLLT().diagonal().array().log().sum();
    // The divergence tr(J0⁻¹J) − log det(J0⁻¹J) − 4 (≥ 0); the constants only shift F.
    *F_sum += gamma * (prior_trace_[static_cast<size_t>(b)].dot(own) - logdet +
                       prior_logdet_[static_cast<size_t>(b)] - 4.0);
    if (grad == nullptr) return true;
    const Eigen::Matrix4d Jinv = j.solve(Eigen::Matrix4d::Identity());
    std::array<Eigen::Matrix4d, 10> JE;
    for (int i = 0; i < 10; ++i) JE[static_cast<size_t>(i)] = Jinv * E_[static_cast<size_t>(i)];
    for (int i = 0; i < 10; ++i) {
      (*grad)(10 * b + i) +=
          gamma * (prior_trace_[static_cast<size_t>(b)](i) - JE[static_cast<size_t>(i)].trace());
      for (int k = 0; k <= i; ++k) {
        // ∂²(−log det J)/∂π_i∂π_k = tr(J⁻¹E_i J⁻¹E_k).
        const double h =
            gamma *
            (JE[static_cast<size_t>(i)].cwiseProduct(JE[static_cast<size_t>(k)].transpose())).sum();
        (*hess)(10 * b + i, 10 * b + k) += h;
        if (k != i) (*hess)(10 * b + k, 10 * b + i) += h;
      }
    }
    return true;
  }

  const int nq_;
  const Eigen::MatrixXd A_;
  const Eigen::VectorXd z_;
  const Eigen::MatrixXd AtA2_;
  Eigen::VectorXd fixed_;
  const std::array<Eigen::Matrix4d, 10> E_;
  std::vector<Eigen::Matrix<double, 10, 1>> prior_trace_;  // tr(J0⁻¹E_i)
  std::vector<double> prior_logdet_;
  std::vector<int> bounded_;  // f_c, f_v: positive
};

struct NewtonOutcome {
  double F = 0.0;
  double decrement = HUGE_VAL;
  int iterations = 0;
  bool converged = false, stalled = false;
};

// Path following (Boyd & Vandenberghe §11.3): a barrier weight γ_t from about the data term's
// size at the start down to γ by factors of 10, each stage's Newton iterations warm-started
// at the last; a small γ from a far start alone takes hundreds of damped steps.
NewtonOutcome FollowBarrierPath(ConsistentObjective* objective, double target, int p,
                                int max_iterations, Eigen::VectorXd* pi_inout) {
  Eigen::VectorXd& pi = *pi_inout;
  double& gamma = objective->gamma;
  gamma = std::max(target, objective->DataResidual(pi) / static_cast<double>(p));
  NewtonOutcome o;
  Eigen::VectorXd grad;
  Eigen::MatrixXd hess;
  o.F = objective->Evaluate(pi, &grad, &hess);
  while (o.iterations < max_iterations) {
    // F is in χ² units: a predicted gain of 1e-9 is none (Boyd & Vandenberghe §9.5).
    const double tolerance = gamma > target ? 1e-3 : 1e-9;
    bool stage_done = false;
    for (; o.iterations < max_iterations; ++o.iterations) {
      // Jacobi-scaled solve: the data's curvature (weights 1/σ²) and the barrier's differ by
      // many orders of magnitude.
      const Eigen::VectorXd d = hess.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(d.asDiagonal() * hess * d.asDiagonal());
      const Eigen::VectorXd step = -d.cwiseProduct(ldlt.solve(d.cwiseProduct(grad)));
      o.decrement = -grad.dot(step);  // λ², the Newton decrement squared
      if (!(o.decrement > 0.0) || o.decrement / 2.0 < tolerance) {
        stage_done = true;
        break;
      }
      double t = 1.0, F_new = HUGE_VAL;
      for (int halvings = 0; halvings < 60; ++halvings) {
        F_new = objective->Evaluate(pi + t * step, nullptr, nullptr);
        if (F_new <= o.F - 0.25 * t * o.decrement) break;
        t *= 0.5;
      }
      if (!(F_new < o.F)) {  // no descent left at rounding level
        stage_done = o.decrement / 2.0 < 1e-6 * (1.0 + std::abs(o.F));
        o.stalled = !stage_done;
        break;
      }
      pi += t * step;
      o.F = objective->Evaluate(pi, &grad, &hess);
    }
    if (!stage_done) break;
    if (gamma <= target) {
      o.converged = true;
      break;
    }
    gamma = std::max(target, 0.1 * gamma);
    o.F = objective->Evaluate(pi, &grad, &hess);
  }
  return o;
}

Eigen::VectorXd FitConsistent(const ChainModel& model, const ChainIdentificationOptions& options,
                              const Eigen::MatrixXd& W, const Eigen::VectorXd& y,
                              const Eigen::VectorXd& w, const Eigen::VectorXd& start,
                              std::string* report) {
  const int p = model.layout.num_parameters();
  ConsistentObjective objective(model, options, MakeConsistentDataTerm(model, W, y, w));
  Eigen::VectorXd pi = objective.SetPriorAndStart(model, start);
  const double target = options.prior_weight;
  const NewtonOutcome o = FollowBarrierPath(&objective, target, p, options.max_iterations, &pi);
  *report = fmt::format(
      "consistent: {} rows, {} full parameters (every link's pseudo-inertia positive definite, "
      "f_c, f_v > 0), weights 1/sigma_j^2 from OLS, entropic prior at the URDF with weight {:g}; "
      "path-following Newton: {} iterations, objective {:.6g}, decrement {:.3g}, {}",
      W.rows(), p, target, o.iterations, o.F, o.decrement,
      o.converged ? "converged"
      : o.stalled ? "NOT converged (no descent along the Newton step)"
                  : "NOT converged (solver.max_iterations)");
  return pi;
}

}  // namespace

ChainModel::ChainModel(rbd::Model m, rbd::RegressorLayout l,
                       const rbd::BaseParameterOptions& base_options)
    : model(std::move(m)),
      layout(std::move(l)),
      base(rbd::ComputeBaseParameters(model, layout, base_options)) {}

std::vector<std::string> ChainModel::BaseNames() const {
  std::vector<std::string> names;
  names.reserve(static_cast<size_t>(base.rank));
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

namespace {

// (base column, joint) of every Coulomb column: friction columns are never combined into base
// parameters, so each is one of the kept columns.
std::vector<std::pair<Eigen::Index, int>> CoulombColumns(const ChainModel& model) {
  std::vector<std::pair<Eigen::Index, int>> coulomb;
  const std::vector<std::string> joints = model.model.JointNames();
  for (int j = 0; j < model.nq(); ++j) {
    const int column = model.layout.Find(joints[static_cast<size_t>(j)] + ".fc");
    if (column < 0) continue;
    const auto it = std::find(model.base.independent.begin(), model.base.independent.end(), column);
    if (it != model.base.independent.end()) {
      coulomb.emplace_back(it - model.base.independent.begin(), j);
    }
  }
  return coulomb;
}

using Jet3 = ceres::Jet<double, 3>;

// The regressor of a chain in jets of (q_j, q̇_j, q̈_j) seeds, reused across calls.
struct JetRegressorWorkspace {
  rbd::ModelTpl<Jet3> jet_model;
  rbd::DataTpl<Jet3> data;
  Eigen::Matrix<Jet3, Eigen::Dynamic, Eigen::Dynamic> Y;
  Eigen::MatrixXd value, d;
  explicit JetRegressorWorkspace(const ChainModel& m)
      : jet_model(m.model.cast<Jet3>()),
        data(jet_model),
        Y(m.nq(), m.layout.num_parameters()),
        value(m.nq(), m.layout.num_parameters()),
        d(m.nq(), m.layout.num_parameters()) {}
};

// Rows of W_b at (q, q̇, q̈) and their derivatives in q_j, q̇_j, q̈_j (d_rows[k n + j]): one
// jet regressor per joint j, seeded in its three directions.
void JetBaseRows(const ChainModel& model, JetRegressorWorkspace* ws, const Eigen::VectorXd& q,
                 const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows,
                 std::vector<Eigen::MatrixXd>* d_rows) {
  const int n = model.nq(), r = model.base.rank;
  rows->resize(n, r);
  d_rows->resize(3 * static_cast<size_t>(n));
  rbd::VectorXT<Jet3> qj(n), qdj(n), qddj(n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      qj[i] = Jet3(q(i));
      qdj[i] = Jet3(qd(i));
      qddj[i] = Jet3(qdd(i));
    }
    qj[j].v[0] = 1.0;
    qdj[j].v[1] = 1.0;
    qddj[j].v[2] = 1.0;
    rbd::Regressor(ws->jet_model, ws->data, model.layout, qj, qdj, qddj, ws->Y);
    if (j == 0) {
      for (Eigen::Index c = 0; c < ws->Y.size(); ++c) ws->value(c) = ws->Y(c).a;
      model.base.SelectColumns(ws->value, *rows);
    }
    for (int k = 0; k < 3; ++k) {
      for (Eigen::Index c = 0; c < ws->Y.size(); ++c) ws->d(c) = ws->Y(c).v[k];
      Eigen::MatrixXd& out =
          (*d_rows)[static_cast<size_t>(k) * static_cast<size_t>(n) + static_cast<size_t>(j)];
      out.resize(n, r);
      model.base.SelectColumns(ws->d, out);
    }
  }
}

}  // namespace

RegressorJacobianFunction BaseRegressorJacobianFunction(const ChainModel& model,
                                                        double coulomb_smoothing) {
  if (!(coulomb_smoothing >= 0.0 && std::isfinite(coulomb_smoothing))) {
    throw Error(fmt::format("coulomb_smoothing must be finite and non-negative, got {}",
                            coulomb_smoothing));
  }
  std::vector<std::pair<Eigen::Index, int>> coulomb;
  if (coulomb_smoothing > 0.0) coulomb = CoulombColumns(model);
  auto ws = std::make_shared<JetRegressorWorkspace>(model);
  return [&model, ws, coulomb, eps = coulomb_smoothing](
             const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
             Eigen::MatrixXd* rows, std::vector<Eigen::MatrixXd>* d_rows) {
    JetBaseRows(model, ws.get(), q, qd, qdd, rows, d_rows);
    // The smoothed Coulomb columns tanh(q̇_j/ε) and their q̇_j derivative.
    const auto n = static_cast<size_t>(model.nq());
    for (const auto& [c, j] : coulomb) {
      const double t = std::tanh(qd(j) / eps);
      (*rows)(j, c) = t;
      (*d_rows)[n + static_cast<size_t>(j)](j, c) = (1.0 - t * t) / eps;
    }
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
    case ChainSolver::kConsistent:
      return "consistent";
  }
  return "unknown";
}

bool StringToChainSolver(const std::string& name, ChainSolver* solver) {
  return FromName(name, kAllChainSolvers, ChainSolverToString, solver);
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
  if (!(prior_weight > 0.0) || !std::isfinite(prior_weight)) {
    *error = fmt::format("prior_weight must be positive and finite, got {}", prior_weight);
    return false;
  }
  if (fixed_inertial.size() != 0 && !fixed_inertial.allFinite()) {
    *error = "fixed_inertial holds a value that is not finite";
    return false;
  }
  return true;
}

namespace {

// The per-joint residual RMS of the OLS fit, which weights the second pass.
void SetJointSigma(const LinearFit& ols, int n, Eigen::Index N, ChainIdentificationSummary* s) {
  s->joint_sigma.resize(n);
  for (int j = 0; j < n; ++j) {
    double rss = 0.0;
    for (Eigen::Index k = 0; k < N; ++k) rss += ols.residual(k * n + j) * ols.residual(k * n + j);
    s->joint_sigma(j) = std::sqrt(rss / static_cast<double>(N));
  }
}

// WLS with weights 1/σ_j², and for kConsistent the consistent fit started from it.
void SolveWeighted(const ChainModel& model, const ChainIdentificationOptions& options,
                   const Eigen::MatrixXd& W, const Eigen::VectorXd& y, int n, Eigen::Index N,
                   ChainIdentificationSummary* s) {
  Eigen::VectorXd w(W.rows());
  const double floor = 1e-12 * std::max(1.0, s->joint_sigma.maxCoeff());
  for (Eigen::Index k = 0; k < N; ++k) {
    for (int j = 0; j < n; ++j) {
      const double sj = std::max(s->joint_sigma(j), floor);
      w(k * n + j) = 1.0 / (sj * sj);
    }
  }
  const LinearFit wls = FitLinear(W, y, &w);
  s->values = wls.theta;
  s->covariance = wls.covariance;
  s->solver_report = fmt::format("wls: {} rows, {} base parameters, weights 1/sigma_j^2 from OLS",
                                 W.rows(), W.cols());
  if (options.solver == ChainSolver::kConsistent) {
    if (options.fixed_inertial.size() != 0 && options.fixed_inertial.size() != kPerBody * n) {
      throw Error(fmt::format("chain identification: fixed_inertial has {} values for {} bodies",
                              options.fixed_inertial.size(), n));
    }
    s->full_parameters = FitConsistent(model, options, W, y, w, model.base.FullFromBase(wls.theta),
                                       &s->solver_report);
    s->values = model.base.K * s->full_parameters;
    // Standard errors: the weighted fit's (linearised; exact where no bound is active).
    s->solver_report += "; std errors of the weighted fit";
  }
}

// Ceres with the robust loss, and the covariance of its estimate.
//
// Ceres solves in the orthogonalised coordinates φ = R θ of the regressor W = Q R (Householder
// QR): its Jacobian is then Q (condition number 1) instead of W. Its normal equations on W have
// cond(W)², and near convergence, where Levenberg–Marquardt's damping shrinks with the growing
// trust region, CHOLMOD could not factor them: a Baxter leave-one-trajectory-out fold (11 real
// recordings, 65 base parameters) ended in "consecutive invalid steps" on the unscaled problem.
void SolveWithCeres(const ChainIdentificationOptions& options, const Eigen::MatrixXd& W,
                    const Eigen::VectorXd& y, int n, Eigen::Index N,
                    ChainIdentificationSummary* s) {
  const Eigen::Index p = W.cols();
  Eigen::MatrixXd Q = W;
  Eigen::MatrixXd R;
  {
    Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(Q);
    R = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  }
  const double largest = R.diagonal().cwiseAbs().maxCoeff();
  if (!(R.diagonal().cwiseAbs().minCoeff() > 1e-12 * largest)) {
    throw Error(
        "chain identification: the regressor is rank deficient (base parameters not "
        "excited)");
  }
  Q = W;
  R.triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(Q);  // Q = W R⁻¹
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(p);
  ceres::Problem problem;
  ceres::LossFunction* loss = nullptr;
  if (options.loss == LossKind::kHuber) loss = new ceres::HuberLoss(options.loss_scale);
  if (options.loss == LossKind::kCauchy) loss = new ceres::CauchyLoss(options.loss_scale);
  for (Eigen::Index k = 0; k < N; ++k) {
    problem.AddResidualBlock(new ChainSampleCost(&Q, &y, k * n, n), loss, phi.data());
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
  s->solver_report = summary.BriefReport() + " (in the QR-orthogonalised coordinates R theta)";
  s->values = R.triangularView<Eigen::Upper>().solve(phi);
  const Eigen::VectorXd r = y - W * s->values;
  const double sigma2 = r.squaredNorm() / static_cast<double>(W.rows() - p);
  ceres::Covariance::Options cov_options;
  // SPARSE_QR (SuiteSparse), not DENSE_SVD: Debian links Ceres statically and its Eigen SVD
  // instantiations, built for SSE2, clash with ours built with -march=native (the same
  // template symbols with different blocking/stack rules corrupted the heap in BDCSVD).
  cov_options.algorithm_type = ceres::SPARSE_QR;
  ceres::Covariance covariance(cov_options);
  std::vector<std::pair<const double*, const double*>> blocks = {{phi.data(), phi.data()}};
  if (!covariance.Compute(blocks, &problem)) {
    throw Error("chain identification: covariance is singular (base parameters not excited)");
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cov_phi(p, p);
  covariance.GetCovarianceBlock(phi.data(), phi.data(), cov_phi.data());
  // θ = R⁻¹ φ, so Cov(θ) = R⁻¹ Cov(φ) R⁻ᵀ.
  const Eigen::MatrixXd R_inv =
      R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  s->covariance = sigma2 * R_inv * cov_phi * R_inv.transpose();
}

// Standard errors, the fit's quality and metrics, on the samples and the validation samples.
void AssessFit(const ChainModel& model, const ChainSamples& samples, const ChainSamples* validation,
               const Eigen::MatrixXd& W, const Eigen::VectorXd& y, int n, Eigen::Index N,
               ChainIdentificationSummary* s) {
  s->std_errors = s->covariance.diagonal().cwiseSqrt();
  const Eigen::VectorXd y_hat = W * s->values;
  s->fit = Quality(y, y_hat);
  s->metrics = stats::ComputeRegressionMetrics(samples.tau, Unstack(y_hat, n));
  s->joint_rmse.resize(n);
  for (int j = 0; j < n; ++j) {
    double sse = 0.0;
    for (Eigen::Index k = 0; k < N; ++k) {
      const double e = y(k * n + j) - y_hat(k * n + j);
      sse += e * e;
    }
    s->joint_rmse(j) = std::sqrt(sse / static_cast<double>(N));
  }
  if (validation != nullptr) {
    s->has_validation = true;
    const Eigen::MatrixXd Wv =
        StackBaseRegressor(model, validation->q, validation->qd, validation->qdd);
    const Eigen::VectorXd yv_hat = Wv * s->values;
    s->validation = Quality(StackTorques(validation->tau), yv_hat);
    s->validation_metrics = stats::ComputeRegressionMetrics(validation->tau, Unstack(yv_hat, n));
  }
}

}  // namespace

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
  s.joints = model.model.JointNames();

  // First pass: OLS, and the per-joint residual variances that weight the second.
  const LinearFit ols = FitLinear(W, y);
  SetJointSigma(ols, n, N, &s);
  if (options.solver == ChainSolver::kOrdinary) {
    s.values = ols.theta;
    s.covariance = ols.covariance;
    s.solver_report =
        fmt::format("ols: {} rows, {} base parameters (rank {})", W.rows(), W.cols(), ols.rank);
  } else if (options.solver == ChainSolver::kWeighted ||
             options.solver == ChainSolver::kConsistent) {
    SolveWeighted(model, options, W, y, n, N, &s);
  } else {
    SolveWithCeres(options, W, y, n, N, &s);
  }
  AssessFit(model, samples, validation, W, y, n, N, &s);
  if (options.solver != ChainSolver::kConsistent) {
    s.full_parameters = model.base.FullFromBase(s.values);
  }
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
  auto table = [&](const stats::RegressionMetrics& m, const char* title, const FitQuality& q) {
    out += fmt::format("{}: {} values, RMSE = {:.6g}, R2 = {:.6f} (over all joints)\n", title,
                       q.num_samples, q.rmse, q.r2);
    out += fmt::format("  {:<14} {:>10} {:>10} {:>10}\n", "joint", "MAE", "RMSE", "R2");
    for (size_t j = 0; j < joints.size() && j < m.mae.size(); ++j) {
      out += fmt::format("  {:<14} {:>10.5g} {:>10.5g} {:>10.5f}\n", joints[j], m.mae[j], m.rmse[j],
                         m.r2[j]);
    }
    out += fmt::format("  {:<14} {:>10.5g} {:>10.5g} {:>10.5f}\n", "mean", m.mae_mean, m.rmse_mean,
                       m.r2_mean);
  };
  table(metrics, "identification", fit);
  if (has_validation) table(validation_metrics, "validation", validation);
  return out;
}

nlohmann::json ChainIdentificationSummary::ToJson() const {
  nlohmann::json parameters = nlohmann::json::object();
  for (size_t k = 0; k < names.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    parameters[names[k]] = {
        {"value", values(i)}, {"std_error", std_errors(i)}, {"description", descriptions[k]}};
  }
  nlohmann::json out = {
      {"parameters", parameters},       {"rmse", fit.rmse},       {"r2", fit.r2},
      {"num_samples", fit.num_samples}, {"joints", joints},       {"joint_mae", metrics.mae},
      {"joint_rmse", metrics.rmse},     {"joint_r2", metrics.r2}, {"solver", solver_report}};
  if (has_validation) {
    out["validation"] = {{"rmse", validation.rmse},
                         {"r2", validation.r2},
                         {"num_samples", validation.num_samples},
                         {"joint_mae", validation_metrics.mae},
                         {"joint_rmse", validation_metrics.rmse},
                         {"joint_r2", validation_metrics.r2},
                         {"mae_mean", validation_metrics.mae_mean}};
  }
  return out;
}

bool IsPhysicallyConsistent(const Eigen::Matrix<double, 10, 1>& pi, std::string* why) {
  const double m = pi(0);
  if (!(m > 0.0)) {
    if (why != nullptr) *why = fmt::format("mass {} is not positive", m);
    return false;
  }
  const Eigen::Matrix3d I_c = InertiaAboutCom(pi, nullptr);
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

Eigen::VectorXd ClosestFullParameters(const rbd::BaseParameters& base, const Eigen::VectorXd& pi_b,
                                      const Eigen::VectorXd& prior, const Eigen::VectorXd& scale) {
  if (pi_b.size() != base.rank || prior.size() != base.num_parameters ||
      scale.size() != base.num_parameters || !(scale.array() > 0.0).all() ||
      base.K.rows() != base.rank || base.K.cols() != base.num_parameters) {
    throw Error(fmt::format(
        "closest full parameters: {} base, {} prior and {} positive scale values for {} base of "
        "{} parameters",
        pi_b.size(), prior.size(), scale.size(), base.rank, base.num_parameters));
  }
  // K has full row rank r (its P_1 columns are the identity), so K S² Kᵀ is positive definite.
  const Eigen::MatrixXd KS = base.K * scale.asDiagonal();
  const Eigen::MatrixXd KS2Kt = KS * KS.transpose();
  return prior + scale.asDiagonal() * (KS.transpose() * KS2Kt.llt().solve(pi_b - base.K * prior));
}

Eigen::VectorXd PriorScales(const rbd::Model& model, const rbd::RegressorLayout& layout) {
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(layout.num_parameters());
  const Eigen::VectorXd pi = model.InertialParameters();
  for (int b = 0; b < model.nq(); ++b) {
    const double m = pi(kPerBody * b);
    if (!(m > 0.0)) continue;
    const double inertia =
        (pi(kPerBody * b + 4) + pi(kPerBody * b + 6) + pi(kPerBody * b + 9)) / 3.0;
    scale(kPerBody * b) = m;
    scale.segment<3>(kPerBody * b + 1).setConstant(0.1 * m);
    if (inertia > 0.0) scale.segment<6>(kPerBody * b + 4).setConstant(inertia);
  }
  return scale;
}

nlohmann::json ParameterFileJson(const rbd::RegressorLayout& layout, const Eigen::VectorXd& pi) {
  if (pi.size() != layout.num_parameters()) {
    throw Error(fmt::format("parameter file: {} values for {} parameters", pi.size(),
                            layout.num_parameters()));
  }
  nlohmann::json parameters = nlohmann::json::object();
  for (int k = 0; k < layout.num_parameters(); ++k) {
    parameters[layout.names()[static_cast<size_t>(k)]] = {{"value", pi(k)}};
  }
  nlohmann::json out = {{"parameters", parameters}};
  if (layout.options().stribeck) {
    out["stribeck_velocity"] = layout.options().stribeck_velocity;
    out["stribeck_exponent"] = layout.options().stribeck_exponent;
  }
  return out;
}

Eigen::VectorXd WeldedInertials(const std::string& xml, const rbd::Model& model,
                                const std::string& source) {
  const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(xml);
  if (!urdf) throw Error(fmt::format("{}: cannot parse the URDF", source));
  const Eigen::VectorXd pi_urdf = model.InertialParameters();
  Eigen::VectorXd out(10 * model.nq());
  for (int b = 0; b < model.nq(); ++b) {
    const std::string& name = model.body(b).link_name;
    const urdf::LinkConstSharedPtr link = urdf->getLink(name);
    if (!link) throw Error(fmt::format("{}: no link '{}'", source, name));
    out.segment<10>(kPerBody * b) = pi_urdf.segment<10>(kPerBody * b) - LinkParameters(*link);
  }
  return out;
}

namespace {

// The regex of the opening tag of <link name="`name`"> (name quoted for the regex).
std::regex LinkOpenTag(const std::string& name) {
  std::string quoted;
  for (char ch : name) {
    if (std::string_view(R"(\^$.|?*+()[]{})").find(ch) != std::string::npos) quoted += '\\';
    quoted += ch;
  }
  return std::regex(fmt::format(R"(<link\s[^>]*name\s*=\s*["']{}["'][^>]*>)", quoted));
}

// Replaces the <inertial> of link `name` in *xml by `own`'s (or adds one), indented as the
// link's tag is.
void ReplaceLinkInertial(std::string* xml, const std::string& name,
                         const Eigen::Matrix<double, 10, 1>& own, const std::string& source) {
  std::smatch match;
  if (!std::regex_search(*xml, match, LinkOpenTag(name))) {
    throw Error(fmt::format("{}: cannot find <link name=\"{}\"> in the text", source, name));
  }
  const auto begin = static_cast<size_t>(match.position(0));
  const size_t head_end = begin + static_cast<size_t>(match.length(0));
  const size_t line_start = xml->rfind('\n', begin);
  const std::string indent =
      xml->substr(line_start + 1, begin - line_start - 1).find_first_not_of(" \t") ==
              std::string::npos
          ? xml->substr(line_start + 1, begin - line_start - 1)
          : std::string();
  const std::string inertial = InertialXml(own, indent + "  ");
  if ((*xml)[head_end - 2] == '/') {  // <link name="x"/>: no body yet
    xml->replace(head_end - 2, 2, fmt::format(">\n{0}  {1}\n{0}</link>", indent, inertial));
    return;
  }
  const size_t close = xml->find("</link>", head_end);
  if (close == std::string::npos) {
    throw Error(fmt::format("{}: link '{}' is not closed", source, name));
  }
  const size_t in_begin = xml->find("<inertial", head_end);
  if (in_begin != std::string::npos && in_begin < close) {
    const size_t in_end = xml->find("</inertial>", in_begin);
    if (in_end == std::string::npos || in_end > close) {
      throw Error(fmt::format("{}: the <inertial> of link '{}' is not closed", source, name));
    }
    xml->replace(in_begin, in_end + 11 - in_begin, inertial);
  } else {
    xml->insert(close, fmt::format("  {}\n{}", inertial, indent));
  }
}

}  // namespace

UrdfWriteBack WriteBackInertials(const std::string& xml, const rbd::Model& model,
                                 const Eigen::VectorXd& pi_inertial, const std::string& source) {
  if (pi_inertial.size() != kPerBody * model.nq()) {
    throw Error(fmt::format("{}: {} inertial parameters for {} bodies", source, pi_inertial.size(),
                            model.nq()));
  }
  const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(xml);
  if (!urdf) throw Error(fmt::format("{}: cannot parse the URDF", source));
  const Eigen::VectorXd pi_urdf = model.InertialParameters();
  UrdfWriteBack out;
  out.xml = xml;
  for (int b = 0; b < model.nq(); ++b) {
    const std::string& name = model.body(b).link_name;
    const urdf::LinkConstSharedPtr link = urdf->getLink(name);
    if (!link) throw Error(fmt::format("{}: no link '{}'", source, name));
    // The welded links keep their URDF share of the body.
    const Eigen::Matrix<double, 10, 1> own_urdf = LinkParameters(*link);
    const Eigen::Matrix<double, 10, 1> own =
        pi_inertial.segment<10>(kPerBody * b) - (pi_urdf.segment<10>(kPerBody * b) - own_urdf);
    std::string why;
    if (!IsPhysicallyConsistent(own, &why)) {
      out.warnings.push_back(fmt::format(
          "link '{}' left unchanged: its identified parameters are not physically consistent "
          "({})",
          name, why));
      continue;
    }
    ReplaceLinkInertial(&out.xml, name, own, source);
    out.updated.push_back(name);
  }
  return out;
}

}  // namespace dynid::ident

#endif  // __has_include("dynid/rbd/base_parameters.h")
