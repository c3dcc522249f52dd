// The hexapod study's baseline dynamic model (its ref. [6]; eq. 1–2 with Tables 1–2) as a
// predictor of the joint positions, the task its regressors learn: from the n most recent
// measured positions θ_real and the commanded θ_des, the positions m samples ahead.
//
// The state at the last measurement is a least-squares quadratic through the n samples (θ and
// θ̇ at its end; the study: "the value of the dynamic variables can be estimated from at least
// three recent position samples"); then the leg's rigid-rod dynamics (1) and the servos' (2)
// under their P controller on the quantised position are integrated with Euler's method at the
// control rate (the study's 1 kHz) for m sample periods, the last command held:
//   (M(q) + J/R²) q̈ = sat(k_P (θ_des − ⌊q⌉)) K/(R_a R) − (B + K²/R_a)/R² q̇ − C(q, q̇) q̇ − G(q)
//                    − (F/R) sgn q̇      (dry friction: the velocity stops at zero when it can)
// It is the model `dynid simulate hexapod_leg` integrates (in MuJoCo), with its nominal
// parameters: on the modified legs it knows nothing of the change, as the study's baseline
// (unless told: simulate's keys set its masses and rubber bands; the loose tibia is refused).
#ifndef DYNID_SIM_HEXAPOD_BASELINE_H_
#define DYNID_SIM_HEXAPOD_BASELINE_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/model.h"
#include "dynid/sim/hexapod_leg.h"
#include "dynid/stats/metrics.h"

namespace dynid::sim {

// The predictor with its workspace (not shareable between threads).
class HexapodBaseline {
 public:
  // `history` (n ≥ 2) measurements every `dt` seconds; predicts `horizon` (m ≥ 1) samples on.
  HexapodBaseline(const HexapodLegOptions& leg, int history, int horizon, double dt);

  // θ_real `horizon` samples after the last column of `real` (3 × history: coxa, femur, tibia
  // rows; oldest column first), the servos commanded `des` throughout. Allocates nothing.
  Eigen::Vector3d Predict(const Eigen::Ref<const Eigen::Matrix3Xd>& real,
                          const Eigen::Vector3d& des);

  int history() const { return history_; }
  int horizon() const { return horizon_; }
  int steps() const { return steps_; }  // Euler steps per prediction
  std::string Description() const;

 private:
  rbd::Model model_;
  rbd::Data data_;
  AX12Servo servo_;
  HexapodLegModification modification_;  // masses (in model_) and rubber bands; no loose tibia
  int history_, horizon_, steps_;
  double h_;                                             // Euler step [s]
  Eigen::VectorXd position_weights_, velocity_weights_;  // the quadratic fit's, per sample
};

struct HexapodBaselineOptions {
  std::string config;                  // a `dynid simulate hexapod_leg` TOML (leg.*, servo.*, ...)
  std::vector<std::string> overrides;  // "key=value", as simulate's --set
  std::vector<std::string> data;       // recordings (files or folders)
  int history = 4;                     // the study's n
  int horizon = 2;                     // the study's m
  std::string des = "theta_des_{joint}";
  std::string real = "theta_real_{joint}";
  data::OnBadRow on_bad_row = data::OnBadRow::kError;
  // > 0: contact detection (the study's Fig. 7): per file, the first target row where the
  // error of any joint exceeds it.
  double threshold = 0.0;
  bool IsValid(std::string* error) const;
};

struct HexapodBaselineSummary {
  std::vector<std::string> outputs;  // the θ_real columns predicted
  std::vector<std::pair<std::string, stats::RegressionMetrics>> per_file;
  std::vector<Eigen::Index> exceeds_row;  // with a threshold: per file, −1 for none
  double threshold = 0.0;
  stats::RegressionMetrics overall{};
  std::int64_t predictions = 0;
  double microseconds_per_prediction = 0.0;  // mean, one core
  std::string model;
  nlohmann::ordered_json ToJson() const;
  std::string Report() const;
};

// Reads the leg's configuration strictly (simulate's keys; an unknown key names the file) and
// the recordings, and predicts every sample that has `history` measurements before it and
// `horizon` after: the same windows as a regressor with past = n − 1, offset = m.
HexapodBaselineSummary RunHexapodBaseline(const HexapodBaselineOptions& options);

}  // namespace dynid::sim

#endif  // DYNID_SIM_HEXAPOD_BASELINE_H_
