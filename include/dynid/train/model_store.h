// Trained models to and from model files (io/model_file.h): networks (nn::Model<float>) and
// linear models (nn::LinearModel), with their columns, window and normalisation, so that
// evaluation and prediction rebuild exactly what training produced.
#ifndef DYNID_TRAIN_MODEL_STORE_H_
#define DYNID_TRAIN_MODEL_STORE_H_

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "dynid/io/model_file.h"
#include "dynid/nn/linear_model.h"
#include "dynid/nn/model.h"
#include "dynid/physics/rigid_body_torques.h"
#include "dynid/train/input_support.h"
#include "dynid/train/prepared_data.h"

namespace dynid::train {

// Where the training data lie, per network input column (in columns.inputs order, raw units):
// the smallest and largest value over the training rows and their standard deviation. The
// input-distance shrinkage of ESID predictions reads it (evaluate.h, ShrinkOutsideEnvelope).
// Empty for a model file written before it was recorded.
struct InputEnvelope {
  Eigen::VectorXd min, max, scale;
  bool empty() const { return min.size() == 0; }
};

// The envelope of `columns` over `rows` of `dataset` (the training rows).
InputEnvelope FitEnvelope(const data::Dataset& dataset, const std::vector<std::string>& columns,
                          const std::vector<data::RowRef>& rows);

struct TrainedModel {
  ModelKind kind = ModelKind::kBrnn;
  ColumnPlan columns;
  data::WindowOptions window;
  io::ColumnScaling input_scaling;
  io::ColumnScaling output_scaling;
  nn::ModelConfig network_config;             // networks
  std::unique_ptr<nn::Model<float>> network;  // networks
  std::optional<nn::LinearModel> linear;      // ols / poly
  // [physics] models: computes the columns columns.rbd from q, q̇ of the data (kept in the
  // model file with its URDF and parameter file); null when τ_RBD columns are read.
  std::shared_ptr<const physics::RigidBodyTorques> physics;
  InputEnvelope envelope;  // kept in the model file's /documents/input_envelope
  // ESID models: the training rows' (q, q̇) for the nearest-row shrinkage (input_support.h), in
  // /documents/input_support and /arrays/input_support; empty for other models and older files.
  InputSupport support;
  nlohmann::json provenance;

  bool is_linear() const { return linear.has_value(); }
  nn::InputLayout layout() const { return network ? network->layout() : nn::InputLayout::kFlat; }
  // Normalised predictions (n_out × B) for inputs in layout(). `workspace` (prepared for this
  // network) lends its BRNN worker, so that training's validation runs on the step's thread
  // pair; null: a per-thread workspace (threads may predict with one model at once).
  Eigen::MatrixXf PredictNormalized(const Eigen::MatrixXf& x, int batch,
                                    nn::Workspace* workspace = nullptr) const;
  // The same on a gathered batch, into *out (grow-only): a network with a prepared `workspace`
  // allocates nothing once the largest batch was seen (training's per-epoch validation).
  BatchBuffer<float>::ConstMap PredictNormalized(const BatchBuffer<float>& x, int batch,
                                                 nn::Workspace* workspace,
                                                 BatchBuffer<float>* out) const;
};

io::ModelFile ToModelFile(const TrainedModel& model);
// Rebuilds a model from a file; weight shapes are checked against the architecture.
TrainedModel FromModelFile(const io::ModelFile& file);
TrainedModel LoadTrainedModel(const std::filesystem::path& path);

}  // namespace dynid::train

#endif  // DYNID_TRAIN_MODEL_STORE_H_
