// The residual interface Levenberg–Marquardt works through. It knows nothing of networks or
// automatic differentiation: an MLP, a NIST model or a friction model all plug in the same way,
// in the spirit of ceres::CostFunction (one pure virtual Evaluate returning false on numerical
// failure).
#ifndef DYNID_OPTIM_LEAST_SQUARES_PROBLEM_H_
#define DYNID_OPTIM_LEAST_SQUARES_PROBLEM_H_

#include <Eigen/Core>

namespace dynid::optim {

// A vector of residuals e(w) in R^m over parameters w in R^n, with its Jacobian J = ∂e/∂w.
// For a network trained on targets t with outputs y, e = t − y over every output of every
// sample, so J = −∂y/∂w (Hagan & Menhaj 1994 use this sign).
// Implementations keep no per-call state the solver depends on; Evaluate is const.
class ResidualFunction {
 public:
  virtual ~ResidualFunction() = default;

  // m, the number of residuals (rows of the Jacobian).
  virtual int NumResiduals() const = 0;
  // n, the number of parameters (columns of the Jacobian).
  virtual int NumParameters() const = 0;

  // \param[in]  w          parameters (dim NumParameters()).
  // \param[out] residuals  e(w), already sized NumResiduals(); never null.
  // \param[out] jacobian   ∂e/∂w, already sized NumResiduals() x NumParameters(), or null when
  //                        only the residuals are wanted (trial steps).
  // Returns false on numerical failure (overflow, domain error); the solver then treats the
  // point as unacceptable. Non-finite residuals are also treated as failure by the solver.
  virtual bool Evaluate(const Eigen::VectorXd& w, Eigen::VectorXd* residuals,
                        Eigen::MatrixXd* jacobian) const = 0;
};

// What Solve works on: the training residuals and, optionally, validation residuals over the
// same parameters for MATLAB's early stopping (max_fail). Neither is owned.
struct LeastSquaresProblem {
  const ResidualFunction* residuals = nullptr;   // required
  const ResidualFunction* validation = nullptr;  // optional; only residuals are evaluated
};

}  // namespace dynid::optim

#endif  // DYNID_OPTIM_LEAST_SQUARES_PROBLEM_H_
