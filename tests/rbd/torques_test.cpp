#include "dynid/rbd/torques.h"

#include <gtest/gtest.h>

#include "dynid/core/error.h"
#include "dynid/rbd/algorithms.h"
#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using testing::BaxterLeftArm;

TEST(TorquesTest, RneaAndRegressorPathsAgreeSampleBySample) {
  const Model& model = BaxterLeftArm();
  testing::RandomStates random(83);
  const int n = 20;
  Eigen::MatrixXd q(n, 7), qd(n, 7), qdd(n, 7);
  for (int k = 0; k < n; ++k) {
    q.row(k) = random.Position(model).transpose();
    qd.row(k) = random.Uniform(7, 1.0).transpose();
    qdd.row(k) = random.Uniform(7, 2.0).transpose();
  }
  const Eigen::MatrixXd tau = TrajectoryTorques(model, q, qd, qdd);
  Data data(model);
  const Eigen::VectorXd q5 = q.row(5).transpose(), qd5 = qd.row(5).transpose(),
                        qdd5 = qdd.row(5).transpose();
  EXPECT_EQ(tau.row(5).transpose(), Rnea(model, data, q5, qd5, qdd5));
  RegressorOptions options;
  options.viscous = true;
  const RegressorLayout layout(model, options);
  Eigen::VectorXd pi = DefaultParameters(model, layout);
  EXPECT_LT((TrajectoryTorques(model, layout, pi, q, qd, qdd) - tau).cwiseAbs().maxCoeff(), 1e-11);
  pi.tail(7).setConstant(0.5);  // f_v = 0.5 Nm s/rad on every joint
  EXPECT_LT(
      (TrajectoryTorques(model, layout, pi, q, qd, qdd) - (tau + 0.5 * qd)).cwiseAbs().maxCoeff(),
      1e-11);
}

TEST(TorquesTest, ShapesAreChecked) {
  const Model& model = BaxterLeftArm();
  const Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4, 7), b = Eigen::MatrixXd::Zero(3, 7);
  try {
    TrajectoryTorques(model, a, b, a);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "trajectory shapes q 4 × 7, qd 3 × 7, qdd 4 × 7 do not match N × 7 joints");
  }
}

}  // namespace
}  // namespace dynid::rbd
