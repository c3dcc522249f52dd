// The workspace of the rigid-body algorithms (Pinocchio's DataTpl): every result and every
// intermediate quantity, allocated once for a model so that repeated calls allocate nothing.
// One DataTpl per thread; a model may be shared.
#ifndef DYNID_RBD_DATA_H_
#define DYNID_RBD_DATA_H_

#include "dynid/rbd/eigen.h"

#include <vector>

#include "dynid/rbd/model.h"
#include "dynid/rbd/spatial.h"

namespace dynid::rbd {

template <typename Scalar>
struct DataTpl {
  using Vector6 = Vector6T<Scalar>;
  using VectorX = VectorXT<Scalar>;
  using MatrixX = MatrixXT<Scalar>;
  using BodyRegressor = Eigen::Matrix<Scalar, 6, 10>;

  explicit DataTpl(const ModelTpl<Scalar>& model);

  int nq = 0;
  // Per body i (all in body-i coordinates):
  std::vector<TransformTpl<Scalar>> X;  // ^iX_{λ(i)} at the last q
  // Constants of revolute joint i, so that E_i(q) = E0 − sin q E1 + (1 − cos q) E2 costs no
  // matrix product: E0 = R_pᵀ, E1 = S(a) R_pᵀ, E2 = S(a)² R_pᵀ (R_p the placement, a the axis).
  std::vector<Matrix3T<Scalar>> E0, E1, E2;
  std::vector<Vector6> S;                     // motion subspace of joint i
  std::vector<Vector6> v, a, f;               // velocity, acceleration (incl. −gravity), force
  std::vector<Vector6> vr, ar;                // reference velocity/acceleration (Coriolis matrix)
  std::vector<SpatialInertiaTpl<Scalar>> Ic;  // composite inertias (CRBA)
  std::vector<BodyRegressor> A;               // body regressors: f_i = A_i π_i
  std::vector<PoseTpl<Scalar>> oMi;           // body poses in the base frame (ForwardKinematics)
  PoseTpl<Scalar> oMtip;                      // tip pose in the base frame (ForwardKinematics)

  VectorX tau;                // Rnea
  VectorX g;                  // GravityTorque
  VectorX nle;                // NonLinearEffects: C(q, q̇) q̇ + g(q)
  VectorX qdd;                // ForwardDynamics
  VectorX rhs;                // scratch
  MatrixX M;                  // MassMatrix (both triangles filled)
  MatrixX C;                  // CoriolisMatrix
  MatrixX Y;                  // InertialRegressor (nq × 10 nq)
  Eigen::LDLT<MatrixX> ldlt;  // of M (ForwardDynamics)
};

using Data = DataTpl<double>;

template <typename Scalar>
DataTpl<Scalar>::DataTpl(const ModelTpl<Scalar>& model)
    : nq(model.nq()),
      X(static_cast<size_t>(nq)),
      E0(static_cast<size_t>(nq)),
      E1(static_cast<size_t>(nq)),
      E2(static_cast<size_t>(nq)),
      S(static_cast<size_t>(nq), Vector6::Zero()),
      v(static_cast<size_t>(nq), Vector6::Zero()),
      a(static_cast<size_t>(nq), Vector6::Zero()),
      f(static_cast<size_t>(nq), Vector6::Zero()),
      vr(static_cast<size_t>(nq), Vector6::Zero()),
      ar(static_cast<size_t>(nq), Vector6::Zero()),
      Ic(static_cast<size_t>(nq)),
      A(static_cast<size_t>(nq), BodyRegressor::Zero()),
      oMi(static_cast<size_t>(nq)),
      tau(VectorX::Zero(nq)),
      g(VectorX::Zero(nq)),
      nle(VectorX::Zero(nq)),
      qdd(VectorX::Zero(nq)),
      rhs(VectorX::Zero(nq)),
      M(MatrixX::Zero(nq, nq)),
      C(MatrixX::Zero(nq, nq)),
      Y(MatrixX::Zero(nq, 10 * nq)),
      ldlt(nq) {
  for (int i = 0; i < nq; ++i) {
    const auto& body = model.body(i);
    Vector6 s = Vector6::Zero();
    if (body.type == JointType::kPrismatic) {
      s.template tail<3>() = body.axis;
    } else {
      s.template head<3>() = body.axis;
    }
    S[static_cast<size_t>(i)] = s;
    const Matrix3T<Scalar> skew = Skew<Scalar>(body.axis);
    E0[static_cast<size_t>(i)] = body.placement.R.transpose();
    E1[static_cast<size_t>(i)] = skew * E0[static_cast<size_t>(i)];
    E2[static_cast<size_t>(i)] = skew * E1[static_cast<size_t>(i)];
  }
}

extern template struct DataTpl<double>;

}  // namespace dynid::rbd

#endif  // DYNID_RBD_DATA_H_
