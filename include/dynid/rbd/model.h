// The kinematic chain of a serial robot: an immutable model (placements, axes, inertias,
// limits, gravity), kept apart from the workspace the algorithms write into (data.h), as
// Pinocchio keeps ModelTpl apart from DataTpl. Built from a URDF by urdf.h.
#ifndef DYNID_RBD_MODEL_H_
#define DYNID_RBD_MODEL_H_

#include "dynid/rbd/eigen.h"

#include <string>
#include <utility>
#include <vector>

#include "dynid/rbd/spatial.h"

namespace dynid::rbd {

enum class JointType { kRevolute, kContinuous, kPrismatic };

// "revolute", "continuous", "prismatic".
const char* JointTypeToString(JointType type);

// Limits as written in the URDF <limit> element (SI units: rad, m, rad/s, m/s, Nm, N).
// Continuous joints have lower = −inf, upper = +inf.
struct JointLimits {
  double lower = 0.0;
  double upper = 0.0;
  double velocity = 0.0;
  double effort = 0.0;
};

// One moving joint and the rigid body it moves (fixed links already merged into it).
template <typename Scalar>
struct BodyTpl {
  std::string joint_name;
  std::string link_name;                  // the URDF child link of the joint
  std::vector<std::string> merged_links;  // links welded to this body by fixed joints
  JointType type = JointType::kRevolute;
  // Placement of the joint frame in the parent body's frame at q = 0 (the URDF <origin>
  // composed with the fixed joints between the two bodies).
  PoseTpl<Scalar> placement;
  Vector3T<Scalar> axis = Vector3T<Scalar>::UnitX();  // unit axis, in the body frame
  SpatialInertiaTpl<Scalar> inertia;                  // about the body origin, body frame
  JointLimits limits;

  template <typename NewScalar>
  BodyTpl<NewScalar> cast() const {
    BodyTpl<NewScalar> out;
    out.joint_name = joint_name;
    out.link_name = link_name;
    out.merged_links = merged_links;
    out.type = type;
    out.placement = placement.template cast<NewScalar>();
    out.axis = axis.template cast<NewScalar>();
    out.inertia = inertia.template cast<NewScalar>();
    out.limits = limits;
    return out;
  }
};

// Throws dynid::Error "<what> has <size> entries, the model has <nq> joints" unless size == nq.
void CheckJointVectorSize(const char* what, Eigen::Index size, int nq);

// An immutable serial chain. Body i is moved by joint i; body −1 is the fixed base.
template <typename Scalar>
class ModelTpl {
 public:
  using Vector3 = Vector3T<Scalar>;
  using VectorX = VectorXT<Scalar>;

  ModelTpl() = default;
  // `gravity` is the gravity acceleration in base coordinates (e.g. (0, 0, −9.81));
  // `tip_placement` the tip frame in the last body's frame. Throws dynid::Error on an empty
  // chain or an axis that is not of unit length.
  ModelTpl(std::vector<BodyTpl<Scalar>> bodies, Vector3 gravity,
           const PoseTpl<Scalar>& tip_placement, std::string base_link, std::string tip_link,
           std::string source);

  // Number of joint positions = number of joint velocities = number of bodies.
  int nq() const { return static_cast<int>(bodies_.size()); }
  int nv() const { return nq(); }
  const std::vector<BodyTpl<Scalar>>& bodies() const { return bodies_; }
  const BodyTpl<Scalar>& body(int i) const { return bodies_[static_cast<size_t>(i)]; }
  const Vector3& gravity() const { return gravity_; }
  const PoseTpl<Scalar>& tip_placement() const { return tip_placement_; }
  const std::string& base_link() const { return base_link_; }
  const std::string& tip_link() const { return tip_link_; }
  const std::string& source() const { return source_; }  // file it was loaded from

  std::vector<std::string> JointNames() const;
  // Index of the joint called `name`, or −1.
  int JointIndex(const std::string& name) const;
  Scalar TotalMass() const;
  // Position limits as vectors (dim nq) for sampling and clamping.
  Eigen::VectorXd LowerLimits() const;
  Eigen::VectorXd UpperLimits() const;

  // π (dim 10 nq): body i's parameters at 10 i .. 10 i + 9, Pinocchio's order
  // [m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz] about the body origin.
  VectorX InertialParameters() const;
  // A copy with the inertias replaced by π (dim 10 nq; no physical-consistency check, since
  // identified parameters need not be). Throws dynid::Error on a wrong size.
  ModelTpl WithInertialParameters(const VectorX& pi) const;
  // A copy with another gravity vector (base coordinates); zero gravity gives M and C alone.
  ModelTpl WithGravity(const Vector3& gravity) const;

  template <typename NewScalar>
  ModelTpl<NewScalar> cast() const {
    std::vector<BodyTpl<NewScalar>> bodies;
    bodies.reserve(bodies_.size());
    for (const auto& b : bodies_) bodies.push_back(b.template cast<NewScalar>());
    return ModelTpl<NewScalar>(std::move(bodies), gravity_.template cast<NewScalar>(),
                               tip_placement_.template cast<NewScalar>(), base_link_, tip_link_,
                               source_);
  }

 private:
  std::vector<BodyTpl<Scalar>> bodies_;
  Vector3 gravity_ = Vector3::Zero();
  PoseTpl<Scalar> tip_placement_;
  std::string base_link_;
  std::string tip_link_;
  std::string source_;
};

using Body = BodyTpl<double>;
using Model = ModelTpl<double>;

}  // namespace dynid::rbd

#include "dynid/rbd/model-inl.h"

#endif  // DYNID_RBD_MODEL_H_
