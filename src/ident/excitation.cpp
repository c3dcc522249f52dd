// GCC 12 reports a false -Wuninitialized inside its AVX-512 intrinsics (GCC bug 105593) here,
// which the build's -Wno-maybe-uninitialized does not cover.
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "dynid/ident/excitation.h"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "dynid/core/error.h"

namespace dynid::ident {
namespace {

constexpr double kSingular = 1e20;

int ConstraintSamples(const ExcitationOptions& options) {
  return options.constraint_samples > 0 ? options.constraint_samples : 40 * options.harmonics;
}

bool IsKnownAlgorithm(const std::string& name) {
  return nlopt_algorithm_from_string(name.c_str()) >= 0;
}

// Everything the NLopt callbacks need; counts evaluations.
struct DesignProblem {
  const ExcitationOptions* options;
  const JointLimits* limits;
  const Eigen::VectorXd* q_start;
  const RegressorFunction* regressor;
  int constraint_samples;
  int evaluations = 0;
  bool scaled = false;

  FourierTrajectory Trajectory(const double* x, unsigned n) const {
    return FourierTrajectory::FromFreeCoefficients(
        options->period, options->harmonics, *q_start,
        Eigen::Map<const Eigen::VectorXd>(x, static_cast<Eigen::Index>(n)));
  }
  double Objective(const double* x, unsigned n) {
    ++evaluations;
    FourierTrajectory f = Trajectory(x, n);
    if (scaled) {
      f = ScaleIntoLimits(f, *q_start, *limits, constraint_samples, 1e-3, /*grow=*/true);
    }
    const double value =
        EvaluateExcitationCriterion(options->criterion, f, *regressor, options->criterion_samples);
    return options->log_criterion ? std::log(value) : value;
  }
  void Constraints(double* c, const double* x, unsigned n) const {
    const Eigen::VectorXd v = ExcitationConstraints(Trajectory(x, n), *limits, constraint_samples);
    std::copy(v.data(), v.data() + v.size(), c);
  }
};

// Forward differences for the gradient-based local algorithms.
double ObjectiveCallback(unsigned n, const double* x, double* grad, void* data) {
  auto* problem = static_cast<DesignProblem*>(data);
  const double f = problem->Objective(x, n);
  if (grad != nullptr) {
    std::vector<double> xp(x, x + n);
    for (unsigned j = 0; j < n; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(x[j]));
      xp[j] = x[j] + h;
      grad[j] = (problem->Objective(xp.data(), n) - f) / h;
      xp[j] = x[j];
    }
  }
  return f;
}

void ConstraintCallback(unsigned m, double* c, unsigned n, const double* x, double* grad,
                        void* data) {
  const auto* problem = static_cast<const DesignProblem*>(data);
  problem->Constraints(c, x, n);
  if (grad != nullptr) {
    std::vector<double> xp(x, x + n), cp(m);
    for (unsigned j = 0; j < n; ++j) {
      const double h = 1e-7 * std::max(1.0, std::abs(x[j]));
      xp[j] = x[j] + h;
      problem->Constraints(cp.data(), xp.data(), n);
      for (unsigned i = 0; i < m; ++i) grad[i * n + j] = (cp[i] - c[i]) / h;
      xp[j] = x[j];
    }
  }
}

// Runs one NLopt stage from x (updated in place); returns the result name.
std::string RunStage(const std::string& algorithm, int max_evaluations, DesignProblem* problem,
                     const std::vector<double>& lower, const std::vector<double>& upper,
                     std::vector<double>* x) {
  const unsigned n = static_cast<unsigned>(x->size());
  const unsigned m = static_cast<unsigned>(4 * problem->q_start->size());
  nlopt::opt opt(algorithm.c_str(), n);
  opt.set_lower_bounds(lower);
  opt.set_upper_bounds(upper);
  opt.set_min_objective(ObjectiveCallback, problem);
  if (!problem->scaled) {
    opt.add_inequality_mconstraint(ConstraintCallback, problem,
                                   std::vector<double>(m, problem->options->constraint_tolerance));
  }
  if (problem->options->initial_step > 0.0 && algorithm.rfind("LN_", 0) == 0) {
    std::vector<double> step(n);
    for (unsigned j = 0; j < n; ++j)
      step[j] = problem->options->initial_step * (upper[j] - lower[j]);
    opt.set_initial_step(step);
  }
  opt.set_maxeval(max_evaluations);
  opt.set_xtol_rel(1e-10);
  for (size_t j = 0; j < x->size(); ++j) (*x)[j] = std::clamp((*x)[j], lower[j], upper[j]);
  double f = 0.0;
  try {
    return nlopt_result_to_string(static_cast<nlopt_result>(opt.optimize(*x, f)));
  } catch (const nlopt::roundoff_limited&) {
    return "ROUNDOFF_LIMITED";
  } catch (const nlopt::forced_stop&) {
    return "FORCED_STOP";
  } catch (const std::runtime_error& e) {
    return std::string("FAILURE: ") + e.what();
  }
}

}  // namespace

