#include "dynid/train/training_step.h"

#include <cmath>
#include <random>

#include "dynid/ad/ops.h"
#include "dynid/core/error.h"

namespace dynid::train {

TrainingStep::TrainingStep(nn::Model<float>* model, optim::Adam<float>* adam,
                           const TrainingStepOptions& options)
    : model_(model), adam_(adam), options_(options) {
  if (model_ == nullptr || adam_ == nullptr) throw Error("TrainingStep: null model or optimizer");
  workspace_.Prepare(*model_);
}

TrainingStepResult TrainingStep::Run(const PreparedData<float>& data,
                                     const std::vector<data::WindowIndex>& order, size_t first,
                                     size_t n, std::uint64_t dropout_seed) {
  GatherWindows(data, order, first, n, model_->layout(), &x_, &y_);
  AddInputNoise(dropout_seed);
  ad::Var<float> y;
  const ad::Var<float> prediction = Forward(n, dropout_seed, &y);
  return Finish(ad::MseLoss(prediction, y));
}

ad::Var<float> TrainingStep::Forward(size_t n, std::uint64_t dropout_seed, ad::Var<float>* y) {
  tape_.Reset();
  model_->parameters().ZeroGrad();
  const ad::Var<float> xv =
      tape_.ConstantView(x_.data(), static_cast<int>(x_.rows()), static_cast<int>(x_.cols()));
  *y = tape_.ConstantView(y_.data(), static_cast<int>(y_.rows()), static_cast<int>(y_.cols()));
  const nn::ForwardContext context{true, dropout_seed, &workspace_};
  return model_->Forward(tape_, xv, static_cast<int>(n), context);
}

TrainingStepResult TrainingStep::RunSeries(const PreparedData<float>& data,
                                           const std::vector<SeriesIndex>& order, size_t first,
                                           size_t n, std::uint64_t dropout_seed) {
  const Eigen::Index samples = GatherSeries(data, order, first, n, &x_, &y_, &mask_);
  AddInputNoise(dropout_seed);
  ad::Var<float> y;
  const ad::Var<float> prediction = Forward(n, dropout_seed, &y);
  const ad::Var<float> mask = tape_.ConstantView(mask_.data(), 1, static_cast<int>(mask_.cols()));
  TrainingStepResult result = Finish(ad::MaskedMseLoss(prediction, y, mask));
  result.samples = static_cast<std::int64_t>(samples);
  return result;
}

void TrainingStep::AddInputNoise(std::uint64_t seed) {
  if (options_.input_noise <= 0.0) return;
  // Its own stream: the dropout masks drawn from `seed` stay as they were without noise.
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::normal_distribution<float> noise(0.0F, static_cast<float>(options_.input_noise));
  BatchBuffer<float>::Map x = x_.Resize(x_.rows(), x_.cols());
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += noise(rng);
}

TrainingStepResult TrainingStep::Finish(const ad::Var<float>& mse) {
  ad::Var<float> loss = mse;
  if (options_.stability_weight > 0) {
    const ad::Var<float> p = model_->StabilityPenalty(
        tape_, options_.stability_diss, static_cast<float>(options_.stability_margin));
    if (p.valid())
      loss = ad::Add(loss, ad::Scale(p, static_cast<float>(options_.stability_weight)));
  }
  TrainingStepResult result;
  result.mse = mse.value()(0, 0);
  result.loss = loss.value()(0, 0);
  result.finite = std::isfinite(result.mse) && std::isfinite(result.loss);
  if (!result.finite) return result;  // keep the weights of the last good step
  tape_.Backward(loss);
  adam_->Step(workspace_.worker());
  return result;
}

}  // namespace dynid::train
