// One mini-batch step of gradient training, as `dynid train` runs it and the training-step
// benchmark times it: gather the batch's windows, forward, MSE (plus the optional GRU
// stability penalty), and, if the loss is finite, backward and an Adam update. The tape, the
// model's workspace and the batch buffers live here and are reused, so a step allocates nothing
// after the first.
#ifndef DYNID_TRAIN_TRAINING_STEP_H_
#define DYNID_TRAIN_TRAINING_STEP_H_

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "dynid/ad/tape.h"
#include "dynid/data/windows.h"
#include "dynid/nn/model.h"
#include "dynid/optim/adam.h"
#include "dynid/train/prepared_data.h"

namespace dynid::train {

struct TrainingStepOptions {
  // λ of the penalty λ·max(ν + ε, 0) per GRU (0: no penalty), "iss" or "diss", and ε.
  double stability_weight = 0.0;
  bool stability_diss = false;
  double stability_margin = 0.0;
  // σ of the Gaussian noise added to the gathered (normalised) inputs; 0: none.
  double input_noise = 0.0;
};

struct TrainingStepResult {
  double mse = 0.0;          // the batch's mean squared error
  double loss = 0.0;         // mse + penalty
  std::int64_t samples = 0;  // RunSeries: the real (unpadded) steps the mse is over
  bool finite = true;        // false: nothing was updated
};

class TrainingStep {
 public:
  // `model` and `adam` (with every parameter block of the model registered) must outlive this.
  TrainingStep(nn::Model<float>* model, optim::Adam<float>* adam,
               const TrainingStepOptions& options = {});

  // The step on windows order[first, first + n). dropout_seed feeds the model's dropout and
  // the input noise (options.input_noise), so a batch's draws are a function of it alone.
  TrainingStepResult Run(const PreparedData<float>& data,
                         const std::vector<data::WindowIndex>& order, size_t first, size_t n,
                         std::uint64_t dropout_seed);
  // data.sequence = "series": the step on series order[first, first + n), padded to the
  // longest; the mse is over the real steps only (ad::MaskedMseLoss).
  TrainingStepResult RunSeries(const PreparedData<float>& data,
                               const std::vector<SeriesIndex>& order, size_t first, size_t n,
                               std::uint64_t dropout_seed);
  // The step's workspace, for predictions between steps (validation) on the same worker.
  nn::Workspace* workspace() { return &workspace_; }

 private:
  // Resets the tape and gradients and runs the model on the gathered x_ (training mode);
  // *y views the gathered targets.
  ad::Var<float> Forward(size_t n, std::uint64_t dropout_seed, ad::Var<float>* y);
  // Adds the stability penalty to `mse` and, when finite, backward and the Adam update.
  TrainingStepResult Finish(const ad::Var<float>& mse);
  // options_.input_noise > 0: adds the batch's noise (drawn from `seed`) to x_.
  void AddInputNoise(std::uint64_t seed);

  nn::Model<float>* model_;
  optim::Adam<float>* adam_;
  TrainingStepOptions options_;
  ad::Tape<float> tape_;
  nn::Workspace workspace_;          // the BRNN's second thread, also lent to the Adam step
  BatchBuffer<float> x_, y_, mask_;  // grow-only: the short last batch allocates nothing
};

}  // namespace dynid::train

#endif  // DYNID_TRAIN_TRAINING_STEP_H_
