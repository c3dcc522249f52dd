// Recordings through a rigid-body model: τ_RBD of every sample of a trajectory from its q and q̇
// columns (q̈ estimated or read), with the URDF's inertias or an identified parameter file.
// `dynid rbd` appends these columns to files; a training config's [physics] section makes
// SID/ESID models compute them themselves, so that model.h5 needs only q, q̇ (docs/training.md).
//
//   dynid::physics::PhysicsOptions o;
//   o.urdf = "baxter.urdf";
//   o.parameters = "runs/identify/parameters.json";   // optional
//   const auto torques = dynid::physics::RigidBodyTorques(dynid::physics::LoadPhysicsFiles(o));
//   Eigen::MatrixXd tau_rbd = torques.Compute(trajectory);  // rows × joints
#ifndef DYNID_PHYSICS_RIGID_BODY_TORQUES_H_
#define DYNID_PHYSICS_RIGID_BODY_TORQUES_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/data/trajectory.h"
#include "dynid/rbd/model.h"
#include "dynid/rbd/parameter_file.h"
#include "dynid/stats/metrics.h"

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
  std::string column = "tau_rbd_{joint}";  // names of the computed columns

  bool IsValid(std::string* error) const;
  // Everything but the two texts, and back (the model file stores the texts apart).
  nlohmann::json ToJson() const;
  static PhysicsOptions FromJson(const nlohmann::json& j, const std::string& where);
};

// `o` with urdf_text and parameters_text read from the files urdf and parameters. Throws
// dynid::Error naming a file that cannot be read.
PhysicsOptions LoadPhysicsFiles(PhysicsOptions o);

// The chain model and its parameters, built once from the texts; Compute is const and may run
// on several threads at once.
class RigidBodyTorques {
 public:
  static constexpr double kRateTolerance = 0.1;  // relative

  // Throws dynid::Error for invalid options, a URDF or parameter file that does not parse, or
  // parameters of joints the chain does not have (naming urdf / parameters).
  explicit RigidBodyTorques(PhysicsOptions options);

  const PhysicsOptions& options() const { return options_; }
  const rbd::Model& model() const { return model_; }
  const std::vector<std::string>& joints() const { return joints_; }
  // column with {joint} replaced, one per joint, in chain order.
  std::vector<std::string> ColumnNames() const;
  // tau with {joint} replaced, one per joint, in chain order.
  std::vector<std::string> TorqueColumnNames() const;
  // "baxter.urdf from 'left_arm_mount' to 'left_hand', 7 joints, 92 parameters from F" or
  // "..., URDF inertias, no friction".
  std::string ModelDescription() const;
  // How q̈ is obtained, in words.
  std::string AccelerationDescription() const;

  // τ_RBD (rows × joints). q̈: the qdd columns when the pattern is set, else
  // data::EstimateAcceleration at options().dt (or the recording's dt when that is 0). Throws
  // dynid::Error naming trajectory.source for a missing column, an unknown sampling period, or
  // a recording sampled more than kRateTolerance away from options().dt (another rate: the
  // model's windows and q̈ assume its own).
  Eigen::MatrixXd Compute(const data::Trajectory& trajectory) const;
  // Sets ColumnNames() in every trajectory (replacing columns of those names).
  void AddColumns(data::Dataset* dataset) const;

 private:
  PhysicsOptions options_;
  rbd::Model model_;
  std::vector<std::string> joints_;
  std::optional<rbd::ParameterSet> parameters_;
};

// The work of `dynid rbd`: τ_RBD of recordings, written beside their columns and compared
// with the measured torques.
struct InverseDynamicsOptions {
  PhysicsOptions physics;            // texts loaded (LoadPhysicsFiles)
  std::vector<std::string> data;     // files or folders
  std::string out;                   // folder for the files with the columns added; "" = none
  std::string tau = "torq_{joint}";  // measured torques (compare)
  bool compare = false;
  double dt = 0.0;  // sampling period; 0 = estimated by the reader
  data::OnBadRow on_bad_row = data::OnBadRow::kError;
};

struct InverseDynamicsResult {
  std::vector<std::string> joints;
  std::string model_description;
  std::string acceleration_description;
  std::string parameters;                 // the parameter file, "" for the URDF's
  std::vector<std::string> skipped_rows;  // messages of rows dropped (kSkip)
  std::vector<std::string> written;       // output files
  // compare only:
  std::vector<std::pair<std::string, stats::RegressionMetrics>> per_file;
  std::optional<stats::RegressionMetrics> total;
  std::int64_t samples = 0;

  // The `dynid rbd --json` document: outputs, the total metrics (stats/metrics_json.h),
  // samples, qdd, parameters ("urdf" or the file), model, per_file.
  nlohmann::ordered_json Json() const;
};

// Throws dynid::Error naming the file for every problem of a recording; an output path that is
// one of the inputs is refused before anything is written.
InverseDynamicsResult RunInverseDynamics(const InverseDynamicsOptions& options);

}  // namespace dynid::physics

#endif  // DYNID_PHYSICS_RIGID_BODY_TORQUES_H_
