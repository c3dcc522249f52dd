// Joint torques along a recorded trajectory (samples in rows), for evaluation against measured
// torques: with the model's own inertias (RNEA), or with a full parameter vector of a
// regressor layout (identified inertias, friction, springs).
#ifndef DYNID_RBD_TORQUES_H_
#define DYNID_RBD_TORQUES_H_

#include "dynid/rbd/eigen.h"

#include "dynid/rbd/model.h"
#include "dynid/rbd/regressor.h"

namespace dynid::rbd {

// τ (N × nq) by RNEA for q, q̇, q̈ (N × nq each). Throws dynid::Error on a shape mismatch.
Eigen::MatrixXd TrajectoryTorques(const Model& model, const Eigen::MatrixXd& q,
                                  const Eigen::MatrixXd& qd, const Eigen::MatrixXd& qdd);

// τ = Y(q, q̇, q̈) π per sample, π of dim layout.num_parameters(). Throws dynid::Error on a
// shape mismatch.
Eigen::MatrixXd TrajectoryTorques(const Model& model, const RegressorLayout& layout,
                                  const Eigen::VectorXd& pi, const Eigen::MatrixXd& q,
                                  const Eigen::MatrixXd& qd, const Eigen::MatrixXd& qdd);

}  // namespace dynid::rbd

#endif  // DYNID_RBD_TORQUES_H_
