// `dynid observe`: the momentum observer over a recorded single-joint trajectory (the joint
// module study's external-torque estimate, its Section 4 and Table VI). Reads q, q̇ and the
// motor signal τ (torque, or current with parameters identified in current units) from a text
// or HDF5 recording, writes the residual r per sample, and compares it with a measured
// external torque (the study's torque sensor; the simulator's brake_torque) when given.
#ifndef DYNID_OBSERVER_OBSERVE_FILE_H_
#define DYNID_OBSERVER_OBSERVE_FILE_H_

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dynid/data/reader.h"
#include "dynid/observer/dynamics_model.h"
#include "dynid/plot/figure.h"

namespace dynid::observer {

struct ObserveFileOptions {
  std::string data;  // recording (text or HDF5, one trajectory)
  std::string q = "q_joint";
  std::string qd = "qd_joint";
  std::string tau = "current";  // the motor signal in the parameters' units
  std::string external;         // measured external torque column ("" = none)
  StribeckJointModel::Parameters model;
  double gain = 50.0;      // K_O [1/s]
  double dt = 0.0;         // 0: from the recording (its t column or estimate)
  double threshold = 0.0;  // contact threshold on |r · scale| (0 = no detection)
  double scale = 1.0;      // r · scale is compared with `external` (e.g. K_t: current → Nm)
  data::OnBadRow on_bad_row = data::OnBadRow::kError;
  std::string out;  // CSV written atomically: t, r, r_scaled[, external] ("" = none)

  bool IsValid(std::string* error) const;
};

struct ObserveFileSummary {
  std::int64_t samples = 0;
  double dt = 0.0;
  // Against `external` (NaN without it): RMSE and R² of r · scale.
  double rmse = 0.0;
  double r2 = 0.0;
  bool contact = false;
  double contact_time = 0.0;
  nlohmann::ordered_json ToJson() const;
  std::string Report() const;
};

// Reads the parameters of a `dynid identify` single-joint result (its --json or --out file:
// parameters.{I, f_c, f_v[, f_s, v_s, delta]}.value) into `model`, keeping sign_epsilon.
// Throws dynid::Error naming the file and the missing key.
void ReadIdentifiedParameters(const std::string& path, StribeckJointModel::Parameters* model);

// Runs the observer over options.data. Throws dynid::Error naming file and column on bad input.
ObserveFileSummary ObserveFile(const ObserveFileOptions& options);

// A learned estimate of the same external torque to draw beside the observer's: a `dynid
// predict` CSV (row, <out>_pred, <out>, ...; rows at the residual file's sampling period).
struct EstimateCsv {
  std::string label;  // e.g. "BPNN"
  std::string path;
};

// `dynid plot observe`: the figure "external_torque" of an ObserveFile --out CSV (t, r,
// r_scaled[, external]): the measured external torque, the observer's r · scale and each
// estimate against time, and (with the measured torque) each one's error: the joint-module
// study's Figs. 12–13. At most 5,000 points per series are drawn (every k-th sample).
std::vector<plot::Figure> ObserverFigures(const std::string& residual_csv,
                                          const std::vector<EstimateCsv>& estimates);

}  // namespace dynid::observer

#endif  // DYNID_OBSERVER_OBSERVE_FILE_H_
