// Template definitions of algorithms.h (included by it only).
#ifndef DYNID_RBD_ALGORITHMS_INL_H_
#define DYNID_RBD_ALGORITHMS_INL_H_

#include <cmath>

namespace dynid::rbd {
namespace internal {

template <typename Scalar>
void UpdateJointTransforms(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                           const ConstVectorRef<Scalar>& q) {
  for (int i = 0; i < model.nq(); ++i) {
    const auto& body = model.body(i);
    auto& X = data.X[static_cast<size_t>(i)];
    // Body pose in its parent: placement · (joint motion about/along the axis).
    const auto k = static_cast<size_t>(i);
    if (body.type == JointType::kPrismatic) {
      X.E = data.E0[k];
      X.r = body.placement.p + body.placement.R * (body.axis * q[i]);
    } else {
      // Eᵀ = R_p Rot(a, q), Rot(a, q)ᵀ = 1 − sin q S(a) + (1 − cos q) S(a)² (Rodrigues).
      using std::cos;
      using std::sin;
      const Scalar s = sin(q[i]);
      const Scalar c = static_cast<Scalar>(1) - cos(q[i]);
      X.E = data.E0[k] - s * data.E1[k] + c * data.E2[k];
      X.r = body.placement.p;
    }
  }
}

// The gravity term as a base acceleration, a_0 = −a_g = [0; −g].
template <typename Scalar>
Vector6T<Scalar> BaseAcceleration(const ModelTpl<Scalar>& model) {
  Vector6T<Scalar> a0 = Vector6T<Scalar>::Zero();
  a0.template tail<3>() = -model.gravity();
  return a0;
}

// Featherstone Table 5.1 into data.tau; `with_gravity` false runs it in zero gravity.
template <typename Scalar>
void RneaPass(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data, const ConstVectorRef<Scalar>& q,
              const ConstVectorRef<Scalar>* qd, const ConstVectorRef<Scalar>* qdd) {
  UpdateJointTransforms(model, data, q);
  const int n = model.nq();
  const Vector6T<Scalar> a0 = BaseAcceleration(model);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    const auto& X = data.X[k];
    const Vector6T<Scalar>& S = data.S[k];
    const auto& I = model.body(i).inertia;
    if (qd != nullptr) {
      const Vector6T<Scalar> vj = S * (*qd)[i];
      data.v[k] = (i == 0) ? vj : Vector6T<Scalar>(X.ApplyMotion(data.v[k - 1]) + vj);
      data.a[k] = X.ApplyMotion(i == 0 ? a0 : data.a[k - 1]) + CrossMotion(data.v[k], vj);
    } else {
      data.v[k].setZero();
      data.a[k] = X.ApplyMotion(i == 0 ? a0 : data.a[k - 1]);
    }
    if (qdd != nullptr) data.a[k] += S * (*qdd)[i];
    data.f[k] = I * data.a[k];
    if (qd != nullptr)
      data.f[k] += CrossForce(data.v[k], static_cast<Vector6T<Scalar>>(I * data.v[k]));
  }
  for (int i = n - 1; i >= 0; --i) {
    const auto k = static_cast<size_t>(i);
    data.tau[i] = data.S[k].dot(data.f[k]);
    if (i > 0) data.f[k - 1] += data.X[k].ApplyTransposeForce(data.f[k]);
  }
}

}  // namespace internal

template <typename Scalar>
const VectorXT<Scalar>& Rnea(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                             const ConstVectorRef<Scalar>& q, const ConstVectorRef<Scalar>& qd,
                             const ConstVectorRef<Scalar>& qdd) {
  CheckJointVectorSize("q", q.size(), model.nq());
  CheckJointVectorSize("qd", qd.size(), model.nq());
  CheckJointVectorSize("qdd", qdd.size(), model.nq());
  internal::RneaPass(model, data, q, &qd, &qdd);
  return data.tau;
}