const char* ExcitationCriterionToString(ExcitationCriterion criterion) {
  return criterion == ExcitationCriterion::kConditionNumber ? "cond" : "logdet";
}

bool StringToExcitationCriterion(const std::string& name, ExcitationCriterion* criterion) {
  if (name == "cond") {
    *criterion = ExcitationCriterion::kConditionNumber;
  } else if (name == "logdet") {
    *criterion = ExcitationCriterion::kLogDet;
  } else {
    return false;
  }
  return true;
}

bool JointLimits::IsValid(int dof, std::string* error) const {
  if (q_min.size() != dof || q_max.size() != dof || qd_max.size() != dof || qdd_max.size() != dof) {
    *error = fmt::format(
        "joint limits: q_min, q_max, qd_max, qdd_max have {}, {}, {}, {} "
        "entries for {} joints",
        q_min.size(), q_max.size(), qd_max.size(), qdd_max.size(), dof);
    return false;
  }
  for (int i = 0; i < dof; ++i) {
    if (!(q_min(i) < q_max(i)) || !(qd_max(i) > 0.0) || !(qdd_max(i) > 0.0) ||
        !std::isfinite(q_max(i) - q_min(i) + qd_max(i) + qdd_max(i))) {
      *error = fmt::format(
          "joint limits of joint {}: need q_min < q_max and positive finite "
          "qd_max, qdd_max (got {}, {}, {}, {})",
          i, q_min(i), q_max(i), qd_max(i), qdd_max(i));
      return false;
    }
  }
  return true;
}

