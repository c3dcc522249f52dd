// Small trained models with hand-set weights, for tests whose expected numbers are worked out by
// hand, and a recording they predict.
#ifndef DYNID_TESTS_TRAIN_HAND_MODELS_H_
#define DYNID_TESTS_TRAIN_HAND_MODELS_H_

#include <filesystem>
#include <fstream>
#include <string>

#include "dynid/train/model_store.h"

namespace dynid::train::test_models {

// ols on the flattened window of past 1:
//   tau(t) = 1·q(t-1) + 2·v(t-1) + 3·q(t) + 4·v(t) + 0.5.
inline TrainedModel HandLinearModel() {
  TrainedModel m;
  m.kind = ModelKind::kOls;
  m.columns.inputs = {"q", "v"};
  m.columns.outputs = {"tau"};
  m.window.past = 1;
  m.window.future = 0;
  m.input_scaling.kind = io::ScalingKind::kNone;
  m.output_scaling.kind = io::ScalingKind::kNone;
  nn::LinearModel lm;
  lm.Set(4, false, (Eigen::MatrixXd(1, 4) << 1, 2, 3, 4).finished(),
         Eigen::VectorXd::Constant(1, 0.5));
  m.linear = std::move(lm);
  return m;
}

// Three samples: HandLinearModel predicts 11.5 (row 1) and 17.5 (row 2) against the measured
// 12 and 20: errors 0.5 and 2.5.
inline std::filesystem::path WriteHandRecording(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / "rec.csv";
  std::ofstream(path) << "q,v,tau\n1,0,10\n2,1,12\n3,1,20\n";
  return path;
}

}  // namespace dynid::train::test_models

#endif  // DYNID_TESTS_TRAIN_HAND_MODELS_H_