template <typename Scalar>
const VectorXT<Scalar>& GravityTorque(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                      const ConstVectorRef<Scalar>& q) {
  CheckJointVectorSize("q", q.size(), model.nq());
  internal::RneaPass<Scalar>(model, data, q, nullptr, nullptr);
  data.g = data.tau;
  return data.g;
}

template <typename Scalar>
const VectorXT<Scalar>& NonLinearEffects(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                         const ConstVectorRef<Scalar>& q,
                                         const ConstVectorRef<Scalar>& qd) {
  CheckJointVectorSize("q", q.size(), model.nq());
  CheckJointVectorSize("qd", qd.size(), model.nq());
  internal::RneaPass<Scalar>(model, data, q, &qd, nullptr);
  data.nle = data.tau;
  return data.nle;
}

template <typename Scalar>
const MatrixXT<Scalar>& MassMatrix(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                   const ConstVectorRef<Scalar>& q) {
  CheckJointVectorSize("q", q.size(), model.nq());
  internal::UpdateJointTransforms(model, data, q);
  const int n = model.nq();
  for (int i = 0; i < n; ++i) data.Ic[static_cast<size_t>(i)] = model.body(i).inertia;
  for (int i = n - 1; i > 0; --i) {
    const auto k = static_cast<size_t>(i);
    data.Ic[k - 1] += data.Ic[k].ExpressedIn(data.X[k]);
  }
  for (int i = 0; i < n; ++i) {
    Vector6T<Scalar> F = data.Ic[static_cast<size_t>(i)] * data.S[static_cast<size_t>(i)];
    data.M(i, i) = data.S[static_cast<size_t>(i)].dot(F);
    for (int j = i; j > 0; --j) {
      F = data.X[static_cast<size_t>(j)].ApplyTransposeForce(F);
      data.M(i, j - 1) = data.S[static_cast<size_t>(j - 1)].dot(F);
      data.M(j - 1, i) = data.M(i, j - 1);
    }
  }
  return data.M;
}

template <typename Scalar>
const MatrixXT<Scalar>& CoriolisMatrix(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                       const ConstVectorRef<Scalar>& q,
                                       const ConstVectorRef<Scalar>& qd) {
  CheckJointVectorSize("q", q.size(), model.nq());
  CheckJointVectorSize("qd", qd.size(), model.nq());
  internal::UpdateJointTransforms(model, data, q);
  const int n = model.nq();
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    const Vector6T<Scalar> vj = data.S[k] * qd[i];
    data.v[k] = (i == 0) ? vj : Vector6T<Scalar>(data.X[k].ApplyMotion(data.v[k - 1]) + vj);
  }
  const Scalar half(0.5);
  for (int j = 0; j < n; ++j) {
    // Forward: reference velocity q̇_r = e_j, reference acceleration q̈_r = 0.
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<size_t>(i);
      if (i < j) {
        data.f[k].setZero();
        continue;
      }
      if (i == j) {
        data.vr[k] = data.S[k];
        data.ar[k] = CrossMotion(data.v[k], data.S[k]);
      } else {
        data.vr[k] = data.X[k].ApplyMotion(data.vr[k - 1]);
        data.ar[k] = data.X[k].ApplyMotion(data.ar[k - 1]);
      }
      const auto& I = model.body(i).inertia;
      const Vector6T<Scalar> Iv = I * data.v[k];
      const Vector6T<Scalar> Ivr = I * data.vr[k];
      data.f[k] = I * data.ar[k] + half * (CrossForce(data.v[k], Ivr) + CrossForce(data.vr[k], Iv) -
                                           I * CrossMotion(data.v[k], data.vr[k]));
    }
    for (int i = n - 1; i >= 0; --i) {
      const auto k = static_cast<size_t>(i);
      data.C(i, j) = data.S[k].dot(data.f[k]);
      if (i > 0) data.f[k - 1] += data.X[k].ApplyTransposeForce(data.f[k]);
    }
  }
  return data.C;
}

