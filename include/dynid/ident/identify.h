// The `dynid identify` workflow as a library call: a TOML configuration (docs/identification.md)
// names the model, the data files and their columns, and the solver settings; RunIdentify reads
// the data, identifies the model and returns a text report and a JSON document
//   {"parameters": {name: {"value", "std_error"}}, "rmse", "r2", "validation": {"rmse", "r2"}}.
#ifndef DYNID_IDENT_IDENTIFY_H_
#define DYNID_IDENT_IDENTIFY_H_

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "dynid/ident/joint_module.h"

namespace dynid::ident {

struct IdentifyConfig {
  std::string source;  // the configuration file
  std::string kind = "single_joint";
  JointModuleOptions joint;                   // [model] friction/offset/sign, [solver]
  std::vector<std::string> files;             // [data] files (resolved paths)
  std::vector<std::string> validation_files;  // [validation] files
  std::string t = "t", q = "q", qd = "qd", qdd = "qdd", tau = "tau";  // column names
  bool qdd_required = false;  // `qdd` given explicitly: no differentiation fallback
  double rate = 0.0;          // [data] rate [Hz] when there is no time column (0: use `t`)
};

// Reads and checks the configuration; `overrides` are "key=value" (as `--set`). Throws
// dynid::Error naming the file and the key for unknown keys, wrong types and bad values.
IdentifyConfig LoadIdentifyConfig(const std::string& path,
                                  const std::vector<std::string>& overrides = {});

struct IdentifyResult {
  std::string report;   // Ceres summary, parameter table, RMSE/R²
  nlohmann::json json;  // the document described above
  JointModuleSummary joint;
};

// Reads the data files, identifies, evaluates on the validation files. Throws dynid::Error
// naming the file and column for missing columns.
IdentifyResult RunIdentify(const IdentifyConfig& config);

// Central differences of x over the times t (one-sided at both ends); t strictly increasing.
Eigen::VectorXd DifferentiateCentral(const Eigen::VectorXd& x, const Eigen::VectorXd& t);

}  // namespace dynid::ident

#endif  // DYNID_IDENT_IDENTIFY_H_
