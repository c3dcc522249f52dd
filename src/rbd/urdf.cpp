#include "dynid/rbd/urdf.h"

#include <fmt/format.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "dynid/core/error.h"
#include "dynid/core/read_file.h"

namespace dynid::rbd {
namespace {

using Pose = PoseTpl<double>;
using Inertia = SpatialInertiaTpl<double>;

Pose ToPose(const urdf::Pose& p) {
  Pose out;
  // urdfdom stores <origin rpy> as a quaternion built with the fixed-axis convention.
  const Eigen::Quaterniond quat(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  out.R = quat.normalized().toRotationMatrix();
  out.p = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return out;
}

// The link's inertia about its origin in its frame: Ī = R I_c Rᵀ + m S(c)ᵀ S(c).
Inertia LinkInertia(const urdf::Link& link) {
  if (!link.inertial) return {};
  const urdf::Inertial& in = *link.inertial;
  const Pose frame = ToPose(in.origin);
  Eigen::Matrix3d I_c;
  I_c << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
  return Inertia::FromCom(in.mass, frame.p, frame.R * I_c * frame.R.transpose());
}

const char* UrdfJointTypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

// The pose of the joint's child link in its parent link at q = 0.
Pose JointOrigin(const urdf::Joint& joint) {
  return ToPose(joint.parent_to_joint_origin_transform);
}

class ChainBuilder {
 public:
  ChainBuilder(const urdf::ModelInterface& urdf, const UrdfOptions& options, std::string source)
      : urdf_(urdf), options_(options), source_(std::move(source)) {}

  Model Build(const std::string& base_name, const std::string& tip_name) {
    const urdf::LinkConstSharedPtr base = FindLink(base_name, "base");
    const urdf::LinkConstSharedPtr tip = FindLink(tip_name, "tip");
    // Path from the tip up to the base.
    std::vector<urdf::JointSharedPtr> path;
    for (urdf::LinkConstSharedPtr link = tip; link != base;) {
      if (!link->parent_joint) {
        throw Error(fmt::format("{}: tip link '{}' is not below base link '{}'", source_, tip_name,
                                base_name));
      }
      path.push_back(link->parent_joint);
      link = urdf_.getLink(link->parent_joint->parent_link_name);
    }
    std::reverse(path.begin(), path.end());
    for (const auto& joint : path) on_path_.insert(joint->child_link_name);

    std::vector<Body> bodies;
    Pose pending;  // the current link's pose in the current body (or in the base)
    for (const auto& joint : path) {
      const urdf::LinkConstSharedPtr child = urdf_.getLink(joint->child_link_name);
      if (joint->type == urdf::Joint::FIXED) {
        pending = pending * JointOrigin(*joint);
      } else if (joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS ||
                 joint->type == urdf::Joint::PRISMATIC) {
        bodies.push_back(MakeBody(*joint, pending * JointOrigin(*joint)));
        pending = Pose();
      } else {
        throw Error(source_ + ": joint '" + joint->name + "' between '" + joint->parent_link_name +
                    "' and '" + joint->child_link_name + "' is " + UrdfJointTypeName(joint->type) +
                    "; only revolute, continuous, prismatic and fixed joints are supported");
      }
      if (!bodies.empty()) Weld(*child, pending, &bodies.back());
    }
    if (bodies.empty()) {
      throw Error(source_ + ": the chain from '" + base_name + "' to '" + tip_name +
                  "' has no moving joint");
    }
    const Eigen::Vector3d gravity = RootOrientation(*base).transpose() * options_.gravity;
    return {std::move(bodies), gravity, pending, base_name, tip_name, source_};
  }

 private:
  urdf::LinkConstSharedPtr FindLink(const std::string& name, const char* role) const {
    urdf::LinkConstSharedPtr link = urdf_.getLink(name);
    if (!link) {
      throw Error(source_ + ": " + role + " link '" + name + "' is not in the URDF (robot '" +
                  urdf_.getName() + "')");
    }
    return link;
  }

  Body MakeBody(const urdf::Joint& joint, const Pose& placement) const {
    Body body;
    body.joint_name = joint.name;
    body.link_name = joint.child_link_name;
    body.type = joint.type == urdf::Joint::PRISMATIC    ? JointType::kPrismatic
                : joint.type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                        : JointType::kRevolute;
    body.placement = placement;
    const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
    if (!(axis.norm() > 1e-12)) {
      throw Error(source_ + ": joint '" + joint.name + "' has a zero axis");
    }
    body.axis = axis.normalized();
    constexpr double kInf = std::numeric_limits<double>::infinity();
    body.limits = {-kInf, kInf, kInf, kInf};
    if (joint.limits) {
      body.limits.velocity = joint.limits->velocity;
      body.limits.effort = joint.limits->effort;
      if (joint.type != urdf::Joint::CONTINUOUS) {
        body.limits.lower = joint.limits->lower;
        body.limits.upper = joint.limits->upper;
      }
    }
    return body;
  }

  // Adds `link` (at `pose` in `body`'s frame) to the body, and, if asked, every link welded to
  // it off the path.
  void Weld(const urdf::Link& link, const Pose& pose, Body* body) {
    body->inertia += LinkInertia(link).ExpressedIn(TransformTpl<double>::FromPose(pose));
    if (link.name != body->link_name) body->merged_links.push_back(link.name);
    if (!options_.merge_fixed_descendants) return;
    for (const auto& joint : link.child_joints) {
      if (joint->type != urdf::Joint::FIXED || on_path_.contains(joint->child_link_name)) continue;
      const urdf::LinkConstSharedPtr child = urdf_.getLink(joint->child_link_name);
      Weld(*child, pose * JointOrigin(*joint), body);
    }
  }

  // Orientation of `link` in the root link's frame, joints at q = 0.
  Eigen::Matrix3d RootOrientation(const urdf::Link& link) const {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    for (const urdf::Link* l = &link; l->parent_joint;) {
      R = JointOrigin(*l->parent_joint).R * R;
      l = urdf_.getLink(l->parent_joint->parent_link_name).get();
    }
    return R;
  }

  const urdf::ModelInterface& urdf_;
  const UrdfOptions& options_;
  std::string source_;
  std::set<std::string> on_path_;
};

}  // namespace

bool UrdfOptions::IsValid(std::string* error) const {
  if (!gravity.allFinite()) {
    if (error != nullptr) *error = "UrdfOptions::gravity must be finite";
    return false;
  }
  return true;
}

Model ParseUrdfChain(const std::string& xml, const std::string& base_link,
                     const std::string& tip_link, const UrdfOptions& options,
                     const std::string& source) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(source + ": " + error);
  const urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(xml);
  if (!urdf) {
    throw Error(source + ": cannot parse the URDF (urdfdom rejected it; its message is above)");
  }
  return ChainBuilder(*urdf, options, source).Build(base_link, tip_link);
}

Model LoadUrdfChain(const std::string& path, const std::string& base_link,
                    const std::string& tip_link, const UrdfOptions& options) {
  return ParseUrdfChain(ReadFileText(path, "URDF file"), base_link, tip_link, options, path);
}

}  // namespace dynid::rbd
