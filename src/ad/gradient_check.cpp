#include "dynid/ad/gradient_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dynid/core/error.h"

namespace dynid::ad {

bool GradientCheckOptions::IsValid(std::string* error) const {
  if (!(relative_step > 0.0)) {
    *error = "relative_step must be positive";
    return false;
  }
  if (!(error_floor > 0.0)) {
    *error = "error_floor must be positive";
    return false;
  }
  if (!(tolerance >= 0.0)) {
    *error = "tolerance must be non-negative";
    return false;
  }
  return true;
}

std::string GradientCheckSummary::BriefReport() const {
  char buffer[256];
  // Truncation at 255 characters is acceptable for a report line; the return value says only that.
  static_cast<void>(
      std::snprintf(buffer, sizeof(buffer),
                    "%s: max error %.3g over %d entries at input %d (%d, %d): analytic %.17g, "
                    "numeric %.17g",
                    passed ? "passed" : "FAILED", max_error, num_entries, worst_input, worst_row,
                    worst_col, worst_analytic, worst_numeric));
  return buffer;
}

namespace {

double Evaluate(const GradientCheckFunction& f, const std::vector<Eigen::MatrixXd>& inputs,
                Tape<double>* tape, std::vector<Var<double>>* vars) {
  NoGradGuard no_grad;
  tape->Reset();
  vars->clear();
  vars->reserve(inputs.size());
  for (const Eigen::MatrixXd& x : inputs) vars->push_back(tape->Constant(x));
  const Var<double> y = f(*tape, *vars);
  if (y.rows() != 1 || y.cols() != 1) {
    throw Error("CheckGradients: the function must return a 1x1 value, got " +
                std::to_string(y.rows()) + "x" + std::to_string(y.cols()));
  }
  return y.value()(0, 0);
}

}  // namespace

GradientCheckSummary CheckGradients(const GradientCheckFunction& f,
                                    const std::vector<Eigen::MatrixXd>& inputs,
                                    const GradientCheckOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("CheckGradients: invalid options: " + error);

  // Analytic gradients.
  Tape<double> tape;
  std::vector<Var<double>> vars;
  vars.reserve(inputs.size());
  for (const Eigen::MatrixXd& x : inputs) vars.push_back(tape.Variable(x));
  const Var<double> y = f(tape, vars);
  if (y.rows() != 1 || y.cols() != 1) {
    throw Error("CheckGradients: the function must return a 1x1 value, got " +
                std::to_string(y.rows()) + "x" + std::to_string(y.cols()));
  }
  tape.Backward(y);
  std::vector<Eigen::MatrixXd> analytic;
  analytic.reserve(vars.size());
  for (const Var<double>& v : vars) analytic.emplace_back(tape.grad(v));

  GradientCheckSummary summary;
  std::vector<Eigen::MatrixXd> perturbed = inputs;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    for (Eigen::Index c = 0; c < inputs[i].cols(); ++c) {
      for (Eigen::Index r = 0; r < inputs[i].rows(); ++r) {
        const double x = inputs[i](r, c);
        const double h = options.relative_step * std::max(1.0, std::abs(x));
        perturbed[i](r, c) = x + h;
        const double f_plus = Evaluate(f, perturbed, &tape, &vars);
        perturbed[i](r, c) = x - h;
        const double f_minus = Evaluate(f, perturbed, &tape, &vars);
        perturbed[i](r, c) = x;
        const double numeric = (f_plus - f_minus) / (2.0 * h);
        const double a = analytic[i](r, c);
        const double err =
            std::abs(a - numeric) / std::max({options.error_floor, std::abs(a), std::abs(numeric)});
        ++summary.num_entries;
        if (summary.worst_input < 0 || err > summary.max_error || std::isnan(err)) {
          summary.max_error = std::isnan(err) ? INFINITY : err;
          summary.worst_input = static_cast<int>(i);
          summary.worst_row = static_cast<int>(r);
          summary.worst_col = static_cast<int>(c);
          summary.worst_analytic = a;
          summary.worst_numeric = numeric;
        }
      }
    }
  }
  summary.passed = summary.max_error <= options.tolerance;
  return summary;
}

}  // namespace dynid::ad
