// Gradient checking for tape functions: analytic (reverse-mode) gradients against central
// differences, in double, in the spirit of Ceres' GradientChecker and PyTorch's gradcheck.
// Every op, fused cell and loss of the engine is tested with it; layers built on `ad` can
// ship the same check.
#ifndef DYNID_AD_GRADIENT_CHECK_H_
#define DYNID_AD_GRADIENT_CHECK_H_

#include <functional>
#include <string>
#include <vector>

#include "dynid/ad/tape.h"  // first: it includes Eigen with the GCC 12 workaround

namespace dynid::ad {

struct GradientCheckOptions {
  // Central-difference step h = relative_step * max(1, |x|) (eps^(1/3) ~ 6e-6 balances the
  // O(h^2) truncation against the O(eps/h) rounding error).
  double relative_step = 1e-5;
  // An entry's error is |analytic - numeric| / max(error_floor, |analytic|, |numeric|):
  // relative for gradients larger than error_floor, absolute below it.
  double error_floor = 1.0;
  // The check passes when the worst error is at most this.
  double tolerance = 1e-6;

  bool IsValid(std::string* error) const;
};

struct GradientCheckSummary {
  bool passed = false;
  double max_error = 0.0;  // worst entry, defined as in GradientCheckOptions::error_floor
  int worst_input = -1;    // which input matrix, and where in it
  int worst_row = -1;
  int worst_col = -1;
  double worst_analytic = 0.0;
  double worst_numeric = 0.0;
  int num_entries = 0;  // entries compared

  // One line: "passed: max error 3.1e-10 at input 1 (2, 0): analytic ..., numeric ...".
  std::string BriefReport() const;
};

// Builds a 1x1 output on `tape` from variables holding the inputs. Must be deterministic
// and must not depend on grad mode (it is called under NoGradGuard for the differences).
using GradientCheckFunction =
    std::function<Var<double>(Tape<double>& tape, const std::vector<Var<double>>& inputs)>;

// Compares d f / d inputs[i] from Tape::Backward with central differences of f, entry by
// entry. Throws dynid::Error when options are invalid or f's output is not 1x1.
GradientCheckSummary CheckGradients(const GradientCheckFunction& f,
                                    const std::vector<Eigen::MatrixXd>& inputs,
                                    const GradientCheckOptions& options = GradientCheckOptions());

}  // namespace dynid::ad

#endif  // DYNID_AD_GRADIENT_CHECK_H_
