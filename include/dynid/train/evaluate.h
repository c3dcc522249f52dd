// Evaluation and prediction with a trained model on any recordings with the model's columns
// (`dynid eval`, `dynid predict`): every window of every file is predicted, outputs are mapped
// back to their units (and τ_RBD added back for ESID models), and the metrics are computed per
// file and over all files.
#ifndef DYNID_TRAIN_EVALUATE_H_
#define DYNID_TRAIN_EVALUATE_H_

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/stats/metrics.h"
#include "dynid/train/model_store.h"

namespace dynid::train {

struct EvaluationOptions {
  data::OnBadRow on_bad_row = data::OnBadRow::kError;
  int batch = 1024;
  // > 0: contact detection by prediction error (the hexapod study's Fig. 7): per file, the
  // first target row where |predicted − measured| of any output exceeds it.
  double threshold = 0.0;
  // ESID models: shrink the learned residual where the inputs leave the training data
  // (ShrinkOutsideEnvelope). Needs a model file with an input envelope.
  bool shrink_outside = false;
  // ESID models: shrink the learned residual where the target row is far from every training
  // row (ShrinkFarFromSupport). Needs a model file with an input support; not with
  // shrink_outside.
  bool shrink_far = false;
};

struct FilePrediction {
  std::string name;
  std::vector<Eigen::Index> rows;  // target row of each window (0-based data row)
  Eigen::MatrixXd predicted;       // windows × outputs, in the outputs' units
  Eigen::MatrixXd measured;        // windows × outputs
  // ESID: the τ_RBD each prediction adds back (windows × outputs); empty for other models.
  Eigen::MatrixXd baseline;
  // Ensembles: the standard deviation over the members of each prediction (windows × outputs);
  // empty for one model.
  Eigen::MatrixXd spread;
  // EvaluationOptions::shrink_outside or shrink_far: the gain each window's residual was
  // multiplied by.
  Eigen::VectorXd gain;
  // EvaluationOptions::shrink_far: each window's distance to the nearest training row (in the
  // support's units; ℓ = InputSupport::length).
  Eigen::VectorXd distance;
};

// Input-distance shrinkage of an ESID prediction (issue 17: a residual that is shrunk towards
// zero where the input is far from the training data). Each window's residual over τ_RBD is
// multiplied by 1 / (1 + d²), d² = Σ_i (e_i / s_i)², where e_i is how far input i of the target
// row lies outside the training range [min_i, max_i] and s_i its training standard deviation:
// inside the range the residual is kept whole, one standard deviation outside it is halved,
// and far from the training data the rigid-body model is left. An input whose training
// spread is zero makes any excess infinite (gain 0). `t` is the trajectory the windows of `p`
// were predicted from, with the model's input columns; `inputs` their names.
void ShrinkOutsideEnvelope(const InputEnvelope& envelope, const std::vector<std::string>& inputs,
                           const data::Trajectory& t, FilePrediction* p);

// Nearest-row shrinkage of an ESID prediction (issue 17; input_support.h). Each window's
// residual over τ_RBD is multiplied by SupportGain(d) = 1 / (1 + max(d/ℓ − 1, 0)²), d the
// distance of the target row's (q, q̇) to the nearest training row in training standard
// deviations and ℓ the distance that 95% of a held-out training trajectory keeps: a motion
// like the training data keeps its residual, one twice as far as that is halved, and far from
// every training row the rigid-body model is left. Unlike ShrinkOutsideEnvelope it sees a
// motion that stays inside each column's range but combines the columns anew.
void ShrinkFarFromSupport(const InputSupport& support, const data::Trajectory& t,
                          FilePrediction* p);

// How an ensemble's members are combined (CombinePredictions).
enum class EnsembleCombine {
  kMean,  // the mean of the members' predictions
  // ESID: τ_RBD + r̄ · r̄² / (r̄² + s²) per output and sample, r̄ the members' mean residual
  // (prediction − τ_RBD) and s their spread: where the members disagree (motions unlike the
  // training data) the residual shrinks towards zero and the rigid-body model is left; where
  // they agree it is kept (a Wiener-filter gain with the spread as noise). Other models: kMean.
  kShrink,
};
inline constexpr EnsembleCombine kAllEnsembleCombines[] = {EnsembleCombine::kMean,
                                                           EnsembleCombine::kShrink};
EnsembleCombine StringToEnsembleCombine(const std::string& name);  // "mean" | "shrink"
const char* EnsembleCombineToString(EnsembleCombine c);

struct Evaluation {
  std::vector<std::string> outputs;
  stats::RegressionMetrics overall;
  std::vector<std::pair<std::string, stats::RegressionMetrics>> per_file;  // in file order
  std::int64_t windows = 0;
  // Rows that on_bad_row = kSkip dropped, with the error each would have raised: a result over
  // fewer rows than the files hold says so (issue 19).
  std::vector<std::string> dropped;
  // Ensembles: the members, how they were combined, and the mean spread per output (the
  // uncertainty the members' disagreement gives, in the outputs' units).
  int members = 1;
  std::string combine;
  std::vector<double> spread_mean;
  // EvaluationOptions::shrink_outside: the mean gain over all windows (1: every target row
  // inside the training range), and per file (per_file's order).
  bool shrink_outside = false;
  bool shrink_far = false;  // EvaluationOptions::shrink_far (gain_mean as above)
  double gain_mean = 1.0;
  std::vector<double> file_gain_mean;
  // EvaluationOptions::threshold > 0: per file (per_file's order), the first target row whose
  // error exceeds it, −1 where none does.
  double threshold = 0.0;
  std::vector<Eigen::Index> exceeds_row;
};

// The first of `p`'s target rows where |predicted − measured| of any output exceeds
// `threshold`; −1 if none.
Eigen::Index FirstExceedance(const FilePrediction& p, double threshold);

// Predicts every window of every trajectory of `given`.
std::vector<FilePrediction> PredictDataset(const TrainedModel& model, const data::Dataset& given,
                                           const EvaluationOptions& options);

// One prediction from the members' predictions of the same dataset (same files, windows and
// outputs), with their spread. Throws dynid::Error when the members do not match.
std::vector<FilePrediction> CombinePredictions(
    const std::vector<std::vector<FilePrediction>>& members, EnsembleCombine combine);

// Throws dynid::Error unless the models have the same outputs (in the same order) and the
// same configuration: what CombinePredictions needs of its members.
void CheckEnsembleMembers(const std::vector<const TrainedModel*>& models);

// Reads `paths` (files or folders) and evaluates the model on them.
Evaluation Evaluate(const TrainedModel& model, const std::vector<std::string>& paths,
                    const EvaluationOptions& options);
// The same for an ensemble of models with the same outputs and window (one model: as above).
// The Evaluation's spread_mean is the members' mean spread per output.
Evaluation Evaluate(const std::vector<const TrainedModel*>& models,
                    const std::vector<std::string>& paths, const EvaluationOptions& options,
                    EnsembleCombine combine);

// The JSON object of `dynid eval --json`: {"outputs", "mae", "mae_mean", "rmse", "r2",
// "r2_mean", "r2_global", "per_file": {name: {same fields}}, "windows", "dropped_rows"}.
std::string EvaluationJson(const Evaluation& e);
// A readable table of the same numbers.
std::string EvaluationTable(const Evaluation& e);

// CSV of predictions beside measurements: row, then <out>_pred and <out> for each output (and
// <out>_spread after them for an ensemble, then shrink_gain when the residual was shrunk, and
// support_distance after it for shrink_far).
std::string PredictionCsv(const FilePrediction& p, const std::vector<std::string>& outputs);

}  // namespace dynid::train

#endif  // DYNID_TRAIN_EVALUATE_H_
