#include "dynid/nn/recurrent_models.h"

#include <fmt/format.h>

#include "dynid/ad/ops.h"
#include "dynid/ad/recurrent.h"
#include "dynid/core/error.h"
#include "dynid/nn/gru_stability.h"

namespace dynid::nn {
namespace {

void CheckConfig(const ModelConfig& config, const char* kind) {
  std::string error;
  if (!config.IsValid(&error)) throw Error(fmt::format("{}: {}", kind, error));
  if (config.units.empty())
    throw Error(fmt::format("{}: needs at least one recurrent layer", kind));
}

template <typename Scalar>
void CheckInput(const char* kind, const ad::Var<Scalar>& x, int batch, const ModelConfig& c) {
  if (x.rows() != c.num_inputs || x.cols() != c.steps() * batch) {
    throw Error(fmt::format("{}: input is {}x{}, expected {}x{} ({} steps of {} windows)", kind,
                            x.rows(), x.cols(), c.num_inputs, c.steps() * batch, c.steps(), batch));
  }
}

template <typename Scalar>
GruStability StabilityOf(const RecurrentCell<Scalar>& cell) {
  GruStabilityBounds b = ComputeGruStability(cell.W->value().template cast<double>(),
                                             cell.U->value().template cast<double>(),
                                             cell.b->value().template cast<double>());
  return {cell.name, b.nu_iss, b.nu_diss};
}

template <typename Scalar>
ad::Var<Scalar> PenaltyOf(ad::Tape<Scalar>& tape, const RecurrentCell<Scalar>& cell, bool diss,
                          Scalar margin) {
  ad::Var<Scalar> nu =
      GruStabilityResidual(tape.Param(*cell.W), tape.Param(*cell.U), tape.Param(*cell.b), diss);
  ad::Var<Scalar> shifted = ad::Add(nu, tape.Filled(1, 1, margin));
  return ad::Relu(shifted);
}

// Creates the cells "<prefix>0", "<prefix>1", … of config.units, each reading the previous one's
// state (the first the inputs); returns the last one's size.
template <typename Scalar>
int StackCells(const ModelConfig& config, const char* prefix, bool lstm, Rng& rng,
               ParameterStore<Scalar>* store, std::vector<RecurrentCell<Scalar>>* layers) {
  int in = config.num_inputs;
  for (size_t i = 0; i < config.units.size(); ++i) {
    layers->push_back(RecurrentCell<Scalar>::Create(*store, fmt::format("{}{}", prefix, i), in,
                                                    config.units[i], lstm, rng));
    in = config.units[i];
  }
  return in;
}

}  // namespace

template <typename Scalar>
RecurrentCell<Scalar> RecurrentCell<Scalar>::Create(ParameterStore<Scalar>& store,
                                                    const std::string& name, int in, int units,
                                                    bool lstm, Rng& rng) {
  const int gates = lstm ? 4 : 3;
  RecurrentCell cell;
  cell.name = name;
  cell.units = units;
  cell.lstm = lstm;
  // Keras initialises the kernel (n_in × gates·n) as one Glorot matrix and the recurrent
  // kernel (n × gates·n) as one orthogonal matrix; these are their transposes.
  cell.W = &store.Add(name + "/W", GlorotUniform<Scalar>(gates * units, in, rng));
  cell.U = &store.Add(name + "/U", Orthogonal<Scalar>(gates * units, units, rng));
  ad::MatrixX<Scalar> b = ad::MatrixX<Scalar>::Zero(gates * units, 1);
  if (lstm) b.middleRows(units, units).setOnes();  // forget-gate bias 1 (Jozefowicz 2015)
  cell.b = &store.Add(name + "/b", std::move(b));
  return cell;
}

// ---- Brnn -----------------------------------------------------------------------------------

template <typename Scalar>
Brnn<Scalar>::Brnn(const ModelConfig& config) : Model<Scalar>(config) {
  CheckConfig(config, "brnn");
  const bool lstm = config.kind == ModelKind::kBrnnLstm;
  const std::string cell = lstm ? "lstm" : "gru";
  Rng rng(config.seed);
  const int n = config.units.front();
  fwd_ = RecurrentCell<Scalar>::Create(this->parameters_, cell + "_fwd", config.num_inputs, n, lstm,
                                       rng);
  bwd_ = RecurrentCell<Scalar>::Create(this->parameters_, cell + "_bwd", config.num_inputs, n, lstm,
                                       rng);
  output_ = Dense<Scalar>(this->parameters_, "output", 2 * n, config.num_outputs,
                          Activation::kLinear, static_cast<Scalar>(0), rng);
}

template <typename Scalar>
ad::Var<Scalar> Brnn<Scalar>::Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                                      const ForwardContext& context) const {
  const ModelConfig& c = this->config_;
  CheckInput("brnn", x, batch, c);
  const int n = fwd_.units;
  const int past_steps = c.past + 1;      // window start .. t
  const int future_steps = c.future + 1;  // t .. window end, read backwards
  const ad::Var<Scalar> past = ad::SliceCols(x, 0, past_steps * batch);
  const ad::Var<Scalar> future = ad::SliceCols(x, c.past * batch, future_steps * batch);
  ad::Var<Scalar> h;
  if (!fwd_.lstm) {
    const ad::Var<Scalar> x0 = tape.Filled(n, batch, static_cast<Scalar>(0));
    ad::GruSequenceArgs<Scalar> a{
        past, x0, tape.Param(*fwd_.W), tape.Param(*fwd_.U), tape.Param(*fwd_.b), past_steps, false};
    ad::GruSequenceArgs<Scalar> b{
        future,       x0,  tape.Param(*bwd_.W), tape.Param(*bwd_.U), tape.Param(*bwd_.b),
        future_steps, true};
    const bool parallel =
        batch >= kMinParallelBatch && UsesWorker() && context.workspace != nullptr;
    h = ad::GruSequencePair(a, b, parallel ? context.workspace->worker() : nullptr);
  } else {
    const ad::Var<Scalar> s0 = tape.Filled(2 * n, batch, static_cast<Scalar>(0));
    ad::SequenceOptions reverse;
    reverse.reverse = true;
    const ad::Var<Scalar> sf = ad::LstmSequence(past, s0, tape.Param(*fwd_.W), tape.Param(*fwd_.U),
                                                tape.Param(*fwd_.b), past_steps);
    const ad::Var<Scalar> sb =
        ad::LstmSequence(future, s0, tape.Param(*bwd_.W), tape.Param(*bwd_.U), tape.Param(*bwd_.b),
                         future_steps, reverse);
    h = ad::ConcatRows(ad::SliceRows(sf, 0, n), ad::SliceRows(sb, 0, n));
  }
  return output_.Forward(tape, h);
}

