// Models that map a window of input samples to the outputs at one instant (many-to-one), the
// form of every network in the studies; kind lstm also runs sequence to sequence (`series`). The
// trainer gathers a batch of B windows of `steps = past + 1 + future` samples of `num_inputs`
// columns in the layout the model asks for, and the model returns num_outputs × B. Models own their
// parameters (a ParameterStore) and keep no per-call state: activations live on the caller's tape,
// other per-call resources (the BRNN's second thread) in the caller's Workspace.
#ifndef DYNID_NN_MODEL_H_
#define DYNID_NN_MODEL_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "dynid/ad/parallel.h"
#include "dynid/nn/activation.h"
#include "dynid/nn/parameters.h"

namespace dynid::nn {

enum class InputLayout {
  // num_inputs × (steps · B): step k of window b in column k·B + b (recurrent models).
  kSequence,
  // (steps · num_inputs) × B: window b flattened step by step into column b (dense models).
  kFlat,
};

// The model kinds, as the configuration and model files spell them: brnn | gru | brnn_lstm |
// lstm | mlp | relu (networks, CreateModel) | ols | poly (nn::LinearModel, fitted in closed form).
enum class ModelKind { kBrnn, kGru, kBrnnLstm, kLstm, kMlp, kRelu, kOls, kPoly };
// Every kind, in the order the documentation and the error messages list them.
inline constexpr ModelKind kAllModelKinds[] = {
    ModelKind::kBrnn, ModelKind::kGru,  ModelKind::kBrnnLstm, ModelKind::kLstm,
    ModelKind::kMlp,  ModelKind::kRelu, ModelKind::kOls,      ModelKind::kPoly};

const char* ModelKindToString(ModelKind kind);
// Throws dynid::Error naming the allowed spellings.
ModelKind StringToModelKind(std::string_view s);

struct ModelConfig {
  ModelKind kind = ModelKind::kBrnn;  // a network kind (not ols / poly)
  int num_inputs = 0;
  int num_outputs = 0;
  int past = 5;
  int future = 5;
  std::vector<int> units{64};  // recurrent sizes (per direction for brnn)
  std::vector<int> hidden;     // dense hidden widths
  Activation activation = Activation::kTanh;
  double leaky_slope = 0.01;
  double dropout = 0.0;
  std::uint64_t seed = 1;  // initial weights
  // Threads a forward/backward pass may use: with 2 or more, the BRNN's two directions run in
  // parallel (for batches of kMinParallelBatch windows or more). A run-time setting, not part
  // of the model file.
  int threads = 1;
  // Sequence to sequence (kind lstm only, past = future = 0): x holds B series of T steps in
  // the kSequence layout (T = x.cols() / B, shorter series right-padded) and Forward returns
  // num_outputs × (T · B), column t·B + b the outputs at step t of series b.
  bool series = false;

  int steps() const { return past + 1 + future; }
  bool IsValid(std::string* error) const;
};

class Workspace;

// Per-forward settings.
struct ForwardContext {
  bool training = false;  // dropout on
  std::uint64_t dropout_seed = 0;
  // The caller's per-call resources; null (or a workspace made for another model) runs the
  // whole pass on the calling thread, with bitwise the same result.
  Workspace* workspace = nullptr;
};

// ν_ISS and ν_δISS of one GRU (algorithms.md section 1): stable when negative.
struct GruStability {
  std::string layer;
  double nu_iss = 0.0;
  double nu_diss = 0.0;
};

template <typename Scalar>
class Model {
 public:
  explicit Model(ModelConfig config) : config_(std::move(config)) {}
  virtual ~Model() = default;
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

  const ModelConfig& config() const { return config_; }
  virtual InputLayout layout() const = 0;
  // x in layout(); returns num_outputs × batch.
  virtual ad::Var<Scalar> Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                                  const ForwardContext& context) const = 0;
  // GRU layers' stability residuals (empty for models without GRUs).
  virtual std::vector<GruStability> Stability() const { return {}; }
  // Differentiable penalty Σ_layers max(ν + margin, 0) with ν = ν_ISS or ν_δISS, as a 1 × 1
  // Var, or an invalid Var when the model has no GRU.
  virtual ad::Var<Scalar> StabilityPenalty(ad::Tape<Scalar>& tape, bool diss, Scalar margin) const {
    (void)tape, (void)diss, (void)margin;
    return {};
  }

  ParameterStore<Scalar>& parameters() { return parameters_; }
  const ParameterStore<Scalar>& parameters() const { return parameters_; }

  // True when Forward runs part of a pass on the workspace's worker thread (the BRNN's two
  // directions with config.threads >= 2).
  virtual bool UsesWorker() const { return false; }

 protected:
  ModelConfig config_;
  ParameterStore<Scalar> parameters_;
};

// Per-call resources of a model, kept apart from its parameters as Pinocchio keeps Data apart
// from Model: the model stays const and shareable, and each caller (a training step, a
// prediction thread) holds its own workspace, used by one pass at a time.
class Workspace {
 public:
  Workspace() = default;
  template <typename Scalar>
  explicit Workspace(const Model<Scalar>& model) {
    Prepare(model);
  }
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  // Adds what `model` needs and this workspace lacks (nothing once it has it).
  template <typename Scalar>
  void Prepare(const Model<Scalar>& model) {
    if (model.UsesWorker() && worker_ == nullptr) worker_ = std::make_unique<ad::ParallelWorker>();
  }
  // The second thread, which an optimiser step may also borrow between passes; null when no
  // model prepared here uses one.
  ad::ParallelWorker* worker() const { return worker_.get(); }

 private:
  std::unique_ptr<ad::ParallelWorker> worker_;
};

// Builds the model `config.kind` with freshly initialised weights (seeded by config.seed).
// Throws dynid::Error for an unknown kind or invalid configuration.
template <typename Scalar>
std::unique_ptr<Model<Scalar>> CreateModel(const ModelConfig& config);

}  // namespace dynid::nn

#endif  // DYNID_NN_MODEL_H_
