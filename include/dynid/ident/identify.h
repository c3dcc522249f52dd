// The `dynid identify` workflow as a library call: a TOML configuration (docs/identification.md)
// names the model, the data files and their columns, and the solver settings; RunIdentify reads
// the data, identifies the model and returns a text report and a JSON document
//   {"parameters": {name: {"value", "std_error"}}, "rmse", "r2", "validation": {"rmse", "r2"}}.
#ifndef DYNID_IDENT_IDENTIFY_H_
#define DYNID_IDENT_IDENTIFY_H_

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/ident/chain_identification.h"
#include "dynid/ident/joint_module.h"
#include "dynid/plot/figure.h"

namespace dynid::ident {

struct IdentifyConfig {
  std::string source;  // the configuration file
  ModelKind kind = ModelKind::kSingleJoint;
  JointModuleOptions joint;                   // [model] friction/offset/sign, [solver]
  std::vector<std::string> files;             // [data] files (resolved paths)
  std::vector<std::string> validation_files;  // [validation] files
  std::string t = "t", q = "q", qd = "qd", qdd = "qdd", tau = "tau";  // column names
  bool qdd_required = false;  // `qdd` given explicitly: no differentiation fallback
  double rate = 0.0;          // [data] rate [Hz] when there is no time column (0: use `t`)

  // kind = "chain" (docs/identification.md): the model, the solver, and column patterns in
  // which "{joint}" stands for each URDF joint name (defaults "ang_{joint}", "vel_{joint}",
  // "qdd_{joint}", "torq_{joint}": the Baxter files).
  std::shared_ptr<const ChainModel> chain;
  std::string urdf;  // [model] urdf (resolved path)
  ChainIdentificationOptions chain_options;
  double filter_hz = 0.0;  // [data] filter_hz: zero-phase low-pass of q̇ before q̈
  // [data] filter_hz_choices: filter_hz is chosen among these cut-offs [Hz] (0: none) as the
  // one whose ordinary least-squares fit of the model to the identification files leaves the
  // smallest residual RMS; with --loto, per fold on its training files. Given, it replaces
  // filter_hz; empty: filter_hz.
  std::vector<double> filter_hz_choices;
  // [data] kinematics_delay [s]: how much later the q, q̇ columns are recorded than the torques
  // they belong to (a sensor or logging latency). The torque of row s is fitted with the
  // kinematics read kinematics_delay / dt rows later (data::ReadAhead); rows that would read past
  // a file's end are dropped. Negative: the torques lag.
  double kinematics_delay = 0.0;
  // [data] kinematics_delay_choices: kinematics_delay is chosen among these [s] by the OLS fit,
  // as filter_hz (after it, at the chosen cut-off; with --loto per fold). Replaces
  // kinematics_delay; empty: kinematics_delay.
  std::vector<double> kinematics_delay_choices;
  // [model] spring_joints_choices: which joints get a spring k·q is chosen among these sets (as
  // written: "none", "all", or joint names separated by spaces, commas or '+') as the one whose
  // ordinary least-squares fit predicts each identification file best from the others (leave
  // one file out; a term that only fits one file's noise does not help the others). After the
  // cut-off and the delay; with --loto, per fold on its training files. Replaces
  // model.spring_joints; empty: model.spring_joints.
  std::vector<std::string> spring_choice_names;
  std::vector<std::shared_ptr<const ChainModel>> spring_choices;  // the chain of each
  double dt = 0.0;                                     // [data] dt [s]; 0: the reader's estimate
  data::OnBadRow on_bad_row = data::OnBadRow::kError;  // [data] on_bad_row
  std::string params_out;  // [output] params: parameter file for `dynid rbd --params`
  std::string urdf_out;    // [output] urdf: the URDF with identified inertials
};

// Reads and checks the configuration; `overrides` are "key=value" (as `--set`). Throws
// dynid::Error naming the file and the key for unknown keys, wrong types and bad values.
IdentifyConfig LoadIdentifyConfig(const std::string& path,
                                  const std::vector<std::string>& overrides = {});

struct IdentifyResult {
  std::string report;                // Ceres summary, parameter table, RMSE/R²
  nlohmann::json json;               // the document described above
  JointModuleSummary joint;          // kind = "single_joint"
  ChainIdentificationSummary chain;  // kind = "chain"
  // kind = "chain": ClosestFullParameters to the URDF's, or the consistent fit's π
  Eigen::VectorXd full_parameters;
  // kind = "chain": links the URDF write-back left alone; "single_joint": physically odd
  // estimates (negative friction) and a residual mean that suggests a missing offset.
  std::vector<std::string> warnings;
  // kind = "single_joint": measured and fitted torque per sample, identification data then
  // validation data (`validation` marks the latter); ResidualsCsv writes them.
  Eigen::VectorXd measured, fitted;
  std::vector<bool> validation;
};

// "sample,validation,measured,fitted,residual" rows of a single-joint result (sample counts
// from 0 in each set; validation 0/1). Throws dynid::Error for a chain result.
std::string ResidualsCsv(const IdentifyResult& result);

// `dynid plot identify`: the figure "identification" of a ResidualsCsv file: panels "fit
// (identification)" (series "measured", "fitted" against sample) and "residuals
// (identification)" (series "residual"), then the same two for the validation rows if any.
// Throws dynid::Error naming the file and line of a malformed row.
std::vector<plot::Figure> IdentifyFigures(const std::string& residuals_csv);

// Reads the data files, identifies, evaluates on the validation files. Throws dynid::Error
// naming the file and column for missing columns.
IdentifyResult RunIdentify(const IdentifyConfig& config);

// kind = "chain": leave-one-trajectory-out. For each data file, identify on the others and
// evaluate on it, also the URDF model's torques (no friction, no spring) on it.
struct LotoFold {
  std::string file;                        // the held-out file's name
  stats::RegressionMetrics identified;     // on the held-out file
  stats::RegressionMetrics urdf;           // the URDF-parameter RBD model on it
  double filter_hz = 0.0;                  // the fold's q̈ cut-off (filter_hz_choices: its choice)
  double kinematics_delay = 0.0;           // the fold's (kinematics_delay_choices: its choice)
  std::vector<std::string> spring_joints;  // the fold's (spring_joints_choices: its choice)
};
struct LotoResult {
  std::vector<std::string> joints;
  std::vector<LotoFold> folds;
  std::string report;  // per fold mean MAE, per-joint MAE tables, means over folds
  // null, by json's value_t constructor: json's noexcept default constructor calls that
  // (possibly throwing) one, so bugprone-exception-escape would fault this struct's implicit
  // noexcept default constructor; this one is not noexcept.
  nlohmann::json json = nlohmann::json(nlohmann::json::value_t::null);
};
// Throws dynid::Error unless kind = "chain" with at least 3 data files.
LotoResult RunIdentifyLoto(const IdentifyConfig& config);

// Replaces each ${NAME} in `value` by the environment variable NAME. Throws dynid::Error
// "<source>: key '<key>': environment variable NAME is not set".
std::string ExpandEnvironment(const std::string& value, const std::string& source,
                              const std::string& key);

}  // namespace dynid::ident

#endif  // DYNID_IDENT_IDENTIFY_H_
