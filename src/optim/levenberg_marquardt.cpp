// GCC 12 reports -Wmaybe-uninitialized false positives inside Eigen 3.4's AVX-512 GEMM kernels
// (-march=native); the pragma has to precede the first include of <immintrin.h> to cover them.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include "dynid/optim/levenberg_marquardt.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>
#include <Eigen/Cholesky>

#include "dynid/core/error.h"

namespace dynid::optim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Evaluates a residual function and turns non-finite values into failure, so the solver never
// compares NaNs.
bool EvaluateChecked(const ResidualFunction& f, const Eigen::VectorXd& w, Eigen::VectorXd* r,
                     Eigen::MatrixXd* J) {
  if (!f.Evaluate(w, r, J)) return false;
  if (!r->allFinite()) return false;
  if (J != nullptr && !J->allFinite()) return false;
  return true;
}

double Mse(const Eigen::VectorXd& r) {
  return r.size() == 0 ? 0.0 : r.squaredNorm() / static_cast<double>(r.size());
}

}  // namespace

const char* DampingTypeToString(DampingType type) {
  switch (type) {
    case DampingType::kIdentity:
      return "identity";
    case DampingType::kJacobianDiagonal:
      return "jacobian_diagonal";
  }
  return "unknown";
}

bool StringToDampingType(const std::string& value, DampingType* type) {
  for (DampingType t : {DampingType::kIdentity, DampingType::kJacobianDiagonal}) {
    if (value == DampingTypeToString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

const char* MuUpdateTypeToString(MuUpdateType type) {
  switch (type) {
    case MuUpdateType::kFactors:
      return "factors";
    case MuUpdateType::kGainRatio:
      return "gain_ratio";
  }
  return "unknown";
}

bool StringToMuUpdateType(const std::string& value, MuUpdateType* type) {
  for (MuUpdateType t : {MuUpdateType::kFactors, MuUpdateType::kGainRatio}) {
    if (value == MuUpdateTypeToString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

const char* TerminationTypeToString(TerminationType type) {
  switch (type) {
    case TerminationType::kGoalMet:
      return "GOAL_MET";
    case TerminationType::kMaxEpochs:
      return "MAX_EPOCHS";
    case TerminationType::kMinGradient:
      return "MIN_GRADIENT";
    case TerminationType::kMaxMu:
      return "MAX_MU";
    case TerminationType::kValidationStop:
      return "VALIDATION_STOP";
    case TerminationType::kFunctionTolerance:
      return "FUNCTION_TOLERANCE";
    case TerminationType::kParameterTolerance:
      return "PARAMETER_TOLERANCE";
    case TerminationType::kFailure:
      return "FAILURE";
  }
  return "UNKNOWN";
}

bool StringToTerminationType(const std::string& value, TerminationType* type) {
  for (TerminationType t : {TerminationType::kGoalMet, TerminationType::kMaxEpochs,
                            TerminationType::kMinGradient, TerminationType::kMaxMu,
                            TerminationType::kValidationStop, TerminationType::kFunctionTolerance,
                            TerminationType::kParameterTolerance, TerminationType::kFailure}) {
    if (value == TerminationTypeToString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

bool LevenbergMarquardtOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  auto finite = [](double x) { return std::isfinite(x); };
  if (epochs < 0) return fail(fmt::format("epochs must be >= 0, got {}", epochs));
  if (!finite(goal) || goal < 0) return fail(fmt::format("goal must be >= 0, got {}", goal));
  if (max_fail < 1) return fail(fmt::format("max_fail must be >= 1, got {}", max_fail));
  if (!(min_grad >= 0)) return fail(fmt::format("min_grad must be >= 0, got {}", min_grad));
  if (!finite(mu) || mu <= 0) return fail(fmt::format("mu must be > 0, got {}", mu));
  if (!(mu_dec > 0 && mu_dec < 1))
    return fail(fmt::format("mu_dec must be in (0, 1), got {}", mu_dec));
  if (!finite(mu_inc) || mu_inc <= 1)
    return fail(fmt::format("mu_inc must be > 1, got {}", mu_inc));
  if (!(mu_max > 0)) return fail(fmt::format("mu_max must be > 0, got {}", mu_max));
  if (!finite(mu_min) || mu_min < 0 || mu_min >= mu_max)
    return fail(fmt::format("mu_min must be in [0, mu_max), got {}", mu_min));
  if (!(min_diagonal > 0 && min_diagonal <= max_diagonal))
    return fail(fmt::format("min_diagonal must be in (0, max_diagonal], got {}", min_diagonal));
  if (!(min_relative_decrease >= 0 && min_relative_decrease < 1))
    return fail(
        fmt::format("min_relative_decrease must be in [0, 1), got {}", min_relative_decrease));
  if (!(function_tolerance >= 0 && function_tolerance < 1))
    return fail(fmt::format("function_tolerance must be in [0, 1), got {}", function_tolerance));
  if (!(parameter_tolerance >= 0) || !finite(parameter_tolerance))
    return fail(fmt::format("parameter_tolerance must be >= 0, got {}", parameter_tolerance));
  return true;
}

LevenbergMarquardtOptions ScaledLevenbergMarquardtOptions() {
  LevenbergMarquardtOptions options;
  options.damping = DampingType::kJacobianDiagonal;
  options.mu_update = MuUpdateType::kGainRatio;
  options.mu = 1e-4;
  options.mu_min = 1e-16;
  options.mu_max = 1e32;
  options.min_relative_decrease = 1e-3;
  options.min_grad = 0.0;
  options.function_tolerance = 1e-6;
  options.parameter_tolerance = 1e-8;
  return options;
}

std::string LevenbergMarquardtSummary::BriefReport() const {
  return fmt::format("Levenberg-Marquardt: {} epochs, MSE {:.6e} -> {:.6e}, mu {:.1e}, {}",
                     num_epochs, initial_performance, final_performance, final_mu,
                     TerminationTypeToString(termination_type));
}

std::string LevenbergMarquardtSummary::FullReport() const {
  std::string out = "Levenberg-Marquardt summary\n";
  out += fmt::format("  termination            {} ({})\n",
                     TerminationTypeToString(termination_type), message);
  out += fmt::format("  epochs                 {}\n", num_epochs);
  out += fmt::format("  residual evaluations   {}\n", num_residual_evaluations);
  out += fmt::format("  jacobian evaluations   {}\n", num_jacobian_evaluations);
  out += fmt::format("  initial MSE            {:.12e}\n", initial_performance);
  out += fmt::format("  final MSE              {:.12e}\n", final_performance);
  out += fmt::format("  final gradient norm    {:.6e}\n", final_gradient_norm);
  out += fmt::format("  final mu               {:.6e}\n", final_mu);
  if (has_validation) {
    out += fmt::format("  best validation MSE    {:.12e} (epoch {})\n", best_validation_performance,
                       best_validation_epoch);
  }
  out += fmt::format("  wall time              {:.6f} s\n", wall_time_seconds);
  if (!history.empty()) {
    out += "  epoch           mse      val_mse        mu   gradient trials fails\n";
    for (const LevenbergMarquardtEpoch& e : history) {
      out += fmt::format("  {:5d} {:13.6e} {:12.5e} {:9.2e} {:10.3e} {:6d} {:5d}\n", e.epoch,
                         e.performance, e.validation_performance, e.mu, e.gradient_norm,
                         e.num_trials, e.validation_failures);
    }
  }
  return out;
}

void Solve(const LevenbergMarquardtOptions& options, const LeastSquaresProblem& problem,
           Eigen::VectorXd* w, LevenbergMarquardtSummary* summary) {
  const auto start_time = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw Error("Levenberg-Marquardt options: " + error);
  if (w == nullptr || summary == nullptr)
    throw Error("Levenberg-Marquardt: null parameter vector or summary");
  if (problem.residuals == nullptr)
    throw Error("Levenberg-Marquardt: the problem has no residual function");
  const ResidualFunction& f = *problem.residuals;
  const int m = f.NumResiduals();
  const int n = f.NumParameters();
  if (m < 1 || n < 1) {
    throw Error(
        fmt::format("Levenberg-Marquardt: the residual function has {} residuals and {} "
                    "parameters; both must be >= 1",
                    m, n));
  }
  if (w->size() != n) {
    throw Error(fmt::format(
        "Levenberg-Marquardt: the parameter vector has size {} but the problem has {} parameters",
        w->size(), n));
  }
  const ResidualFunction* validation = problem.validation;
  if (validation != nullptr && validation->NumParameters() != n) {
    throw Error(
        fmt::format("Levenberg-Marquardt: the validation function has {} parameters but "
                    "the training function has {}",
                    validation->NumParameters(), n));
  }
  if (validation != nullptr && validation->NumResiduals() < 1) {
    throw Error("Levenberg-Marquardt: the validation function has no residuals");
  }

  *summary = LevenbergMarquardtSummary();
  LevenbergMarquardtSummary& s = *summary;
  s.has_validation = validation != nullptr;
  s.best_validation_performance = kNaN;
  auto finish = [&](TerminationType type, std::string message) {
    s.termination_type = type;
    s.message = std::move(message);
    s.wall_time_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  };

  // Workspace, allocated once.
  Eigen::VectorXd r(m), r_trial(m), je(n), dw(n), w_trial(n), diag(n), scale(n);
  Eigen::MatrixXd J(m, n), jj(n, n), A(n, n);
  Eigen::LLT<Eigen::MatrixXd> llt(n);
  Eigen::VectorXd r_val(validation != nullptr ? validation->NumResiduals() : 0);

  auto validation_mse = [&](const Eigen::VectorXd& x) {
    if (validation == nullptr) return kNaN;
    // A failed validation evaluation counts as an infinitely bad validation error.
    return EvaluateChecked(*validation, x, &r_val, nullptr) ? Mse(r_val) : kInf;
  };
  // Jᵀe, JᵀJ and ‖Jᵀe‖₂ at the current point.
  auto normal_equations = [&]() {
    je.noalias() = J.transpose() * r;
    jj.setZero();
    jj.selfadjointView<Eigen::Lower>().rankUpdate(J.transpose());
    jj.triangularView<Eigen::StrictlyUpper>() = jj.transpose();
    return je.norm();
  };

  ++s.num_jacobian_evaluations;
  if (!EvaluateChecked(f, *w, &r, &J)) {
    finish(TerminationType::kFailure,
           "the residuals or Jacobian could not be evaluated (or are not finite) at the initial "
           "point");
    return;
  }
  double perf = Mse(r);
  double gradient = normal_equations();
  double mu = options.mu;
  double nu = 2.0;  // gain-ratio rejection factor (Madsen, Nielsen & Tingleff 2004)
  double vperf = validation_mse(*w);
  Eigen::VectorXd best_w = *w;
  double best_vperf = vperf;
  int best_epoch = 0;
  int val_fail = 0;
  s.initial_performance = perf;

  auto record = [&](int epoch, int trials) {
    if (!options.record_history) return;
    s.history.push_back({epoch, perf, vperf, mu, gradient, trials, val_fail});
  };
  record(0, 0);

  bool function_tolerance_reached = false;
  bool parameter_tolerance_reached = false;
  int epoch = 0;
  TerminationType stop;
  std::string stop_message;
  for (;; ++epoch) {
    // Stopping rules in trainlm's order, checked before each epoch's step.
    if (perf <= options.goal) {
      stop = TerminationType::kGoalMet;
      stop_message = fmt::format("performance {:.6e} <= goal {:.6e}", perf, options.goal);
      break;
    }
    if (epoch == options.epochs) {
      stop = TerminationType::kMaxEpochs;
      stop_message = fmt::format("maximum of {} epochs reached", options.epochs);
      break;
    }
    if (gradient < options.min_grad) {
      stop = TerminationType::kMinGradient;
      stop_message =
          fmt::format("gradient norm {:.6e} < min_grad {:.6e}", gradient, options.min_grad);
      break;
    }
    if (mu > options.mu_max) {
      stop = TerminationType::kMaxMu;
      stop_message = fmt::format("mu {:.6e} > mu_max {:.6e}", mu, options.mu_max);
      break;
    }
    if (validation != nullptr && val_fail >= options.max_fail) {
      stop = TerminationType::kValidationStop;
      stop_message = fmt::format("validation MSE rose {} epochs in a row", val_fail);
      break;
    }
    if (function_tolerance_reached) {
      stop = TerminationType::kFunctionTolerance;
      stop_message = fmt::format("relative MSE decrease <= function_tolerance {:.6e}",
                                 options.function_tolerance);
      break;
    }
    if (parameter_tolerance_reached) {
      stop = TerminationType::kParameterTolerance;
      stop_message = fmt::format("relative step norm <= parameter_tolerance {:.6e}",
                                 options.parameter_tolerance);
      break;
    }

    // The damping matrix D is fixed within an epoch (it depends on J at the current point).
    if (options.damping == DampingType::kJacobianDiagonal) {
      diag = jj.diagonal().cwiseMax(options.min_diagonal).cwiseMin(options.max_diagonal);
    } else {
      diag.setOnes();
    }

    // Inner loop: raise μ until a step lowers the error, or μ passes mu_max.
    bool accepted = false;
    int trials = 0;
    double perf_trial = 0.0;
    while (mu <= options.mu_max) {
      ++trials;
      // Cholesky of the symmetrically equilibrated S(JᵀJ + μD)S, S = diag(A)^(-1/2): the same
      // step in exact arithmetic, but far less rounding when the columns of J differ by orders
      // of magnitude in scale (MGH10: ~1e10), which plain normal equations square.
      A = jj;
      A.diagonal() += mu * diag;
      scale = A.diagonal().cwiseSqrt().cwiseInverse();
      A = scale.asDiagonal() * A * scale.asDiagonal();
      llt.compute(A);
      bool ok = llt.info() == Eigen::Success && scale.allFinite();
      if (ok) {
        dw = -scale.cwiseProduct(llt.solve(scale.cwiseProduct(je)));
        ok = dw.allFinite();
      }
      if (ok && options.parameter_tolerance > 0 &&
          dw.norm() <= options.parameter_tolerance * (w->norm() + options.parameter_tolerance)) {
        parameter_tolerance_reached = true;
        break;
      }
      if (ok) {
        w_trial = *w + dw;
        ++s.num_residual_evaluations;
        ok = EvaluateChecked(f, w_trial, &r_trial, nullptr);
        if (ok) perf_trial = Mse(r_trial);
      }
      // Gain ratio ρ = actual / predicted decrease of ½‖e‖², with the predicted decrease of the
      // damped model L(0) − L(dw) = ½ dwᵀ(μ D dw − Jᵀe) (MNT 2004, eq. 3.14 with D).
      double rho = 0.0;
      if (ok) {
        const double actual = 0.5 * (r.squaredNorm() - r_trial.squaredNorm());
        const double predicted = 0.5 * dw.dot(mu * diag.cwiseProduct(dw) - je);
        rho = predicted > 0 ? actual / predicted : 0.0;
      }
      // trainlm's rule is the plain decrease test; ρ only matters when asked for.
      if (ok && perf_trial < perf &&
          (options.min_relative_decrease == 0 || rho > options.min_relative_decrease)) {
        accepted = true;
        if (options.mu_update == MuUpdateType::kFactors) {
          mu = std::max(mu * options.mu_dec, options.mu_min);
        } else {
          const double t = 2.0 * rho - 1.0;
          mu = std::max(mu * std::max(1.0 / 3.0, 1.0 - t * t * t), options.mu_min);
          nu = 2.0;
        }
        break;
      }
      if (options.mu_update == MuUpdateType::kFactors) {
        mu *= options.mu_inc;
      } else {
        mu *= nu;
        nu *= 2.0;
      }
    }

    if (accepted) {
      const double perf_old = perf;
      *w = w_trial;
      ++s.num_jacobian_evaluations;
      if (!EvaluateChecked(f, *w, &r, &J)) {
        // The residuals evaluated a moment ago; only the Jacobian can have failed.
        perf = perf_trial;
        record(epoch + 1, trials);
        ++epoch;
        stop = TerminationType::kFailure;
        stop_message = "the Jacobian could not be evaluated at an accepted point";
        break;
      }
      perf = Mse(r);
      gradient = normal_equations();
      if (options.function_tolerance > 0 &&
          perf_old - perf <= options.function_tolerance * perf_old) {
        function_tolerance_reached = true;
      }
      vperf = validation_mse(*w);
      // MATLAB's trackBestNetwork: a strictly better validation error resets the count, a worse
      // one increments it, an equal one leaves it alone.
      if (validation != nullptr) {
        if (vperf < best_vperf) {
          best_vperf = vperf;
          best_w = *w;
          best_epoch = epoch + 1;
          val_fail = 0;
        } else if (vperf > best_vperf) {
          ++val_fail;
        }
      }
    }
    // As in trainlm, an epoch whose trials all failed still counts; the next check stops on μ.
    record(epoch + 1, trials);
  }

  s.num_epochs = epoch;
  s.final_mu = mu;
  s.final_gradient_norm = gradient;
  s.final_performance = perf;
  if (validation != nullptr) {
    s.best_validation_performance = best_vperf;
    s.best_validation_epoch = best_epoch;
    if (options.return_best_validation_weights && best_epoch != epoch) {
      *w = best_w;
      ++s.num_residual_evaluations;
      s.final_performance = EvaluateChecked(f, *w, &r, nullptr) ? Mse(r) : kNaN;
    }
  }
  finish(stop, std::move(stop_message));
}

}  // namespace dynid::optim