bool ExcitationOptions::IsValid(std::string* error) const {
  if (harmonics < 2) {
    *error = fmt::format("harmonics must be at least 2, got {}", harmonics);
    return false;
  }
  if (!(period > 0.0) || !std::isfinite(period)) {
    *error = fmt::format("period must be positive, got {}", period);
    return false;
  }
  if (criterion_samples < 2 || constraint_samples < 0) {
    *error = fmt::format(
        "criterion_samples must be at least 2 and constraint_samples "
        "non-negative, got {} and {}",
        criterion_samples, constraint_samples);
    return false;
  }
  if (global_algorithm != "multistart" && global_algorithm != "none" &&
      global_algorithm != "GN_ISRES") {
    *error = fmt::format("global algorithm '{}' is not one of GN_ISRES, multistart, none",
                         global_algorithm);
    return false;
  }
  if (formulation != "constrained" && formulation != "scaled") {
    *error = fmt::format("formulation '{}' is not one of constrained, scaled", formulation);
    return false;
  }
  const bool unconstrained = local_algorithm == "LN_BOBYQA" || local_algorithm == "LN_SBPLX" ||
                             local_algorithm == "LN_NELDERMEAD";
  if (local_algorithm != "none" && local_algorithm != "LN_COBYLA" &&
      local_algorithm != "LD_SLSQP" && local_algorithm != "LD_MMA" && !unconstrained) {
    *error = fmt::format(
        "local algorithm '{}' is not one of LN_COBYLA, LD_SLSQP, LD_MMA, LN_BOBYQA, LN_SBPLX, "
        "LN_NELDERMEAD, none",
        local_algorithm);
    return false;
  }
  if (unconstrained && formulation != "scaled") {
    *error = fmt::format("local algorithm '{}' takes no constraints: it needs formulation 'scaled'",
                         local_algorithm);
    return false;
  }
  if (global_algorithm == "GN_ISRES" && formulation == "scaled") {
    *error = "global algorithm GN_ISRES needs formulation 'constrained'";
    return false;
  }
  if (log_criterion && criterion != ExcitationCriterion::kConditionNumber) {
    *error = "log_criterion applies to criterion 'cond' only";
    return false;
  }
  if (local_starts < 1) {
    *error = fmt::format("local_starts must be at least 1, got {}", local_starts);
    return false;
  }
  if (!(initial_step >= 0.0 && initial_step <= 1.0)) {
    *error = fmt::format("initial_step must be in [0, 1], got {}", initial_step);
    return false;
  }
  if (global_algorithm == "multistart" && local_algorithm == "none") {
    *error = "global algorithm 'multistart' needs a local algorithm";
    return false;
  }
  if (global_evaluations < 1 || local_evaluations < 1 || multistart_points < 1 ||
      random_starts < 1) {
    *error = "evaluation counts, multistart_points and random_starts must be at least 1";
    return false;
  }
  if (!(constraint_tolerance >= 0.0)) {
    *error = "constraint_tolerance must be non-negative";
    return false;
  }
  if (local_algorithm != "none" && !IsKnownAlgorithm(local_algorithm)) {
    *error = "NLopt does not know " + local_algorithm;
    return false;
  }
  return true;
}

double EvaluateExcitationCriterion(ExcitationCriterion criterion,
                                   const FourierTrajectory& trajectory,
                                   const RegressorFunction& regressor, int samples) {
  Eigen::VectorXd q, qd, qdd;
  Eigen::MatrixXd rows, W;
  for (int k = 0; k < samples; ++k) {
    trajectory.Evaluate(trajectory.period() * k / samples, &q, &qd, &qdd);
    regressor(q, qd, qdd, &rows);
    if (k == 0) W.resize(rows.rows() * samples, rows.cols());
    W.middleRows(k * rows.rows(), rows.rows()) = rows;
  }
  if (W.rows() < W.cols()) return kSingular;
  if (criterion == ExcitationCriterion::kConditionNumber) {
    for (Eigen::Index j = 0; j < W.cols(); ++j) {
      const double norm = W.col(j).norm();
      if (!(norm > 0.0)) return kSingular;
      W.col(j) /= norm;
    }
    const Eigen::VectorXd sigma = Eigen::BDCSVD<Eigen::MatrixXd>(W).singularValues();
    const double cond = sigma(0) / sigma(sigma.size() - 1);
    return std::isfinite(cond) ? std::min(cond, kSingular) : kSingular;
  }
  const Eigen::VectorXd sigma = Eigen::BDCSVD<Eigen::MatrixXd>(W).singularValues();
  if (!(sigma(sigma.size() - 1) > 0.0)) return kSingular;
  // det(WᵀW / r) = Π σ_i² / r^p.
  return -(2.0 * sigma.array().log().sum() -
           static_cast<double>(W.cols()) * std::log(static_cast<double>(W.rows())));
}

Eigen::VectorXd ExcitationConstraints(const FourierTrajectory& trajectory,
                                      const JointLimits& limits, int samples) {
  const TrajectorySamples s = trajectory.Sample(samples);
  const int n = trajectory.dof();
  Eigen::VectorXd c(4 * n);
  for (int i = 0; i < n; ++i) {
    const double range = limits.q_max(i) - limits.q_min(i);
    c(4 * i + 0) = (s.q.col(i).maxCoeff() - limits.q_max(i)) / range;
    c(4 * i + 1) = (limits.q_min(i) - s.q.col(i).minCoeff()) / range;
    c(4 * i + 2) = s.qd.col(i).cwiseAbs().maxCoeff() / limits.qd_max(i) - 1.0;
    c(4 * i + 3) = s.qdd.col(i).cwiseAbs().maxCoeff() / limits.qdd_max(i) - 1.0;
  }
  return c;
}

