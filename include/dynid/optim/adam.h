// Adam (Kingma & Ba 2015, "Adam: a method for stochastic optimization", Algorithm 1) with bias
// correction, and AdamW's decoupled weight decay (Loshchilov & Hutter 2019, "Decoupled weight
// decay regularization"). Independent of the autodiff engine: it updates parameter blocks given
// as (value, gradient) spans that the caller fills, e.g. Eigen::Map views of a network's tensors.
//
// Per step t (all element-wise), with g the gradient read from the block:
//   kL2:        g ← g + λ w                (MATLAB L2Regularization, torch.optim.Adam weight_decay;
//                                           the loss gains λ/2 ‖w‖²)
//   kDecoupled: w ← (1 − lr·λ) w           (torch.optim.AdamW)
//   m ← β1 m + (1 − β1) g,  v ← β2 v + (1 − β2) g²
//   w ← w − lr/(1 − β1ᵗ) · m / (√v / √(1 − β2ᵗ) + ε)
// The order of operations follows torch.optim.Adam/AdamW 1.13 (single-tensor path), so float
// results agree with PyTorch to rounding. See docs/optimizers.md.
#ifndef DYNID_OPTIM_ADAM_H_
#define DYNID_OPTIM_ADAM_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <Eigen/Core>

#include "dynid/ad/parallel.h"
#include "dynid/core/error.h"

namespace dynid::optim {

enum class WeightDecayType {
  kL2,         // λw added to the gradient before the moments (coupled; Adam's weight_decay)
  kDecoupled,  // w shrunk by lr·λ before the Adam update, outside the moments (AdamW)
};
// Every type, in the order the errors list them.
inline constexpr WeightDecayType kWeightDecayTypes[] = {WeightDecayType::kL2,
                                                        WeightDecayType::kDecoupled};
// The spellings of optimizer.l2_mode (docs/training.md): "loss" (kL2, λ/2‖w‖² in the loss) and
// "decoupled".
const char* WeightDecayTypeToString(WeightDecayType type);
// Returns false if `value` names no type: "loss", "decoupled", or "l2" (optim's spelling of kL2
// before it took the configuration's, kept as an alias).
bool StringToWeightDecayType(const std::string& value, WeightDecayType* type);

struct AdamOptions {
  // Step size lr (MATLAB InitialLearnRate 1e-3, torch lr 1e-3).
  double learning_rate = 1e-3;
  // Decay rates of the first and second moment estimates (MATLAB GradientDecayFactor 0.9,
  // SquaredGradientDecayFactor 0.999).
  double beta1 = 0.9;
  double beta2 = 0.999;
  // Added to the bias-corrected √v̂ (MATLAB Epsilon 1e-8, torch eps 1e-8).
  double epsilon = 1e-8;
  // λ; 0 disables either kind of decay.
  double weight_decay = 0.0;
  WeightDecayType weight_decay_type = WeightDecayType::kL2;

  // Returns false and sets *error (if not null) to a one-line reason when an option is invalid.
  bool IsValid(std::string* error) const;
};

// Everything a checkpoint needs to resume: moments concatenated over the parameter blocks in
// registration order.
template <typename Scalar>
struct AdamState {
  std::int64_t step = 0;
  std::vector<Scalar> first_moment;   // m
  std::vector<Scalar> second_moment;  // v
};

// Scalar is float or double. Register every block first (that allocates the moment buffers),
// then call Step() after each gradient computation; Step() allocates nothing.
// The optimiser does not own the blocks: they must outlive it and keep their addresses.
template <typename Scalar>
class Adam {
 public:
  // Throws dynid::Error if the options are invalid.
  explicit Adam(const AdamOptions& options);

  // Registers a block of parameters and the buffer its gradient is written to (same size).
  // Throws dynid::Error on a size mismatch, an empty block, or after the first Step().
  void AddParameterBlock(std::span<Scalar> value, std::span<const Scalar> gradient);
  void AddParameterBlock(Scalar* value, const Scalar* gradient, std::int64_t size) {
    AddParameterBlock(std::span<Scalar>(value, static_cast<size_t>(size)),
                      std::span<const Scalar>(gradient, static_cast<size_t>(size)));
  }

  // One Adam update of every block from its current gradient. With a worker the blocks are
  // split in two runs of consecutive blocks of about equal size, one per thread (each block is
  // updated by the same code either way, so the result is bitwise that of one thread).
  void Step(ad::ParallelWorker* worker = nullptr);

  int NumParameterBlocks() const { return static_cast<int>(blocks_.size()); }
  std::int64_t NumParameters() const { return static_cast<std::int64_t>(m_.size()); }
  std::int64_t step_count() const { return step_; }
  const AdamOptions& options() const { return options_; }
  // For schedules; throws dynid::Error if the options would become invalid.
  void set_learning_rate(double learning_rate);

  AdamState<Scalar> GetState() const { return {step_, m_, v_}; }
  // Throws dynid::Error unless both moments have NumParameters() entries and step >= 0.
  void SetState(const AdamState<Scalar>& state);
  // Zero moments and step count (blocks stay registered).
  void Reset();

