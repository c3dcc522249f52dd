// Builds a serial-chain Model from a URDF (parsed by urdfdom) between a base link and a tip
// link.
//
// - Revolute, continuous and prismatic joints become bodies; fixed joints are merged: links
//   welded to a body (the hand and gripper of Baxter, sensors, visual-only links) add their
//   inertia to it, combined in the body frame with the parallel-axis theorem; links welded to
//   the base are dropped (they do not move).
// - URDF conventions: <origin rpy> is fixed-axis, R = R_z(yaw) R_y(pitch) R_x(roll); the
//   <inertial> inertia is about the COM in the inertial frame; <axis> defaults to (1, 0, 0)
//   and is normalised; <limit> gives position, velocity and effort limits.
// - Gravity is given in the frame of the URDF's root link and expressed in the base link's
//   frame through the joints between them (moving joints off the chain taken at q = 0), so a
//   chain may start at any link, e.g. `base`, `torso` or `left_arm_mount` for Baxter.
// - The tip frame (e.g. `left_hand`) may lie below the last moving joint: its placement in the
//   last body is kept as the model's tip placement.
#ifndef DYNID_RBD_URDF_H_
#define DYNID_RBD_URDF_H_

#include "dynid/rbd/eigen.h"

#include <string>

#include "dynid/rbd/model.h"

namespace dynid::rbd {

struct UrdfOptions {
  // Gravity acceleration in the URDF root link's frame [m/s²].
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  // Merge every link welded to a chain body, also those off the base → tip path (sensors,
  // cameras, the gripper when the tip is the wrist). false merges only fixed links on the path.
  bool merge_fixed_descendants = true;

  bool IsValid(std::string* error) const;
};

// Loads the chain from `base_link` down to `tip_link` of the URDF file at `path`. Throws
// dynid::Error naming the file and the link for an unreadable or unparsable file, an unknown
// link, a tip that is not below the base, a floating or planar joint on the chain, or a chain
// without moving joints.
Model LoadUrdfChain(const std::string& path, const std::string& base_link,
                    const std::string& tip_link, const UrdfOptions& options = UrdfOptions());

// The same from URDF text; `source` names it in error messages and in Model::source().
Model ParseUrdfChain(const std::string& xml, const std::string& base_link,
                     const std::string& tip_link, const UrdfOptions& options = UrdfOptions(),
                     const std::string& source = "<urdf string>");

}  // namespace dynid::rbd

#endif  // DYNID_RBD_URDF_H_
