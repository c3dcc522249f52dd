// The identified-parameter file that `dynid identify` writes and `dynid rbd --params`, the
// simulated Baxter's robot.plant_parameters and [physics] models read (docs/rbd.md):
//   {"parameters": {"left_s0.m": {"value": 5.7}, "left_s1.fc": {"value": 0.8}, ...},
//    "stribeck_velocity": 0.01, "stribeck_exponent": 2.0}
// Other members of the object (fit statistics, provenance) are ignored. One reader for all.
#ifndef DYNID_RBD_PARAMETER_FILE_H_
#define DYNID_RBD_PARAMETER_FILE_H_

#include <Eigen/Core>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dynid/rbd/model.h"
#include "dynid/rbd/regressor.h"

namespace dynid::rbd {

struct ParameterFile {
  std::string source;                                  // path or label, for messages
  std::vector<std::pair<std::string, double>> values;  // "<joint>.<suffix>" → value, file order
  std::optional<double> stribeck_velocity;             // v_s [rad/s]
  std::optional<double> stribeck_exponent;             // δ
};

// Parses the JSON text of a parameter file. Throws dynid::Error "<source>: ..." when it is not
// JSON, has no "parameters" object, or an entry has no finite numeric "value".
ParameterFile ParseParameterFile(const std::string& text, const std::string& source);
// Reads and parses the file at `path` (source = path); an unreadable file throws too.
ParameterFile ReadParameterFile(const std::string& path);

// The file's parameters on `model`: a regressor layout with every friction column (Coulomb,
// viscous, offset, Stribeck, with the file's v_s and δ when it gives them) and a spring column
// for every joint with a "<joint>.k"; π starts from the URDF inertias and zero friction, and the
// file's values replace their entries. Throws dynid::Error naming the file for a name the
// layout does not have (another chain's joint, an unknown suffix).
struct ParameterSet {
  RegressorLayout layout;
  Eigen::VectorXd pi;
  int given = 0;  // entries the file set
};
ParameterSet ParametersOnModel(const ParameterFile& file, const Model& model);

}  // namespace dynid::rbd

#endif  // DYNID_RBD_PARAMETER_FILE_H_
