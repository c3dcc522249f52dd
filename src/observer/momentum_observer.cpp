#include "dynid/observer/momentum_observer.h"

#include <fmt/format.h>

#include <cmath>

#include "dynid/core/error.h"

namespace dynid::observer {
namespace {

Eigen::VectorXd Broadcast(const Eigen::VectorXd& v, int dof) {
  return v.size() == 1 ? Eigen::VectorXd::Constant(dof, v(0)) : v;
}

}  // namespace

bool MomentumObserverOptions::IsValid(int dof, std::string* error) const {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    *error = fmt::format("observer dt must be positive, got {}", dt);
    return false;
  }
  if (gain.size() != 1 && gain.size() != dof) {
    *error = fmt::format("observer gain has {} entries, the model has {} joints", gain.size(), dof);
    return false;
  }
  for (Eigen::Index j = 0; j < gain.size(); ++j) {
    if (!(gain(j) > 0.0) || !(gain(j) * dt < 1.0)) {
      *error = fmt::format("observer gain {} is {}: need 0 < K_O and K_O·dt < 1 (dt = {})", j,
                           gain(j), dt);
      return false;
    }
  }
  if (threshold.size() != 0 && threshold.size() != 1 && threshold.size() != dof) {
    *error = fmt::format("observer threshold has {} entries, the model has {} joints",
                         threshold.size(), dof);
    return false;
  }
  for (Eigen::Index j = 0; j < threshold.size(); ++j) {
    if (!(threshold(j) > 0.0)) {
      *error = fmt::format("observer threshold {} is {} (must be positive)", j, threshold(j));
      return false;
    }
  }
  return true;
}

MomentumObserver::MomentumObserver(const DynamicsModel& model,
                                   const MomentumObserverOptions& options)
    : model_(model), dt_(options.dt) {
  std::string error;
  if (!options.IsValid(model.dof(), &error)) throw Error(error);
  const int n = model.dof();
  gain_ = Broadcast(options.gain, n);
  if (options.threshold.size() > 0) threshold_ = Broadcast(options.threshold, n);
  Reset();
}

void MomentumObserver::Reset() {
  const int n = model_.dof();
  k_ = 0;
  contact_sample_ = -1;
  contact_joint_ = -1;
  p0_.setZero(n);
  S_.setZero(n);
  r_.setZero(n);
  q_prev_.setZero(n);
  qd_prev_.setZero(n);
  tau_prev_.setZero(n);
  M_.setZero(n, n);
  C_.setZero(n, n);
  g_.setZero(n);
  tau_f_.setZero(n);
  p_.setZero(n);
}

const Eigen::VectorXd& MomentumObserver::Update(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                                const Eigen::VectorXd& tau) {
  const int n = model_.dof();
  if (q.size() != n || qd.size() != n || tau.size() != n) {
    throw Error(
        fmt::format("observer: sample {} has q, qd, tau of sizes {}, {}, {}; the model has "
                    "{} joints",
                    k_, q.size(), qd.size(), tau.size(), n));
  }
  model_.MassMatrix(q, &M_);
  p_.noalias() = M_ * qd;
  if (k_ == 0) {
    p0_ = p_;
  } else {
    // Integrate with the previous sample's values (explicit Euler, as the reference does).
    model_.Coriolis(q_prev_, qd_prev_, &C_);
    model_.Gravity(q_prev_, &g_);
    model_.Friction(q_prev_, qd_prev_, &tau_f_);
    S_ += dt_ * (tau_prev_ + C_.transpose() * qd_prev_ - g_ - tau_f_ + r_);
    r_ = gain_.cwiseProduct(p_ - p0_ - S_);
    if (contact_sample_ < 0 && threshold_.size() > 0) {
      for (int j = 0; j < n; ++j) {
        if (std::abs(r_(j)) > threshold_(j)) {
          contact_sample_ = k_;
          contact_joint_ = j;
          break;
        }
      }
    }
  }
  q_prev_ = q;
  qd_prev_ = qd;
  tau_prev_ = tau;
  ++k_;
  return r_;
}

ObserverRun RunMomentumObserver(const DynamicsModel& model, const MomentumObserverOptions& options,
                                const Eigen::MatrixXd& q, const Eigen::MatrixXd& qd,
                                const Eigen::MatrixXd& tau) {
  const int n = model.dof();
  if (q.cols() != n || qd.cols() != n || tau.cols() != n || qd.rows() != q.rows() ||
      tau.rows() != q.rows()) {
    throw Error(fmt::format("observer: q is {}×{}, qd {}×{}, tau {}×{}; need samples × {} each",
                            q.rows(), q.cols(), qd.rows(), qd.cols(), tau.rows(), tau.cols(), n));
  }
  MomentumObserver observer(model, options);
  ObserverRun run;
  run.r.resize(q.rows(), n);
  for (Eigen::Index k = 0; k < q.rows(); ++k) {
    run.r.row(k) =
        observer.Update(q.row(k).transpose(), qd.row(k).transpose(), tau.row(k).transpose())
            .transpose();
  }
  run.contact_sample = observer.contact_sample();
  run.contact = run.contact_sample >= 0;
  run.contact_joint = observer.contact_joint();
  run.contact_time = run.contact ? static_cast<double>(run.contact_sample) * options.dt : 0.0;
  return run;
}

}  // namespace dynid::observer