template <typename Scalar>
std::vector<GruStability> Brnn<Scalar>::Stability() const {
  if (fwd_.lstm) return {};
  return {StabilityOf(fwd_), StabilityOf(bwd_)};
}

template <typename Scalar>
ad::Var<Scalar> Brnn<Scalar>::StabilityPenalty(ad::Tape<Scalar>& tape, bool diss,
                                               Scalar margin) const {
  if (fwd_.lstm) return {};
  return ad::Add(PenaltyOf(tape, fwd_, diss, margin), PenaltyOf(tape, bwd_, diss, margin));
}

// ---- UniGru ---------------------------------------------------------------------------------

template <typename Scalar>
UniGru<Scalar>::UniGru(const ModelConfig& config) : Model<Scalar>(config) {
  CheckConfig(config, "gru");
  Rng rng(config.seed);
  const int in = StackCells(config, "gru", false, rng, &this->parameters_, &layers_);
  output_ = Dense<Scalar>(this->parameters_, "output", in, config.num_outputs, Activation::kLinear,
                          static_cast<Scalar>(0), rng);
}

template <typename Scalar>
ad::Var<Scalar> UniGru<Scalar>::Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x, int batch,
                                        const ForwardContext& /*context*/) const {
  const ModelConfig& c = this->config_;
  CheckInput("gru", x, batch, c);
  const int steps = c.past + 1;
  ad::Var<Scalar> h = ad::SliceCols(x, 0, steps * batch);
  for (size_t i = 0; i < layers_.size(); ++i) {
    const RecurrentCell<Scalar>& cell = layers_[i];
    ad::SequenceOptions o;
    o.output = i + 1 < layers_.size() ? ad::SequenceOutput::kAll : ad::SequenceOutput::kFinal;
    h = ad::GruSequence(h, tape.Filled(cell.units, batch, static_cast<Scalar>(0)),
                        tape.Param(*cell.W), tape.Param(*cell.U), tape.Param(*cell.b), steps, o);
  }
  return output_.Forward(tape, h);
}

