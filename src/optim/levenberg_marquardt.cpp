// Before any Eigen include (see the header).
#include "optim/avx512_warnings_internal.h"

#include "dynid/optim/levenberg_marquardt.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <Eigen/Cholesky>

#include "dynid/core/enum_names.h"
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
  return FromName(value, {DampingType::kIdentity, DampingType::kJacobianDiagonal},
                  DampingTypeToString, type);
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
  return FromName(value, {MuUpdateType::kFactors, MuUpdateType::kGainRatio}, MuUpdateTypeToString,
                  type);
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
  return FromName(value,
                  {TerminationType::kGoalMet, TerminationType::kMaxEpochs,
                   TerminationType::kMinGradient, TerminationType::kMaxMu,
                   TerminationType::kValidationStop, TerminationType::kFunctionTolerance,
                   TerminationType::kParameterTolerance, TerminationType::kFailure},
                  TerminationTypeToString, type);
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
    out += "  epoch           mse      val_mse        mu   gradient trials fails     time\n";
    for (const LevenbergMarquardtEpoch& e : history) {
      out += fmt::format("  {:5d} {:13.6e} {:12.5e} {:9.2e} {:10.3e} {:6d} {:5d} {:8.4f}\n",
                         e.epoch, e.performance, e.validation_performance, e.mu, e.gradient_norm,
                         e.num_trials, e.validation_failures, e.time_seconds);
    }
  }
  return out;
}

namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Throws on options, arguments or problem sizes the solver cannot run with.
void CheckArguments(const LevenbergMarquardtOptions& options, const LeastSquaresProblem& problem,
                    const Eigen::VectorXd* w, const LevenbergMarquardtSummary* summary) {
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
}

// One run of the solver: its state, its workspace (allocated once) and the named steps of an
// epoch. Minimize() is the loop over them, in the shape of Ceres's trust_region_minimizer.cc.
class Minimizer {
 public:
  Minimizer(const LevenbergMarquardtOptions& options, const LeastSquaresProblem& problem,
            Eigen::VectorXd* w, LevenbergMarquardtSummary* summary,
            std::chrono::steady_clock::time_point start_time)
      : options_(options),
        f_(*problem.residuals),
        validation_(problem.validation),
        w_(*w),
        s_(*summary),
        start_time_(start_time),
        r_(f_.NumResiduals()),
        r_trial_(f_.NumResiduals()),
        je_(f_.NumParameters()),
        dw_(f_.NumParameters()),
        w_trial_(f_.NumParameters()),
        diag_(f_.NumParameters()),
        scale_(f_.NumParameters()),
        J_(f_.NumResiduals(), f_.NumParameters()),
        jj_(f_.NumParameters(), f_.NumParameters()),
        A_(f_.NumParameters(), f_.NumParameters()),
        llt_(f_.NumParameters()),
        r_val_(validation_ != nullptr ? validation_->NumResiduals() : 0) {}

  void Minimize() {
    s_ = LevenbergMarquardtSummary();
    s_.has_validation = validation_ != nullptr;
    s_.best_validation_performance = kNaN;
    if (!EvaluateInitialPoint()) {
      Finish(TerminationType::kFailure,
             "the residuals or Jacobian could not be evaluated (or are not finite) at the "
             "initial point");
      return;
    }
    int epoch = 0;
    TerminationType stop = TerminationType::kFailure;
    std::string stop_message;
    for (;; ++epoch) {
      if (ShouldStop(epoch, &stop, &stop_message)) break;
      ComputeDampingDiagonal();
      int trials = 0;
      if (FindDecreasingStep(&trials) && !AcceptStep(epoch)) {
        // The residuals evaluated a moment ago; only the Jacobian can have failed.
        perf_ = perf_trial_;
        Record(epoch + 1, trials);
        ++epoch;
        stop = TerminationType::kFailure;
        stop_message = "the Jacobian could not be evaluated at an accepted point";
        break;
      }
      // As in trainlm, an epoch whose trials all failed still counts; the next check stops on μ.
      Record(epoch + 1, trials);
    }
    SummarizeFinalPoint(epoch);
    Finish(stop, std::move(stop_message));
  }

 private:
  // Residuals, Jacobian, normal equations and validation error at the starting point.
  bool EvaluateInitialPoint() {
    ++s_.num_jacobian_evaluations;
    if (!EvaluateChecked(f_, w_, &r_, &J_)) return false;
    perf_ = Mse(r_);
    gradient_ = FormNormalEquations();
    mu_ = options_.mu;
    vperf_ = ValidationMse(w_);
    best_w_ = w_;
    best_vperf_ = vperf_;
    s_.initial_performance = perf_;
    Record(0, 0);
    return true;
  }

  double ValidationMse(const Eigen::VectorXd& x) {
    if (validation_ == nullptr) return kNaN;
    // A failed validation evaluation counts as an infinitely bad validation error.
    return EvaluateChecked(*validation_, x, &r_val_, nullptr) ? Mse(r_val_) : kInf;
  }

