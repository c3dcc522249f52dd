// Template definitions of regressor.h (included by it only).
#ifndef DYNID_RBD_REGRESSOR_INL_H_
#define DYNID_RBD_REGRESSOR_INL_H_

#include <cmath>
#include <string>

#include "dynid/core/error.h"

namespace dynid::rbd {

template <typename Scalar>
Eigen::Matrix<Scalar, 6, 10> BodyRegressor(const Vector6T<Scalar>& v, const Vector6T<Scalar>& a) {
  // With ω, v_l, α, a_l the angular/linear parts and ι = [Ixx Ixy Iyy Ixz Iyz Izz]:
  //   n = [Ī α + ω × Ī ω] + h × (a_l + ω × v_l)
  //   f = m (a_l + ω × v_l) + (S(α) + S(ω)²) h
  const Vector3T<Scalar> w = v.template head<3>();
  const Vector3T<Scalar> vl = v.template tail<3>();
  const Vector3T<Scalar> al = a.template head<3>();
  const Vector3T<Scalar> ll = Vector3T<Scalar>(a.template tail<3>()) + w.cross(vl);
  const Matrix3T<Scalar> sw = Skew(w);
  // L(x) ι = Ī x.
  auto inertia_map = [](const Vector3T<Scalar>& x) {
    Eigen::Matrix<Scalar, 3, 6> l;
    const Scalar z(0);
    l << x.x(), x.y(), z, x.z(), z, z,  //
        z, x.x(), x.y(), z, x.z(), z,   //
        z, z, z, x.x(), x.y(), x.z();
    return l;
  };
  Eigen::Matrix<Scalar, 6, 10> A;
  A.template block<3, 1>(0, 0).setZero();
  A.template block<3, 1>(3, 0) = ll;
  A.template block<3, 3>(0, 1) = -Skew(ll);
  A.template block<3, 3>(3, 1) = Skew(al) + sw * sw;
  A.template block<3, 6>(0, 4) = inertia_map(al) + sw * inertia_map(w);
  A.template block<3, 6>(3, 4).setZero();
  return A;
}

template <typename Scalar>
const MatrixXT<Scalar>& InertialRegressor(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                          const ConstVectorRef<Scalar>& q,
                                          const ConstVectorRef<Scalar>& qd,
                                          const ConstVectorRef<Scalar>& qdd) {
  CheckJointVectorSize("q", q.size(), model.nq());
  CheckJointVectorSize("qd", qd.size(), model.nq());
  CheckJointVectorSize("qdd", qdd.size(), model.nq());
  internal::UpdateJointTransforms(model, data, q);
  const int n = model.nq();
  const Vector6T<Scalar> a0 = internal::BaseAcceleration(model);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    const auto& X = data.X[k];
    const Vector6T<Scalar> vj = data.S[k] * qd[i];
    data.v[k] = (i == 0) ? vj : Vector6T<Scalar>(X.ApplyMotion(data.v[k - 1]) + vj);
    data.a[k] = X.ApplyMotion(i == 0 ? a0 : data.a[k - 1]) + CrossMotion(data.v[k], vj) +
                data.S[k] * qdd[i];
    data.A[k] = BodyRegressor<Scalar>(data.v[k], data.a[k]);
  }
  // Torque j collects S_jᵀ ^jX_iᵀ A_i from every body i ≥ j; the blocks i < j stay zero.
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<Scalar, 6, 10> F = data.A[static_cast<size_t>(i)];
    data.Y.template block<1, 10>(i, 10 * i) = data.S[static_cast<size_t>(i)].transpose() * F;
    for (int j = i; j > 0; --j) {
      F = data.X[static_cast<size_t>(j)].ApplyTransposeForce(F);
      data.Y.template block<1, 10>(j - 1, 10 * i) =
          data.S[static_cast<size_t>(j - 1)].transpose() * F;
    }
  }
  return data.Y;
}

template <typename Scalar>
void Regressor(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data, const RegressorLayout& layout,
               const ConstVectorRef<Scalar>& q, const ConstVectorRef<Scalar>& qd,
               const ConstVectorRef<Scalar>& qdd, MatrixRef<Scalar> Y) {
  using std::abs;
  using std::exp;
  using std::pow;
  const int n = model.nq();
  if (layout.num_joints() != n) {
    throw Error{"regressor layout has " + std::to_string(layout.num_joints()) +
                " joints, the model has " + std::to_string(n) +
                " joints"};  // braces: Error(dependent) reads as a C-style cast
  }
  if (Y.rows() != n || Y.cols() != layout.num_parameters()) {
    throw Error("regressor matrix is " + std::to_string(Y.rows()) + " × " +
                std::to_string(Y.cols()) + ", the layout needs " + std::to_string(n) + " × " +
                std::to_string(layout.num_parameters()));
  }
  InertialRegressor(model, data, q, qd, qdd);
  Y.leftCols(10 * n) = data.Y;
  Y.rightCols(layout.num_parameters() - 10 * n).setZero();
  const RegressorOptions& options = layout.options();
  const int per_joint = layout.friction_columns_per_joint();
  for (int j = 0; j < n; ++j) {
    int col = 10 * n + j * per_joint;
    const Scalar sign =
        qd[j] > static_cast<Scalar>(0)
            ? static_cast<Scalar>(1)
            : (qd[j] < static_cast<Scalar>(0) ? static_cast<Scalar>(-1) : static_cast<Scalar>(0));
    if (options.coulomb) Y(j, col++) = sign;
    if (options.viscous) Y(j, col++) = qd[j];
    if (options.offset) Y(j, col++) = static_cast<Scalar>(1);
    if (options.stribeck) {
      const Scalar x = abs(qd[j] / static_cast<Scalar>(options.stribeck_velocity));
      Y(j, col++) = sign * exp(-pow(x, options.stribeck_exponent));
    }
  }
  int col = 10 * n + n * per_joint;
  for (int j : layout.spring_joints()) Y(j, col++) = q[j];
}

extern template const MatrixXT<double>& InertialRegressor<double>(const Model&, Data&,
                                                                  const ConstVectorRef<double>&,
                                                                  const ConstVectorRef<double>&,
                                                                  const ConstVectorRef<double>&);
extern template void Regressor<double>(const Model&, Data&, const RegressorLayout&,
                                       const ConstVectorRef<double>&, const ConstVectorRef<double>&,
                                       const ConstVectorRef<double>&, MatrixRef<double>);

}  // namespace dynid::rbd

#endif  // DYNID_RBD_REGRESSOR_INL_H_