 private:
  struct Block {
    Scalar* value;
    const Scalar* gradient;
    size_t size;
    size_t offset;  // into m_ and v_
  };
  AdamOptions options_;
  std::vector<Block> blocks_;
  std::vector<Scalar> m_, v_;
  std::int64_t step_ = 0;
};

// ---- implementation ----

template <typename Scalar>
Adam<Scalar>::Adam(const AdamOptions& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw Error("Adam options: " + error);
}

template <typename Scalar>
void Adam<Scalar>::AddParameterBlock(std::span<Scalar> value, std::span<const Scalar> gradient) {
  if (step_ != 0) {
    throw Error(
        fmt::format("Adam: parameter block {} added after step {}; register every block "
                    "before the first step",
                    blocks_.size(), step_));
  }
  if (value.empty() || value.data() == nullptr || gradient.data() == nullptr) {
    throw Error(fmt::format("Adam: parameter block {} is empty or null", blocks_.size()));
  }
  if (value.size() != gradient.size()) {
    throw Error(fmt::format("Adam: parameter block {} has {} values but {} gradient entries",
                            blocks_.size(), value.size(), gradient.size()));
  }
  blocks_.push_back({value.data(), gradient.data(), value.size(), m_.size()});
  m_.resize(m_.size() + value.size(), static_cast<Scalar>(0));
  v_.resize(v_.size() + value.size(), static_cast<Scalar>(0));
}

template <typename Scalar>
void Adam<Scalar>::Step(ad::ParallelWorker* worker) {
  ++step_;
  const auto t = static_cast<double>(step_);
  // Scalars in double, then rounded to Scalar once, as PyTorch does with Python floats.
  const double bias_correction1 = 1.0 - std::pow(options_.beta1, t);
  const double bias_correction2 = 1.0 - std::pow(options_.beta2, t);
  const auto step_size = static_cast<Scalar>(options_.learning_rate / bias_correction1);
  const auto bias_correction2_sqrt = static_cast<Scalar>(std::sqrt(bias_correction2));
  const auto beta1 = static_cast<Scalar>(options_.beta1);
  const auto beta2 = static_cast<Scalar>(options_.beta2);
  const auto one_minus_beta1 = static_cast<Scalar>(1.0 - options_.beta1);
  const auto one_minus_beta2 = static_cast<Scalar>(1.0 - options_.beta2);
  const auto eps = static_cast<Scalar>(options_.epsilon);
  const auto lambda = static_cast<Scalar>(options_.weight_decay);
  const bool l2 = options_.weight_decay != 0 && options_.weight_decay_type == WeightDecayType::kL2;
  const bool decoupled =
      options_.weight_decay != 0 && options_.weight_decay_type == WeightDecayType::kDecoupled;
  const auto shrink = static_cast<Scalar>(1.0 - options_.learning_rate * options_.weight_decay);

  // Whole-block array expressions (Eigen packets: vectorised sqrt and division) with the
  // options branched on once per block, not per element: the scalar loop cost a training
  // step of the Baxter BRNN (31k weights) a third of its time.
  using Array = Eigen::Array<Scalar, Eigen::Dynamic, 1>;
  auto update = [&](size_t first, size_t last) {
    for (size_t b = first; b < last; ++b) {
      const Block& block = blocks_[b];
      const auto n = static_cast<Eigen::Index>(block.size);
      Eigen::Map<Array> w(block.value, n);
      const Eigen::Map<const Array> grad(block.gradient, n);
      Eigen::Map<Array> m(m_.data() + block.offset, n);
      Eigen::Map<Array> v(v_.data() + block.offset, n);
      if (l2) {
        m = m * beta1 + one_minus_beta1 * (grad + lambda * w);
        v = v * beta2 + one_minus_beta2 * (grad + lambda * w).square();
      } else {
        m = m * beta1 + one_minus_beta1 * grad;
        v = v * beta2 + one_minus_beta2 * grad.square();
      }
      if (decoupled) w *= shrink;
      w += (-step_size) * m / (v.sqrt() / bias_correction2_sqrt + eps);
    }
  };
  if (worker == nullptr || blocks_.size() < 2) {
    update(0, blocks_.size());
    return;
  }
  size_t split = 1;  // blocks [0, split) on the worker: the first prefix of at least half
  while (split + 1 < blocks_.size() &&
         2 * (blocks_[split].offset + blocks_[split].size) <= m_.size()) {
    ++split;
  }
  worker->Run([&] { update(0, split); }, [&] { update(split, blocks_.size()); });
}

template <typename Scalar>
void Adam<Scalar>::set_learning_rate(double learning_rate) {
  AdamOptions next = options_;
  next.learning_rate = learning_rate;
  std::string error;
  if (!next.IsValid(&error)) throw Error("Adam: " + error);
  options_ = next;
}

template <typename Scalar>
void Adam<Scalar>::SetState(const AdamState<Scalar>& state) {
  if (state.step < 0) throw Error(fmt::format("Adam state: step must be >= 0, got {}", state.step));
  if (state.first_moment.size() != m_.size() || state.second_moment.size() != v_.size()) {
    throw Error(
        fmt::format("Adam state: moments have {} and {} entries but the optimiser has {} "
                    "parameters",
                    state.first_moment.size(), state.second_moment.size(), m_.size()));
  }
  // Copy into the existing buffers: no reallocation, block offsets stay valid.
  std::copy(state.first_moment.begin(), state.first_moment.end(), m_.begin());
  std::copy(state.second_moment.begin(), state.second_moment.end(), v_.begin());
  step_ = state.step;
}

template <typename Scalar>
void Adam<Scalar>::Reset() {
  std::fill(m_.begin(), m_.end(), static_cast<Scalar>(0));
  std::fill(v_.begin(), v_.end(), static_cast<Scalar>(0));
  step_ = 0;
}

extern template class Adam<float>;
extern template class Adam<double>;

}  // namespace dynid::optim

#endif  // DYNID_OPTIM_ADAM_H_
