// The options of a rigid-body part ([physics] of a training config, the flags of `dynid rbd`):
// which URDF chain, which identified parameters, which columns. Apart from the computation
// (rigid_body_torques.h) so that reading a configuration needs no dynamics.
#ifndef DYNID_PHYSICS_PHYSICS_OPTIONS_H_
#define DYNID_PHYSICS_PHYSICS_OPTIONS_H_

#include <nlohmann/json.hpp>

#include <string>

namespace dynid::physics {

// The rigid-body part of a model: which chain, which parameters, which columns.
struct PhysicsOptions {
  std::string urdf;       // path of the URDF (messages, provenance)
  std::string urdf_text;  // its contents: what the model uses (models keep it)
  std::string base = "left_arm_mount";
  std::string tip = "left_hand";
  // A `dynid identify` parameter file (docs/rbd.md); empty: the URDF's inertias, no friction.
  std::string parameters;
  std::string parameters_text;    // its contents
  std::string q = "ang_{joint}";  // column patterns; {joint} is the URDF joint name
  std::string qd = "vel_{joint}";
  std::string qdd;  // measured q̈ columns; empty: estimated from q̇
  // The measured torques an ESID/SID model's outputs must be, joint by joint in chain order
  // (each output is paired with its joint's τ_RBD).
  std::string tau = "torq_{joint}";
  double filter_hz = 0.0;  // q̈ estimate: low-pass of q̇ first (data/filters.h)
  // Sampling period of the q̈ estimate; 0: each recording's own. A trained model keeps the
  // period of its training data, so that a recording gives the same τ_RBD whether it is read
  // alone or in a folder (the reader's estimate from q, q̇ pools the files it reads together).
  double dt = 0.0;
  // How much later the q, q̇ columns are recorded than the torques they belong to [s] (dynid
  // identify's kinematics_delay): τ_RBD of row s is computed from the kinematics read
  // kinematics_delay / dt rows later (data::ReadAhead; the last rows hold the last sample).
  double kinematics_delay = 0.0;
  std::string column = "tau_rbd_{joint}";  // names of the computed columns

  bool IsValid(std::string* error) const;
  // Everything but the two texts, and back (the model file stores the texts apart).
  nlohmann::json ToJson() const;
  static PhysicsOptions FromJson(const nlohmann::json& j, const std::string& where);
};

// `o` with urdf_text and parameters_text read from the files urdf and parameters. Throws
// dynid::Error naming a file that cannot be read.
PhysicsOptions LoadPhysicsFiles(PhysicsOptions o);

}  // namespace dynid::physics

#endif  // DYNID_PHYSICS_PHYSICS_OPTIONS_H_