template <typename Scalar>
const PoseTpl<Scalar>& ForwardKinematics(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                         const ConstVectorRef<Scalar>& q) {
  CheckJointVectorSize("q", q.size(), model.nq());
  internal::UpdateJointTransforms(model, data, q);
  for (int i = 0; i < model.nq(); ++i) {
    const auto k = static_cast<size_t>(i);
    const PoseTpl<Scalar> local{data.X[k].E.transpose(), data.X[k].r};
    data.oMi[k] = (i == 0) ? local : data.oMi[k - 1] * local;
  }
  data.oMtip = data.oMi.back() * model.tip_placement();
  return data.oMtip;
}

template <typename Scalar>
const VectorXT<Scalar>& ForwardDynamics(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                        const ConstVectorRef<Scalar>& q,
                                        const ConstVectorRef<Scalar>& qd,
                                        const ConstVectorRef<Scalar>& tau) {
  CheckJointVectorSize("tau", tau.size(), model.nq());
  NonLinearEffects(model, data, q, qd);
  MassMatrix(model, data, q);
  data.ldlt.compute(data.M);
  data.qdd = tau - data.nle;
  data.ldlt.solveInPlace(data.qdd);
  return data.qdd;
}

template <typename Scalar>
Scalar PotentialEnergy(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                       const ConstVectorRef<Scalar>& q) {
  ForwardKinematics(model, data, q);
  Scalar u(0);
  for (int i = 0; i < model.nq(); ++i) {
    const auto& pose = data.oMi[static_cast<size_t>(i)];
    const auto& I = model.body(i).inertia;
    // m c_base = R h + m p.
    u -= model.gravity().dot(pose.R * I.h + I.m * pose.p);
  }
  return u;
}

template <typename Scalar>
Scalar KineticEnergy(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                     const ConstVectorRef<Scalar>& q, const ConstVectorRef<Scalar>& qd) {
  CheckJointVectorSize("qd", qd.size(), model.nq());
  MassMatrix(model, data, q);
  data.rhs.noalias() = data.M * qd;
  return static_cast<Scalar>(0.5) * qd.dot(data.rhs);
}

// Instantiated once for double in src/rbd/algorithms.cpp.
extern template const VectorXT<double>& Rnea<double>(const Model&, Data&,
                                                     const ConstVectorRef<double>&,
                                                     const ConstVectorRef<double>&,
                                                     const ConstVectorRef<double>&);
extern template const MatrixXT<double>& MassMatrix<double>(const Model&, Data&,
                                                           const ConstVectorRef<double>&);
extern template const VectorXT<double>& GravityTorque<double>(const Model&, Data&,
                                                              const ConstVectorRef<double>&);
extern template const VectorXT<double>& NonLinearEffects<double>(const Model&, Data&,
                                                                 const ConstVectorRef<double>&,
                                                                 const ConstVectorRef<double>&);
extern template const MatrixXT<double>& CoriolisMatrix<double>(const Model&, Data&,
                                                               const ConstVectorRef<double>&,
                                                               const ConstVectorRef<double>&);
extern template const PoseTpl<double>& ForwardKinematics<double>(const Model&, Data&,
                                                                 const ConstVectorRef<double>&);
extern template const VectorXT<double>& ForwardDynamics<double>(const Model&, Data&,
                                                                const ConstVectorRef<double>&,
                                                                const ConstVectorRef<double>&,
                                                                const ConstVectorRef<double>&);
extern template double PotentialEnergy<double>(const Model&, Data&, const ConstVectorRef<double>&);
extern template double KineticEnergy<double>(const Model&, Data&, const ConstVectorRef<double>&,
                                             const ConstVectorRef<double>&);

}  // namespace dynid::rbd

#endif  // DYNID_RBD_ALGORITHMS_INL_H_