template <typename Scalar>
std::vector<GruStability> UniGru<Scalar>::Stability() const {
  std::vector<GruStability> out;
  for (const auto& cell : layers_) out.push_back(StabilityOf(cell));
  return out;
}

template <typename Scalar>
ad::Var<Scalar> UniGru<Scalar>::StabilityPenalty(ad::Tape<Scalar>& tape, bool diss,
                                                 Scalar margin) const {
  ad::Var<Scalar> total;
  for (const auto& cell : layers_) {
    ad::Var<Scalar> p = PenaltyOf(tape, cell, diss, margin);
    total = total.valid() ? ad::Add(total, p) : p;
  }
  return total;
}

// ---- LstmStack ------------------------------------------------------------------------------

template <typename Scalar>
LstmStack<Scalar>::LstmStack(const ModelConfig& config) : Model<Scalar>(config) {
  CheckConfig(config, "lstm");
  Rng rng(config.seed);
  int in = StackCells(config, "lstm", true, rng, &this->parameters_, &layers_);
  const auto slope = static_cast<Scalar>(config.leaky_slope);
  for (size_t i = 0; i < config.hidden.size(); ++i) {
    dense_.emplace_back(this->parameters_, fmt::format("dense{}", i), in, config.hidden[i],
                        config.activation, slope, rng);
    in = config.hidden[i];
  }
  dense_.emplace_back(this->parameters_, "output", in, config.num_outputs, Activation::kLinear,
                      slope, rng);
}

template <typename Scalar>
ad::Var<Scalar> LstmStack<Scalar>::Forward(ad::Tape<Scalar>& tape, const ad::Var<Scalar>& x,
                                           int batch, const ForwardContext& context) const {
  const ModelConfig& c = this->config_;
  int steps = c.steps();
  if (c.series) {
    // Any length: right padding only follows the real steps, so it cannot reach them.
    if (batch < 1 || x.rows() != c.num_inputs || x.cols() % batch != 0 || x.cols() == 0) {
      throw Error(fmt::format("lstm: input is {}x{}, expected {}x(T*{}) (series of T steps)",
                              x.rows(), x.cols(), c.num_inputs, batch));
    }
    steps = x.cols() / batch;
  } else {
    CheckInput("lstm", x, batch, c);
  }
  ad::Var<Scalar> h = x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    const RecurrentCell<Scalar>& cell = layers_[i];
    ad::SequenceOptions o;
    o.output =
        c.series || i + 1 < layers_.size() ? ad::SequenceOutput::kAll : ad::SequenceOutput::kFinal;
    ad::Var<Scalar> s =
        ad::LstmSequence(h, tape.Filled(2 * cell.units, batch, static_cast<Scalar>(0)),
                         tape.Param(*cell.W), tape.Param(*cell.U), tape.Param(*cell.b), steps, o);
    h = ad::SliceRows(s, 0, cell.units);  // h of [h; c]
  }
  const auto rate = static_cast<Scalar>(c.dropout);
  for (size_t i = 0; i < dense_.size(); ++i) {
    h = dense_[i].Forward(tape, h);
    if (i + 1 < dense_.size() && rate > 0 && context.training) {
      h = ad::Dropout(h, rate, context.dropout_seed + i, true);
    }
  }
  return h;
}

template class Brnn<float>;
template class Brnn<double>;
template class UniGru<float>;
template class UniGru<double>;
template class LstmStack<float>;
template class LstmStack<double>;
template struct RecurrentCell<float>;
template struct RecurrentCell<double>;

}  // namespace dynid::nn
