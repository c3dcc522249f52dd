// The residuals e = t − y of a feed-forward network over a set of samples, as a
// ResidualFunction for Levenberg–Marquardt (MATLAB trainlm's formulation, Hagan & Menhaj 1994):
// one residual per output per sample, row q·n_out + h for output h of sample q, and the
// Jacobian −∂y/∂w from ad::PerSampleJacobian in O(N·P) work.
#ifndef DYNID_OPTIM_FEED_FORWARD_RESIDUALS_H_
#define DYNID_OPTIM_FEED_FORWARD_RESIDUALS_H_

#include <cstdint>

#include <Eigen/Core>

#include "dynid/ad/jacobian.h"
#include "dynid/optim/least_squares_problem.h"

namespace dynid::optim {

class FeedForwardResiduals : public ResidualFunction {
 public:
  // `architecture` gives the layers and activations (its weights are not used: Evaluate takes
  // them from w, in ad::PackParameters order). X: n_in × N inputs, T: n_out × N targets; both
  // are referenced, not copied, and must outlive this object. Throws dynid::Error when the
  // shapes disagree.
  FeedForwardResiduals(ad::FeedForwardSpec<double> architecture, const Eigen::MatrixXd& X,
                       const Eigen::MatrixXd& T);

  int NumResiduals() const override;
  int NumParameters() const override;
  bool Evaluate(const Eigen::VectorXd& w, Eigen::VectorXd* residuals,
                Eigen::MatrixXd* jacobian) const override;

  // Bytes Levenberg–Marquardt needs for the N·n_out × P Jacobian and the two P × P matrices of
  // its normal equations, in double.
  static std::int64_t WorkspaceBytes(std::int64_t samples, std::int64_t outputs,
                                     std::int64_t parameters);

 private:
  // Scratch reused across calls (the solver calls Evaluate from one thread).
  mutable ad::FeedForwardSpec<double> spec_;
  mutable Eigen::MatrixXd outputs_;
  const Eigen::MatrixXd& X_;
  const Eigen::MatrixXd& T_;
};

}  // namespace dynid::optim

#endif  // DYNID_OPTIM_FEED_FORWARD_RESIDUALS_H_
