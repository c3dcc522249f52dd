// MuJoCo (Debian's libmujoco-dev 2.2.2) models written from dynid's own rbd::Model: MJCF with
// the chain's placements, axes and inertials only (no meshes), plus optional per-joint armature,
// damping, dry friction, springs, motors, collision geoms and obstacles. Used as the contact
// engine of the hexapod-leg simulator and as an independent check of rbd's inverse dynamics
// (mj_inverse against rbd::Rnea).
#ifndef DYNID_SIM_MUJOCO_MODEL_H_
#define DYNID_SIM_MUJOCO_MODEL_H_

#include <memory>
#include <string>
#include <vector>

#include "dynid/rbd/model.h"

struct mjModel_;
struct mjData_;

namespace dynid::sim {

struct MjcfOptions {
  double timestep = 1e-3;            // [s]
  std::string integrator = "Euler";  // "Euler" | "RK4" (MuJoCo's names)
  // Per joint (empty: 0): armature (added to M's diagonal) [kg m²], damping [Nm s/rad],
  // frictionloss (dry friction) [Nm], stiffness [Nm/rad] towards springref [rad].
  std::vector<double> armature, damping, frictionloss, stiffness, springref;
  bool motors = false;  // one unlimited motor (gear 1) per joint: ctrl[j] is a joint torque
  // Per body: MJCF geoms inside the body (e.g. "<geom type='capsule' .../>"); empty: none.
  std::vector<std::string> body_geoms;
  std::string worldbody_extra;     // MJCF appended to <worldbody> (obstacles)
  std::vector<bool> motor_joints;  // with `motors`: which joints get one (empty: all)
  std::string actuator_extra;      // MJCF appended to <actuator>
  std::string model_name = "dynid";
};

// The MJCF text. The chain's base is the world frame; gravity is model.gravity().
std::string MjcfFromModel(const rbd::Model& model, const MjcfOptions& options);

// A loaded MuJoCo model and one data workspace (RAII).
class MujocoSim {
 public:
  // Compiles MJCF text (through MuJoCo's virtual file system). Throws dynid::Error with
  // MuJoCo's message.
  explicit MujocoSim(const std::string& mjcf);
  ~MujocoSim();
  MujocoSim(const MujocoSim&) = delete;
  MujocoSim& operator=(const MujocoSim&) = delete;

  mjModel_* model() const { return model_; }
  mjData_* data() const { return data_; }

 private:
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
};

}  // namespace dynid::sim

#endif  // DYNID_SIM_MUJOCO_MODEL_H_