FourierTrajectory ScaleIntoLimits(const FourierTrajectory& trajectory,
                                  const Eigen::VectorXd& q_start, const JointLimits& limits,
                                  int samples, double margin, bool grow) {
  const TrajectorySamples s = trajectory.Sample(samples);
  const double keep = 1.0 - margin;
  double scale = std::numeric_limits<double>::infinity();
  for (int i = 0; i < trajectory.dof(); ++i) {
    const double up = (s.q.col(i).array() - q_start(i)).maxCoeff();
    const double down = (q_start(i) - s.q.col(i).array()).maxCoeff();
    if (up > 0.0) scale = std::min(scale, keep * (limits.q_max(i) - q_start(i)) / up);
    if (down > 0.0) scale = std::min(scale, keep * (q_start(i) - limits.q_min(i)) / down);
    const double v = s.qd.col(i).cwiseAbs().maxCoeff(), a = s.qdd.col(i).cwiseAbs().maxCoeff();
    if (v > 0.0) scale = std::min(scale, keep * limits.qd_max(i) / v);
    if (a > 0.0) scale = std::min(scale, keep * limits.qdd_max(i) / a);
  }
  if (!grow) scale = std::min(scale, 1.0);
  if (!std::isfinite(scale) || scale == 1.0) return trajectory;
  return FourierTrajectory(trajectory.period(), scale * trajectory.a(), scale * trajectory.b(),
                           q_start);
}

FourierTrajectory RandomFeasibleTrajectory(const ExcitationOptions& options,
                                           const JointLimits& limits,
                                           const Eigen::VectorXd& q_start, std::mt19937* rng) {
  const int n = static_cast<int>(q_start.size());
  const int m = options.harmonics - 1;
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::VectorXd x(FourierTrajectory::NumFreeCoefficients(n, options.harmonics));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 2 * m; ++j) x(2 * m * i + j) = limits.qd_max(i) * unit(*rng);
  }
  return ScaleIntoLimits(
      FourierTrajectory::FromFreeCoefficients(options.period, options.harmonics, q_start, x),
      q_start, limits, ConstraintSamples(options), 1e-3, /*grow=*/true);
}

std::string ExcitationSummary::Report(ExcitationCriterion criterion) const {
  return fmt::format(
      "excitation: {} harmonics, T_f = {} s, {} joints, criterion {}\n"
      "  best random feasible start: {:.6g}\n"
      "  after global stage:         {:.6g} ({})\n"
      "  after local stage:          {:.6g} ({})\n"
      "  max normalised constraint:  {:.3g} (<= 0: within limits)\n"
      "  {} criterion evaluations, {:.2f} s\n",
      trajectory.harmonics(), trajectory.period(), trajectory.dof(),
      ExcitationCriterionToString(criterion), start_criterion, global_criterion, global_result,
      final_criterion, local_result, max_violation, evaluations, seconds);
}

