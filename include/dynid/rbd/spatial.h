// Spatial vector algebra for rigid-body dynamics (Featherstone, Rigid Body Dynamics
// Algorithms, 2008, ch. 2), templated on the scalar so that the same code runs on double and
// on automatic-differentiation types (ceres::Jet, dynid's own).
//
// Conventions (Featherstone's):
//   - motion vectors m = [ω; v] (angular first), v the velocity of the body-fixed point at the
//     frame origin; force vectors f = [n; f] (moment about the frame origin first);
//   - a transform ^B X_A maps motion coordinates from frame A to frame B and is stored as the
//     rotation E (A coordinates → B coordinates) and r, B's origin in A coordinates:
//     ^B X_A = [E 0; −E S(r) E];
//   - a spatial inertia about a frame origin is (m, h = m c, Ī) with c the centre of mass and
//     Ī the rotational inertia about the origin (not the COM), all in that frame.
#ifndef DYNID_RBD_SPATIAL_H_
#define DYNID_RBD_SPATIAL_H_

#include "dynid/rbd/eigen.h"

#include <cmath>

namespace dynid::rbd {

template <typename Scalar>
using Vector3T = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Matrix3T = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar>
using Vector6T = Eigen::Matrix<Scalar, 6, 1>;
template <typename Scalar>
using Matrix6T = Eigen::Matrix<Scalar, 6, 6>;
template <typename Scalar>
using VectorXT = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
template <typename Scalar>
using MatrixXT = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

// S(v): the cross-product matrix, S(v) w = v × w.
template <typename Scalar>
Matrix3T<Scalar> Skew(const Vector3T<Scalar>& v) {
  Matrix3T<Scalar> s;
  s << static_cast<Scalar>(0), -v.z(), v.y(), v.z(), static_cast<Scalar>(0), -v.x(), -v.y(), v.x(),
      static_cast<Scalar>(0);
  return s;
}

// URDF's fixed-axis roll-pitch-yaw: R = R_z(yaw) R_y(pitch) R_x(roll).
template <typename Scalar>
Matrix3T<Scalar> RotationFromRpy(const Scalar& roll, const Scalar& pitch, const Scalar& yaw) {
  using std::cos;
  using std::sin;
  const Scalar cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch);
  const Scalar cy = cos(yaw), sy = sin(yaw);
  Matrix3T<Scalar> r;
  r << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return r;
}

// Rotation by `angle` about the unit vector `axis` (Rodrigues): I + sin θ S(a) + (1 − cos θ) S(a)².
template <typename Scalar>
Matrix3T<Scalar> AxisAngleRotation(const Vector3T<Scalar>& axis, const Scalar& angle) {
  using std::cos;
  using std::sin;
  const Matrix3T<Scalar> s = Skew(axis);
  return Matrix3T<Scalar>::Identity() + sin(angle) * s + (Scalar(1) - cos(angle)) * (s * s);
}

// A rigid placement: orientation R (frame axes in the reference frame's coordinates) and
// origin p (in the reference frame). A point x in the frame is R x + p in the reference frame.
template <typename Scalar>
struct PoseTpl {
  Matrix3T<Scalar> R = Matrix3T<Scalar>::Identity();
  Vector3T<Scalar> p = Vector3T<Scalar>::Zero();

  PoseTpl operator*(const PoseTpl& other) const { return {R * other.R, R * other.p + p}; }
  PoseTpl Inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
  template <typename NewScalar>
  PoseTpl<NewScalar> cast() const {
    return {R.template cast<NewScalar>(), p.template cast<NewScalar>()};
  }
};

// ^B X_A (see the header comment): E rotates A coordinates into B coordinates, r is B's
// origin in A coordinates.
template <typename Scalar>
struct TransformTpl {
  Matrix3T<Scalar> E = Matrix3T<Scalar>::Identity();
  Vector3T<Scalar> r = Vector3T<Scalar>::Zero();

  // The transform from the reference frame to the frame placed at `pose`.
  static TransformTpl FromPose(const PoseTpl<Scalar>& pose) { return {pose.R.transpose(), pose.p}; }

  // X m for a motion vector m = [ω; v] in A coordinates.
  Vector6T<Scalar> ApplyMotion(const Vector6T<Scalar>& m) const {
    Vector6T<Scalar> out;
    const Vector3T<Scalar> w = m.template head<3>();
    out.template head<3>() = E * w;
    out.template tail<3>() = E * (m.template tail<3>() - r.cross(w));
    return out;
  }
  // Xᵀ f for a force vector f = [n; f] in B coordinates: the same force in A coordinates.
  Vector6T<Scalar> ApplyTransposeForce(const Vector6T<Scalar>& f) const {
    Vector6T<Scalar> out;
    const Vector3T<Scalar> lin = E.transpose() * f.template tail<3>();
    out.template head<3>() = E.transpose() * f.template head<3>() + r.cross(lin);
    out.template tail<3>() = lin;
    return out;
  }
  // Xᵀ F column by column, for a 6 × k matrix of force vectors.
  template <int Cols>
  Eigen::Matrix<Scalar, 6, Cols> ApplyTransposeForce(
      const Eigen::Matrix<Scalar, 6, Cols>& f) const {
    Eigen::Matrix<Scalar, 6, Cols> out;
    const Eigen::Matrix<Scalar, 3, Cols> lin = E.transpose() * f.template bottomRows<3>();
    out.template topRows<3>() = E.transpose() * f.template topRows<3>() + Skew(r) * lin;
    out.template bottomRows<3>() = lin;
    return out;
  }
};

