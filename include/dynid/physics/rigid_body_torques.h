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
#include "dynid/physics/physics_options.h"
#include "dynid/rbd/model.h"
#include "dynid/rbd/parameter_file.h"
#include "dynid/stats/metrics.h"

namespace dynid::physics {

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
