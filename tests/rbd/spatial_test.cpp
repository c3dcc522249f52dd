#include "dynid/rbd/spatial.h"

#include <gtest/gtest.h>

#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using testing::RandomStates;

// Featherstone (2008) eq. 2.24: ^BX_A = [E 0; −E S(r) E], and the force transform ^BX_A^* =
// [E −E S(r); 0 E], whose transpose maps forces from B back to A.
Matrix6T<double> MotionMatrix(const TransformTpl<double>& X) {
  Matrix6T<double> out = Matrix6T<double>::Zero();
  out.topLeftCorner<3, 3>() = X.E;
  out.bottomLeftCorner<3, 3>() = -X.E * Skew<double>(X.r);
  out.bottomRightCorner<3, 3>() = X.E;
  return out;
}

TransformTpl<double> RandomTransform(RandomStates& random) {
  const Eigen::VectorXd x = random.Uniform(6, 2.0);
  return TransformTpl<double>::FromPose({RotationFromRpy(x[0], x[1], x[2]), x.tail<3>()});
}

TEST(SpatialTest, TransformsMatchTheirSixBySixMatrices) {
  RandomStates random(61);
  const TransformTpl<double> X = RandomTransform(random);
  const Vector6T<double> m = random.Uniform(6, 1.0), f = random.Uniform(6, 1.0);
  EXPECT_LT((X.ApplyMotion(m) - MotionMatrix(X) * m).norm(), 1e-14);
  // Xᵀ f is the dual: (X m)ᵀ f = mᵀ (Xᵀ f).
  EXPECT_LT((X.ApplyTransposeForce(f) - MotionMatrix(X).transpose() * f).norm(), 1e-14);
  Eigen::Matrix<double, 6, 10> F = Eigen::Matrix<double, 6, 10>::Random();
  EXPECT_LT((X.ApplyTransposeForce<10>(F) - MotionMatrix(X).transpose() * F).norm(), 1e-13);
}

TEST(SpatialTest, CrossProductsMatchTheirMatrices) {
  RandomStates random(67);
  const Vector6T<double> v = random.Uniform(6, 1.0), m = random.Uniform(6, 1.0);
  Matrix6T<double> vx = Matrix6T<double>::Zero();  // Featherstone eq. 2.31
  vx.topLeftCorner<3, 3>() = Skew<double>(v.head<3>());
  vx.bottomLeftCorner<3, 3>() = Skew<double>(v.tail<3>());
  vx.bottomRightCorner<3, 3>() = Skew<double>(v.head<3>());
  EXPECT_LT((CrossMotion<double>(v, m) - vx * m).norm(), 1e-15);
  EXPECT_LT((CrossForce<double>(v, m) + vx.transpose() * m).norm(), 1e-15);  // v×* = −(v×)ᵀ
}

TEST(SpatialTest, InertiaAboutAnotherFrameIsXTransposeIX) {
  RandomStates random(71);
  Eigen::Matrix3d I_c;
  I_c << 0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25;
  const auto I = SpatialInertiaTpl<double>::FromCom(2.5, Eigen::Vector3d(0.1, -0.2, 0.3), I_c);
  const TransformTpl<double> X = RandomTransform(random);
  const Matrix6T<double> expected = MotionMatrix(X).transpose() * I.Matrix() * MotionMatrix(X);
  EXPECT_LT((I.ExpressedIn(X).Matrix() - expected).norm(), 1e-13);
  // Parallel axis: Ī = I_c + m (|c|² 1 − c cᵀ).
  const Eigen::Vector3d c(0.1, -0.2, 0.3);
  EXPECT_LT(
      (I.I - (I_c + 2.5 * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose())))
          .norm(),
      1e-15);
  EXPECT_LT((I.ComInertia() - I_c).norm(), 1e-15);
  EXPECT_LT(
      (SpatialInertiaTpl<double>::FromParameters(I.ToParameters()).Matrix() - I.Matrix()).norm(),
      1e-15);
  const Vector6T<double> v = random.Uniform(6, 1.0);
  EXPECT_LT((I * v - I.Matrix() * v).norm(), 1e-15);
}

TEST(SpatialTest, AxisAngleAndPoses) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  EXPECT_TRUE(AxisAngleRotation<double>(axis, 0.7).isApprox(
      Eigen::AngleAxisd(0.7, axis).toRotationMatrix(), 1e-15));
  const PoseTpl<double> a{RotationFromRpy(0.1, 0.2, 0.3), Eigen::Vector3d(1, 2, 3)};
  const PoseTpl<double> identity = a * a.Inverse();
  EXPECT_TRUE(identity.R.isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  EXPECT_LT(identity.p.norm(), 1e-15);
}

}  // namespace
}  // namespace dynid::rbd