// v ×ₘ m: the spatial cross product of motion vectors.
template <typename Scalar>
Vector6T<Scalar> CrossMotion(const Vector6T<Scalar>& v, const Vector6T<Scalar>& m) {
  const Vector3T<Scalar> w = v.template head<3>();
  Vector6T<Scalar> out;
  out.template head<3>() = w.cross(m.template head<3>());
  out.template tail<3>() = w.cross(m.template tail<3>()) +
                           Vector3T<Scalar>(v.template tail<3>()).cross(m.template head<3>());
  return out;
}

// v ×* f: the spatial cross product of a motion and a force vector.
template <typename Scalar>
Vector6T<Scalar> CrossForce(const Vector6T<Scalar>& v, const Vector6T<Scalar>& f) {
  const Vector3T<Scalar> w = v.template head<3>();
  Vector6T<Scalar> out;
  out.template head<3>() = w.cross(f.template head<3>()) +
                           Vector3T<Scalar>(v.template tail<3>()).cross(f.template tail<3>());
  out.template tail<3>() = w.cross(f.template tail<3>());
  return out;
}

// Spatial inertia about a frame origin (see the header comment). Its 10 inertial parameters in
// Pinocchio's order are [m, h_x, h_y, h_z, Ī_xx, Ī_xy, Ī_yy, Ī_xz, Ī_yz, Ī_zz].
template <typename Scalar>
struct SpatialInertiaTpl {
  Scalar m = static_cast<Scalar>(0);
  Vector3T<Scalar> h = Vector3T<Scalar>::Zero();
  Matrix3T<Scalar> I = Matrix3T<Scalar>::Zero();

  using Parameters = Eigen::Matrix<Scalar, 10, 1>;

  // From the mass, the COM c and the inertia I_c about the COM (all in this frame):
  // Ī = I_c + m S(c)ᵀ S(c) (parallel-axis theorem).
  static SpatialInertiaTpl FromCom(const Scalar& mass, const Vector3T<Scalar>& c,
                                   const Matrix3T<Scalar>& I_c) {
    const Matrix3T<Scalar> s = Skew(c);
    return {mass, mass * c, I_c + mass * (s.transpose() * s)};
  }
  static SpatialInertiaTpl FromParameters(const Parameters& pi) {
    SpatialInertiaTpl out;
    out.m = pi[0];
    out.h = pi.template segment<3>(1);
    out.I << pi[4], pi[5], pi[7], pi[5], pi[6], pi[8], pi[7], pi[8], pi[9];
    return out;
  }
  Parameters ToParameters() const {
    Parameters pi;
    pi << m, h.x(), h.y(), h.z(), I(0, 0), I(0, 1), I(1, 1), I(0, 2), I(1, 2), I(2, 2);
    return pi;
  }
  // The centre of mass (undefined for m = 0).
  Vector3T<Scalar> Com() const { return h / m; }
  // The inertia about the COM: I_c = Ī − m S(c)ᵀ S(c) = Ī + S(h) S(h) / m.
  Matrix3T<Scalar> ComInertia() const {
    const Matrix3T<Scalar> s = Skew(h);
    return I + (s * s) / m;
  }

  // I v = [Ī ω + h × v; m v − h × ω].
  Vector6T<Scalar> operator*(const Vector6T<Scalar>& v) const {
    const Vector3T<Scalar> w = v.template head<3>();
    const Vector3T<Scalar> lin = v.template tail<3>();
    Vector6T<Scalar> out;
    out.template head<3>() = I * w + h.cross(lin);
    out.template tail<3>() = m * lin - h.cross(w);
    return out;
  }
  SpatialInertiaTpl operator+(const SpatialInertiaTpl& o) const {
    return {m + o.m, h + o.h, I + o.I};
  }
  SpatialInertiaTpl& operator+=(const SpatialInertiaTpl& o) {
    m += o.m;
    h += o.h;
    I += o.I;
    return *this;
  }
  Matrix6T<Scalar> Matrix() const {
    Matrix6T<Scalar> out;
    const Matrix3T<Scalar> s = Skew(h);
    out << I, s, s.transpose(), m * Matrix3T<Scalar>::Identity();
    return out;
  }
  // Xᵀ I X for X = ^B X_A with this inertia in B: the same body's inertia about A's origin in
  // A coordinates. With R = Eᵀ and d = R h: h_A = m r + d,
  // Ī_A = R Ī Rᵀ − m S(r)² − S(r) S(d) − S(d) S(r).
  SpatialInertiaTpl ExpressedIn(const TransformTpl<Scalar>& X) const {
    const Matrix3T<Scalar> R = X.E.transpose();
    const Vector3T<Scalar> d = R * h;
    const Matrix3T<Scalar> sr = Skew(X.r);
    const Matrix3T<Scalar> sd = Skew(d);
    return {m, m * X.r + d, R * I * R.transpose() - m * (sr * sr) - sr * sd - sd * sr};
  }
  template <typename NewScalar>
  SpatialInertiaTpl<NewScalar> cast() const {
    return {NewScalar(m), h.template cast<NewScalar>(), I.template cast<NewScalar>()};
  }
};

}  // namespace dynid::rbd

#endif  // DYNID_RBD_SPATIAL_H_