  // Jᵀe, JᵀJ and ‖Jᵀe‖₂ at the current point.
  double FormNormalEquations() {
    je_.noalias() = J_.transpose() * r_;
    jj_.setZero();
    jj_.selfadjointView<Eigen::Lower>().rankUpdate(J_.transpose());
    jj_.triangularView<Eigen::StrictlyUpper>() = jj_.transpose();
    return je_.norm();
  }

  void Record(int epoch, int trials) {
    if (!options_.record_history) return;
    s_.history.push_back(
        {epoch, perf_, vperf_, mu_, gradient_, trials, val_fail_, SecondsSince(start_time_)});
  }

  // Stopping rules in trainlm's order and with its comparisons (perf <= goal, gradient <=
  // min_grad, mu >= mu_max, val_fail >= max_fail), checked before each epoch's step.
  bool ShouldStop(int epoch, TerminationType* type, std::string* message) const {
    auto stop = [&](TerminationType t, std::string text) {
      *type = t;
      *message = std::move(text);
      return true;
    };
    if (perf_ <= options_.goal) {
      return stop(TerminationType::kGoalMet,
                  fmt::format("performance {:.6e} <= goal {:.6e}", perf_, options_.goal));
    }
    if (epoch == options_.epochs) {
      return stop(TerminationType::kMaxEpochs,
                  fmt::format("maximum of {} epochs reached", options_.epochs));
    }
    if (gradient_ <= options_.min_grad) {
      return stop(
          TerminationType::kMinGradient,
          fmt::format("gradient norm {:.6e} <= min_grad {:.6e}", gradient_, options_.min_grad));
    }
    if (mu_ >= options_.mu_max) {
      return stop(TerminationType::kMaxMu,
                  fmt::format("mu {:.6e} >= mu_max {:.6e}", mu_, options_.mu_max));
    }
    if (validation_ != nullptr && val_fail_ >= options_.max_fail) {
      return stop(TerminationType::kValidationStop,
                  fmt::format("validation MSE rose {} epochs in a row", val_fail_));
    }
    if (function_tolerance_reached_) {
      return stop(TerminationType::kFunctionTolerance,
                  fmt::format("relative MSE decrease <= function_tolerance {:.6e}",
                              options_.function_tolerance));
    }
    if (parameter_tolerance_reached_) {
      return stop(TerminationType::kParameterTolerance,
                  fmt::format("relative step norm <= parameter_tolerance {:.6e}",
                              options_.parameter_tolerance));
    }
    return false;
  }

  // The damping matrix D is fixed within an epoch (it depends on J at the current point).
  void ComputeDampingDiagonal() {
    if (options_.damping == DampingType::kJacobianDiagonal) {
      diag_ = jj_.diagonal().cwiseMax(options_.min_diagonal).cwiseMin(options_.max_diagonal);
    } else {
      diag_.setOnes();
    }
  }

  // Inner loop: raise μ until a step lowers the error (true), or μ passes mu_max or the step
  // meets the parameter tolerance (false).
  bool FindDecreasingStep(int* trials) {
    while (mu_ <= options_.mu_max) {
      ++*trials;
      bool ok = SolveDampedStep();
      if (ok && options_.parameter_tolerance > 0 &&
          dw_.norm() <= options_.parameter_tolerance * (w_.norm() + options_.parameter_tolerance)) {
        parameter_tolerance_reached_ = true;
        return false;
      }
      if (ok) ok = EvaluateTrialPoint();
      const double rho = ok ? GainRatio() : 0.0;
      // trainlm's rule is the plain decrease test; ρ only matters when asked for.
      if (ok && perf_trial_ < perf_ &&
          (options_.min_relative_decrease == 0 || rho > options_.min_relative_decrease)) {
        DecreaseMu(rho);
        return true;
      }
      IncreaseMu();
    }
    return false;
  }

  // Cholesky of the symmetrically equilibrated S(JᵀJ + μD)S, S = diag(A)^(-1/2): the same step
  // in exact arithmetic, but far less rounding when the columns of J differ by orders of
  // magnitude in scale, which plain normal equations square. False if the step is not finite.
  bool SolveDampedStep() {
    A_ = jj_;
    A_.diagonal() += mu_ * diag_;
    scale_ = A_.diagonal().cwiseSqrt().cwiseInverse();
    A_ = scale_.asDiagonal() * A_ * scale_.asDiagonal();
    llt_.compute(A_);
    if (llt_.info() != Eigen::Success || !scale_.allFinite()) return false;
    dw_ = -scale_.cwiseProduct(llt_.solve(scale_.cwiseProduct(je_)));
    return dw_.allFinite();
  }

