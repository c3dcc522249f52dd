// Recurrent many-to-one models on a window of `steps = past + 1 + future` samples centred on
// the target instant t (input layout kSequence, see model.h).
//
// Brnn — the Baxter study's network as its public code builds it (algorithms.md section 9):
//   a forward GRU reads the window from its first sample up to and including t, a backward
//   GRU from its last sample back to t; the two final states are concatenated and a dense
//   layer outputs the torques at t. Parameters "gru_fwd/{W,U,b}", "gru_bwd/{W,U,b}",
//   "output/{W,b}". With LSTM cells (kind brnn_lstm): "lstm_fwd/…", "lstm_bwd/…".
// UniGru — kind gru: the forward half only (past + t).
// LstmStack — kind lstm (the hydraulic-arm study): stacked LSTM layers over the whole window,
//   the last layer's final h, optional dense hidden layers (with dropout), linear output.
//   Parameters "lstm0/{W,U,b}", …, "dense0/{W,b}", …, "output/{W,b}". With config.series
//   (model.h) the stack runs over whole series and the head applies to the h of every step.
// Initialisation as Keras: Glorot uniform input weights, orthogonal recurrent weights,
// zero biases except the LSTM forget gate (1).
#ifndef DYNID_NN_RECURRENT_MODELS_H_
#define DYNID_NN_RECURRENT_MODELS_H_

#include <string>
#include <vector>

#include "dynid/nn/dense.h"
#include "dynid/nn/model.h"

namespace dynid::nn {

// Parameters of one GRU or LSTM cell in the fused layout of ad/recurrent.h.
template <typename Scalar>
struct RecurrentCell {
  std::string name;
  ad::Parameter<Scalar>* W = nullptr;  // gates·n × n_in
  ad::Parameter<Scalar>* U = nullptr;  // gates·n × n
  ad::Parameter<Scalar>* b = nullptr;  // gates·n × 1
  int units = 0;
  bool lstm = false;

  static RecurrentCell Create(ParameterStore<Scalar>& store, const std::string& name, int in,
                              int units, bool lstm, Rng& rng);
};

// Below this batch size the BRNN runs both directions on the calling thread: handing a GRU
// sequence of one window to another core costs more than computing it.
inline constexpr int kMinParallelBatch = 8;

template <typename Scalar>
class Brnn : public Model<Scalar> {
 public:
  explicit Brnn(const ModelConfig& config);  // kind brnn or brnn_lstm
  InputLayout layout() const override { return InputLayout::kSequence; }
  ad::Var<Scalar> Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                          const ForwardContext& context) const override;
  std::vector<GruStability> Stability() const override;
  ad::Var<Scalar> StabilityPenalty(ad::Tape<Scalar>& tape, bool diss, Scalar margin) const override;
  // GRU directions with config.threads >= 2 run in parallel (forward and backward pass) on the
  // workspace's worker, for batches of kMinParallelBatch windows or more.
  bool UsesWorker() const override { return !fwd_.lstm && this->config_.threads >= 2; }

 private:
  RecurrentCell<Scalar> fwd_, bwd_;
  Dense<Scalar> output_;
};

template <typename Scalar>
class UniGru : public Model<Scalar> {
 public:
  explicit UniGru(const ModelConfig& config);
  InputLayout layout() const override { return InputLayout::kSequence; }
  ad::Var<Scalar> Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                          const ForwardContext& context) const override;
  std::vector<GruStability> Stability() const override;
  ad::Var<Scalar> StabilityPenalty(ad::Tape<Scalar>& tape, bool diss, Scalar margin) const override;

 private:
  std::vector<RecurrentCell<Scalar>> layers_;
  Dense<Scalar> output_;
};

template <typename Scalar>
class LstmStack : public Model<Scalar> {
 public:
  explicit LstmStack(const ModelConfig& config);
  InputLayout layout() const override { return InputLayout::kSequence; }
  ad::Var<Scalar> Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                          const ForwardContext& context) const override;

 private:
  std::vector<RecurrentCell<Scalar>> layers_;
  std::vector<Dense<Scalar>> dense_;  // hidden, then output
};

}  // namespace dynid::nn

#endif  // DYNID_NN_RECURRENT_MODELS_H_