ExcitationSummary OptimizeExcitation(const ExcitationOptions& options, const JointLimits& limits,
                                     const Eigen::VectorXd& q_start,
                                     const RegressorFunction& regressor) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw Error("excitation options: " + error);
  const int n = static_cast<int>(q_start.size());
  if (!limits.IsValid(n, &error)) throw Error(error);
  for (int i = 0; i < n; ++i) {
    if (!(q_start(i) > limits.q_min(i) && q_start(i) < limits.q_max(i))) {
      throw Error(
          fmt::format("excitation: start position {} of joint {} is not strictly inside "
                      "[{}, {}]",
                      q_start(i), i, limits.q_min(i), limits.q_max(i)));
    }
  }
  DesignProblem problem{&options, &limits, &q_start, &regressor, ConstraintSamples(options)};
  problem.scaled = options.formulation == "scaled";
  const int dim = FourierTrajectory::NumFreeCoefficients(n, options.harmonics);
  std::vector<double> lower(dim), upper(dim);
  const int m = options.harmonics - 1;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 2 * m; ++j) {
      lower[2 * m * i + j] = -limits.qd_max(i);
      upper[2 * m * i + j] = limits.qd_max(i);
    }
  }
  std::mt19937 rng(options.seed);
  nlopt_srand(options.seed);  // ISRES draws from NLopt's own generator

  auto evaluate = [&](const FourierTrajectory& f) {
    ++problem.evaluations;
    return EvaluateExcitationCriterion(options.criterion, f, regressor, options.criterion_samples);
  };
  // Brings a stage's result back inside the limits (COBYLA and ISRES may end marginally out)
  // and 0.1% below them, which covers the peaks between the points of a grid with 160 points
  // per period of the highest harmonic (a sampled maximum is low by at most ~(π/160)²/2).
  auto feasible = [&](const std::vector<double>& x) {
    FourierTrajectory f = problem.Trajectory(x.data(), static_cast<unsigned>(dim));
    if (problem.scaled) {  // what the objective evaluated
      f = ScaleIntoLimits(f, q_start, limits, problem.constraint_samples, 1e-3, /*grow=*/true);
    }
    return ScaleIntoLimits(f, q_start, limits, problem.constraint_samples * 4, 1e-3);
  };

  ExcitationSummary summary;
  FourierTrajectory best;
  double best_value = std::numeric_limits<double>::infinity();
  std::vector<std::pair<double, FourierTrajectory>> starts;
  for (int k = 0; k < options.random_starts; ++k) {
    FourierTrajectory candidate = RandomFeasibleTrajectory(options, limits, q_start, &rng);
    const double value = evaluate(candidate);
    starts.emplace_back(value, candidate);
    if (value < best_value) {
      best_value = value;
      best = candidate;
    }
  }
  std::stable_sort(starts.begin(), starts.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  summary.start_criterion = best_value;

  auto consider = [&](const std::vector<double>& x) {
    const FourierTrajectory f = feasible(x);
    const double value = evaluate(f);
    if (value < best_value) {
      best_value = value;
      best = f;
    }
  };

  if (options.global_algorithm == "GN_ISRES") {
    const Eigen::VectorXd start = best.FreeCoefficients();
    std::vector<double> x(start.data(), start.data() + dim);
    summary.global_result =
        RunStage("GN_ISRES", options.global_evaluations, &problem, lower, upper, &x);
    consider(x);
  } else if (options.global_algorithm == "multistart") {
    summary.global_result = "";
    for (int k = 0; k < options.multistart_points; ++k) {
      const Eigen::VectorXd start =
          (k == 0 ? best : RandomFeasibleTrajectory(options, limits, q_start, &rng))
              .FreeCoefficients();
      std::vector<double> x(start.data(), start.data() + dim);
      const std::string result =
          RunStage(options.local_algorithm, options.local_evaluations, &problem, lower, upper, &x);
      summary.global_result += (k == 0 ? "" : ",") + result;
      consider(x);
    }
  } else {
    summary.global_result = "skipped";
  }
  summary.global_criterion = best_value;

  if (options.local_algorithm != "none") {
    // The global result (or the best random start) first, then the next best random starts.
    std::vector<FourierTrajectory> from = {best};
    for (size_t k = 1; k < starts.size() && static_cast<int>(from.size()) < options.local_starts;
         ++k) {
      from.push_back(starts[k].second);
    }
    summary.local_result.clear();
    for (size_t k = 0; k < from.size(); ++k) {
      const Eigen::VectorXd start = from[k].FreeCoefficients();
      std::vector<double> x(start.data(), start.data() + dim);
      const std::string result =
          RunStage(options.local_algorithm, options.local_evaluations, &problem, lower, upper, &x);
      summary.local_result += (k == 0 ? "" : ",") + result;
      consider(x);
    }
  } else {
    summary.local_result = "skipped";
  }
  summary.trajectory = best;
  summary.final_criterion = best_value;
  summary.max_violation =
      ExcitationConstraints(best, limits, problem.constraint_samples * 4).maxCoeff();
  summary.evaluations = problem.evaluations;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace dynid::ident