  bool EvaluateTrialPoint() {
    w_trial_ = w_ + dw_;
    ++s_.num_residual_evaluations;
    if (!EvaluateChecked(f_, w_trial_, &r_trial_, nullptr)) return false;
    perf_trial_ = Mse(r_trial_);
    return true;
  }

  // Gain ratio ρ = actual / predicted decrease of ½‖e‖², with the predicted decrease of the
  // damped model L(0) − L(dw) = ½ dwᵀ(μ D dw − Jᵀe) (MNT 2004, eq. 3.14 with D).
  double GainRatio() const {
    const double actual = 0.5 * (r_.squaredNorm() - r_trial_.squaredNorm());
    const double predicted = 0.5 * dw_.dot(mu_ * diag_.cwiseProduct(dw_) - je_);
    return predicted > 0 ? actual / predicted : 0.0;
  }

  void DecreaseMu(double rho) {
    if (options_.mu_update == MuUpdateType::kFactors) {
      mu_ = std::max(mu_ * options_.mu_dec, options_.mu_min);
    } else {
      const double t = 2.0 * rho - 1.0;
      mu_ = std::max(mu_ * std::max(1.0 / 3.0, 1.0 - t * t * t), options_.mu_min);
      nu_ = 2.0;
    }
  }

  void IncreaseMu() {
    if (options_.mu_update == MuUpdateType::kFactors) {
      mu_ *= options_.mu_inc;
    } else {
      mu_ *= nu_;
      nu_ *= 2.0;
    }
  }

  // Moves to the trial point and evaluates there; false if its Jacobian cannot be evaluated.
  bool AcceptStep(int epoch) {
    const double perf_old = perf_;
    w_ = w_trial_;
    ++s_.num_jacobian_evaluations;
    if (!EvaluateChecked(f_, w_, &r_, &J_)) return false;
    perf_ = Mse(r_);
    gradient_ = FormNormalEquations();
    if (options_.function_tolerance > 0 &&
        perf_old - perf_ <= options_.function_tolerance * perf_old) {
      function_tolerance_reached_ = true;
    }
    vperf_ = ValidationMse(w_);
    TrackBestValidation(epoch + 1);
    return true;
  }

  // MATLAB's trackBestNetwork: a strictly better validation error resets the count, a worse one
  // increments it, an equal one leaves it alone.
  void TrackBestValidation(int epoch) {
    if (validation_ == nullptr) return;
    if (vperf_ < best_vperf_) {
      best_vperf_ = vperf_;
      best_w_ = w_;
      best_epoch_ = epoch;
      val_fail_ = 0;
    } else if (vperf_ > best_vperf_) {
      ++val_fail_;
    }
  }

  void SummarizeFinalPoint(int epoch) {
    s_.num_epochs = epoch;
    s_.final_mu = mu_;
    s_.final_gradient_norm = gradient_;
    s_.final_performance = perf_;
    if (validation_ == nullptr) return;
    s_.best_validation_performance = best_vperf_;
    s_.best_validation_epoch = best_epoch_;
    if (options_.return_best_validation_weights && best_epoch_ != epoch) {
      w_ = best_w_;
      ++s_.num_residual_evaluations;
      s_.final_performance = EvaluateChecked(f_, w_, &r_, nullptr) ? Mse(r_) : kNaN;
    }
  }

  void Finish(TerminationType type, std::string message) {
    s_.termination_type = type;
    s_.message = std::move(message);
    s_.wall_time_seconds = SecondsSince(start_time_);
  }

  const LevenbergMarquardtOptions& options_;
  const ResidualFunction& f_;
  const ResidualFunction* validation_;
  Eigen::VectorXd& w_;
  LevenbergMarquardtSummary& s_;
  const std::chrono::steady_clock::time_point start_time_;

  // Workspace.
  Eigen::VectorXd r_, r_trial_, je_, dw_, w_trial_, diag_, scale_;
  Eigen::MatrixXd J_, jj_, A_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd r_val_;

  // State of the iteration.
  double perf_ = 0.0;
  double perf_trial_ = 0.0;
  double gradient_ = 0.0;
  double mu_ = 0.0;
  double nu_ = 2.0;  // gain-ratio rejection factor (Madsen, Nielsen & Tingleff 2004)
  double vperf_ = kNaN;
  Eigen::VectorXd best_w_;
  double best_vperf_ = kNaN;
  int best_epoch_ = 0;
  int val_fail_ = 0;
  bool function_tolerance_reached_ = false;
  bool parameter_tolerance_reached_ = false;
};

}  // namespace

void Solve(const LevenbergMarquardtOptions& options, const LeastSquaresProblem& problem,
           Eigen::VectorXd* w, LevenbergMarquardtSummary* summary) {
  const auto start_time = std::chrono::steady_clock::now();
  CheckArguments(options, problem, w, summary);
  Minimizer(options, problem, w, summary, start_time).Minimize();
}

}  // namespace dynid::optim
