// Linear-in-parameters regressors of the hexapod study: ordinary least squares on the
// flattened input window, optionally on second-order polynomial features (the inputs, their
// squares and all pairwise products), with optional ridge regularisation. Fitted in closed
// form (double), not by gradient descent.
#ifndef DYNID_NN_LINEAR_MODEL_H_
#define DYNID_NN_LINEAR_MODEL_H_

#include <Eigen/Core>

#include <string>

namespace dynid::nn {

// Second-order polynomial features of x (n entries): [x_1..x_n, x_1², x_1x_2, .., x_1x_n,
// x_2², x_2x_3, .., x_n²]: n + n(n+1)/2 features, in this order (as scikit-learn's
// PolynomialFeatures(2, include_bias=False)).
int NumPolynomialFeatures(int n);
// Rows are samples: X is N × n, the result N × NumPolynomialFeatures(n).
Eigen::MatrixXd PolynomialFeatures(const Eigen::MatrixXd& X);

struct LinearModelOptions {
  bool polynomial = false;  // expand inputs to second-order features first
  double ridge = 0.0;       // λ ≥ 0 on the weights (never on the intercept)

  bool IsValid(std::string* error) const;
};

struct LinearModelSummary {
  int num_samples = 0;
  int num_features = 0;  // after polynomial expansion
  int rank = 0;          // numerical rank of the (centred) design matrix
  // |r_11| / |r_kk| of the column-pivoted QR of the system solved (ridge rows included),
  // k = rank: a lower bound of its 2-norm condition number. Above ~1e8 an unregularised fit
  // follows the noise.
  double condition = 0.0;
  double train_mse = 0.0;
};

// y = W f(x) + b, with f the identity or PolynomialFeatures.
class LinearModel {
 public:
  LinearModel() = default;
  // Least squares fit; X is N × n inputs, Y is N × m targets (rows are samples). Solved on
  // centred data by column-pivoting Householder QR (rank-revealing: collinear features get
  // minimum-norm-like zero weights instead of blowing up), with ridge as the augmented system
  // [X_c; √λ I] w = [Y_c; 0]. Throws dynid::Error on mismatched or empty input.
  LinearModelSummary Fit(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                         const LinearModelOptions& options);
  // N × m predictions.
  Eigen::MatrixXd Predict(const Eigen::MatrixXd& X) const;

  const Eigen::MatrixXd& W() const { return W_; }  // m × features
  const Eigen::VectorXd& b() const { return b_; }  // m
  bool polynomial() const { return polynomial_; }
  int num_inputs() const { return num_inputs_; }
  // Restores a fitted model (from a model file); throws on inconsistent shapes.
  void Set(int num_inputs, bool polynomial, Eigen::MatrixXd W, Eigen::VectorXd b);

 private:
  int num_inputs_ = 0;
  bool polynomial_ = false;
  Eigen::MatrixXd W_;
  Eigen::VectorXd b_;
};

}  // namespace dynid::nn

#endif  // DYNID_NN_LINEAR_MODEL_H_
