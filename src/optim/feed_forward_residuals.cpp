#include "dynid/optim/feed_forward_residuals.h"

#include <fmt/format.h>

#include <limits>
#include <utility>

#include "dynid/core/error.h"

namespace dynid::optim {

FeedForwardResiduals::FeedForwardResiduals(ad::FeedForwardSpec<double> architecture,
                                           const Eigen::MatrixXd& X, const Eigen::MatrixXd& T)
    : spec_(std::move(architecture)), X_(X), T_(T) {
  std::string error;
  if (!spec_.IsValid(&error)) throw Error("feed-forward residuals: " + error);
  if (X.rows() != spec_.num_inputs() || T.rows() != spec_.num_outputs() || X.cols() != T.cols()) {
    throw Error(fmt::format(
        "feed-forward residuals: inputs {}x{} and targets {}x{} do not fit a network of {} "
        "inputs and {} outputs",
        X.rows(), X.cols(), T.rows(), T.cols(), spec_.num_inputs(), spec_.num_outputs()));
  }
  if (static_cast<std::int64_t>(T.size()) > std::numeric_limits<int>::max()) {
    throw Error("feed-forward residuals: more than 2^31 residuals");
  }
}

int FeedForwardResiduals::NumResiduals() const { return static_cast<int>(T_.size()); }

int FeedForwardResiduals::NumParameters() const { return static_cast<int>(spec_.num_parameters()); }

bool FeedForwardResiduals::Evaluate(const Eigen::VectorXd& w, Eigen::VectorXd* residuals,
                                    Eigen::MatrixXd* jacobian) const {
  ad::UnpackParameters(w, &spec_);
  if (jacobian != nullptr) {
    ad::PerSampleJacobian(spec_, X_, &outputs_, jacobian);
    *jacobian *= -1.0;  // e = t − y
  } else {
    outputs_ = ad::FeedForward(spec_, X_);
  }
  // n_out × N column-major: entry (h, q) is element q·n_out + h.
  *residuals = (T_ - outputs_).reshaped();
  return true;
}

std::int64_t FeedForwardResiduals::WorkspaceBytes(std::int64_t samples, std::int64_t outputs,
                                                  std::int64_t parameters) {
  // In double: 4e6 weights would overflow int64 as P² bytes long before memory runs out.
  const auto p = static_cast<double>(parameters);
  const double bytes =
      (static_cast<double>(samples) * static_cast<double>(outputs) * p + 2.0 * p * p) *
      static_cast<double>(sizeof(double));
  return bytes >= 9e18 ? std::numeric_limits<std::int64_t>::max()
                       : static_cast<std::int64_t>(bytes);
}

}  // namespace dynid::optim
