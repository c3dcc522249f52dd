#include "dynid/train/model_store.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dynid/ad/tape.h"
#include "dynid/core/error.h"

namespace dynid::train {
namespace {

nlohmann::json ArchitectureJson(const TrainedModel& m) {
  nlohmann::json a;
  a["kind"] = ModelKindToString(m.kind);
  a["configuration"] = ModelConfigurationToString(m.columns.configuration);
  a["rbd_columns"] = m.columns.rbd;
  a["past"] = m.window.past;
  a["future"] = m.window.future;
  a["stride"] = m.window.stride;
  a["target_offset"] = m.window.target_offset;
  if (m.physics) a["physics"] = m.physics->options().ToJson();
  if (m.network) {
    const nn::ModelConfig& c = m.network_config;
    a["units"] = c.units;
    a["hidden"] = c.hidden;
    a["activation"] = nn::ActivationToString(c.activation);
    a["leaky_slope"] = c.leaky_slope;
    a["dropout"] = c.dropout;
    // Only series models carry the key: window models' files stay as they were.
    if (c.series) a["sequence"] = SequenceModeToString(SequenceMode::kSeries);
  } else {
    a["polynomial"] = m.linear->polynomial();
  }
  return a;
}

template <typename T>
T Get(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw Error(fmt::format("{}: architecture has no '{}'", where, key));
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw Error(fmt::format("{}: architecture '{}' has the wrong type", where, key));
  }
}

// A spelling of the file read as an enum; an unknown one names the file and the key.
template <typename E>
E Parse(E (*from_string)(std::string_view), const std::string& value, const char* key,
        const std::string& where) {
  try {
    return from_string(value);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}: {}", where, key, e.what()));
  }
}

// The model file's documents holding a [physics] model's texts.
constexpr const char* kUrdfDocument = "physics_urdf";
constexpr const char* kParametersDocument = "physics_parameters";
constexpr const char* kEnvelopeDocument = "input_envelope";

std::string EnvelopeDocument(const InputEnvelope& e) {
  auto list = [](const Eigen::VectorXd& v) { return std::vector<double>(v.begin(), v.end()); };
  return nlohmann::json{{"min", list(e.min)}, {"max", list(e.max)}, {"scale", list(e.scale)}}
      .dump();
}

constexpr const char* kSupportName = "input_support";

std::string SupportDocument(const InputSupport& s) {
  return nlohmann::json{{"columns", s.columns},
                        {"scale", std::vector<double>(s.scale.begin(), s.scale.end())},
                        {"stride", s.stride},
                        {"length", s.length},
                        {"quantile", kSupportQuantile}}
      .dump();
}

// The input support of `f`, checked: its columns among the model's inputs, one positive scale
// per column, finite rows of that width, ℓ ≥ 0.
InputSupport SupportFromFile(const io::ModelFile& f, const std::string& where) {
  const std::string what = where + ": /documents/" + kSupportName;
  InputSupport s;
  try {
    const nlohmann::json j = nlohmann::json::parse(f.documents.at(kSupportName));
    s.columns = j.at("columns").get<std::vector<std::string>>();
    const auto scale = j.at("scale").get<std::vector<double>>();
    s.scale =
        Eigen::Map<const Eigen::VectorXd>(scale.data(), static_cast<Eigen::Index>(scale.size()));
    s.stride = j.at("stride").get<int>();
    s.length = j.at("length").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", what, e.what()));
  }
  const auto it = f.arrays.find(kSupportName);
  if (it == f.arrays.end())
    throw Error(fmt::format("{}: /arrays/{} is missing", where, kSupportName));
  s.rows = it->second;
  const auto c = static_cast<Eigen::Index>(s.columns.size());
  for (const std::string& name : s.columns) {
    if (std::find(f.input_columns.begin(), f.input_columns.end(), name) == f.input_columns.end()) {
      throw Error(fmt::format("{}: column '{}' is not an input of the model", what, name));
    }
  }
  if (s.scale.size() != c || s.rows.cols() != c || s.rows.rows() == 0 || !s.rows.allFinite() ||
      !(s.scale.array() > 0.0).all() || !(s.length >= 0.0) || s.stride < 1) {
    throw Error(fmt::format(
        "{}: {} columns need as many positive scales ({} given), rows of that width ({}x{}, "
        "finite), stride >= 1 ({}) and length >= 0 ({})",
        what, c, s.scale.size(), s.rows.rows(), s.rows.cols(), s.stride, s.length));
  }
  return s;
}

// The envelope of `f`'s inputs, checked: one finite value per input column in each list,
// min ≤ max, scale ≥ 0.
InputEnvelope EnvelopeFromFile(const io::ModelFile& f, const std::string& where) {
  const std::string what = where + ": /documents/" + kEnvelopeDocument;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f.documents.at(kEnvelopeDocument));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not JSON ({})", what, e.what()));
  }
  const auto n = static_cast<Eigen::Index>(f.input_columns.size());
  auto read = [&](const char* key) {
    if (!j.is_object() || !j.contains(key) || !j[key].is_array() ||
        static_cast<Eigen::Index>(j[key].size()) != n) {
      throw Error(fmt::format("{}: '{}' must be a list of {} numbers (one per input column)", what,
                              key, n));
    }
    Eigen::VectorXd v(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const nlohmann::json& x = j[key][static_cast<size_t>(i)];
      if (!x.is_number() || !std::isfinite(x.get<double>())) {
        throw Error(fmt::format("{}: '{}'[{}] is not a finite number", what, key, i));
      }
      v(i) = x.get<double>();
    }
    return v;
  };
  InputEnvelope e{read("min"), read("max"), read("scale")};
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(e.min(i) <= e.max(i)) || !(e.scale(i) >= 0.0)) {
      throw Error(fmt::format("{}: input {} ({}) has min {} > max {} or a negative scale {}", what,
                              i, f.input_columns[static_cast<size_t>(i)], e.min(i), e.max(i),
                              e.scale(i)));
    }
  }
  return e;
}

std::shared_ptr<const physics::RigidBodyTorques> PhysicsFromFile(const io::ModelFile& f,
                                                                 const std::string& where) {
  physics::PhysicsOptions o =
      physics::PhysicsOptions::FromJson(f.architecture.at("physics"), where);
  auto text = [&](const char* name) {
    const auto it = f.documents.find(name);
    if (it == f.documents.end()) {
      throw Error(fmt::format("{}: a [physics] model without /documents/{}", where, name));
    }
    return it->second;
  };
  o.urdf_text = text(kUrdfDocument);
  if (!o.parameters.empty()) o.parameters_text = text(kParametersDocument);
  try {
    return std::make_shared<const physics::RigidBodyTorques>(std::move(o));
  } catch (const Error& e) {
    throw Error(fmt::format("{}: physics: {}", where, e.what()));
  }
}

}  // namespace

namespace {

// The network's inference pass on the rows × cols inputs at x, on the calling thread's tape:
// the view is valid until the thread's next prediction.
ad::ConstMatrixMap<float> NetworkForward(const nn::Model<float>& network, const float* x,
                                         Eigen::Index rows, Eigen::Index cols, int batch,
                                         nn::Workspace* workspace) {
  // Per-thread resources, so that threads may predict with one model at once.
  thread_local ad::Tape<float> tape;
  thread_local nn::Workspace own_workspace;
  tape.Reset();
  if (workspace == nullptr) {
    own_workspace.Prepare(network);
    workspace = &own_workspace;
  }
  ad::NoGradGuard no_grad;
  return network
      .Forward(tape, tape.ConstantView(x, static_cast<int>(rows), static_cast<int>(cols)), batch,
               {false, 0, workspace})
      .value();
}

}  // namespace

Eigen::MatrixXf TrainedModel::PredictNormalized(const Eigen::MatrixXf& x, int batch,
                                                nn::Workspace* workspace) const {
  if (network) return NetworkForward(*network, x.data(), x.rows(), x.cols(), batch, workspace);
  return linear->Predict(x.transpose().cast<double>()).transpose().cast<float>();
}

BatchBuffer<float>::ConstMap TrainedModel::PredictNormalized(const BatchBuffer<float>& x, int batch,
                                                             nn::Workspace* workspace,
                                                             BatchBuffer<float>* out) const {
  if (!network) {  // ols / poly: no per-epoch validation, so the copies do not matter
    const Eigen::MatrixXf p = PredictNormalized(Eigen::MatrixXf(x.view()), batch, workspace);
    out->Resize(p.rows(), p.cols()) = p;
    return out->view();
  }
  const ad::ConstMatrixMap<float> p =
      NetworkForward(*network, x.data(), x.rows(), x.cols(), batch, workspace);
  out->Resize(p.rows(), p.cols()) = p;
  return out->view();
}

InputEnvelope FitEnvelope(const data::Dataset& dataset, const std::vector<std::string>& columns,
                          const std::vector<data::RowRef>& rows) {
  if (rows.empty() || dataset.trajectories.empty()) return {};
  std::vector<Eigen::Index> idx;
  idx.reserve(columns.size());
  for (const std::string& c : columns) idx.push_back(dataset.trajectories.front().ColumnIndex(c));
  // The measured statistics, not the normaliser's (which replace a zero range or spread by 1).
  const data::ColumnSummary s = data::SummarizeColumns(dataset, idx, rows);
  auto vec = [](const std::vector<double>& v) {
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())).eval();
  };
  return {vec(s.min), vec(s.max), vec(s.std)};
}

io::ModelFile ToModelFile(const TrainedModel& m) {
  io::ModelFile f;
  f.kind = ModelKindToString(m.kind);
  f.architecture = ArchitectureJson(m);
  f.input_columns = m.columns.inputs;
  f.output_columns = m.columns.outputs;
  f.input_scaling = m.input_scaling;
  f.output_scaling = m.output_scaling;
  f.provenance = m.provenance;
  if (m.physics) {
    f.documents[kUrdfDocument] = m.physics->options().urdf_text;
    if (!m.physics->options().parameters.empty()) {
      f.documents[kParametersDocument] = m.physics->options().parameters_text;
    }
    if (m.physics->options().kinematics_delay != 0.0) f.format_version = 4;
  }
  if (!m.envelope.empty()) f.documents[kEnvelopeDocument] = EnvelopeDocument(m.envelope);
  if (!m.support.empty()) {
    f.documents[kSupportName] = SupportDocument(m.support);
    f.arrays[kSupportName] = m.support.rows;
  }
  if (m.network) {
    f.precision = io::H5Precision::kFloat32;
    const auto& p = m.network->parameters();
    for (int i = 0; i < p.size(); ++i) f.weights[p.name(i)] = p.at(i).value().cast<double>();
  } else {
    f.precision = io::H5Precision::kFloat64;
    f.weights["linear/W"] = m.linear->W();
    f.weights["linear/b"] = m.linear->b();
  }
  return f;
}

TrainedModel FromModelFile(const io::ModelFile& f) {
  const std::string where = f.path.empty() ? std::string("model") : f.path.string();
  const nlohmann::json& a = f.architecture;
  TrainedModel m;
  m.kind = Parse(StringToModelKind, f.kind, "kind", where);
  m.columns.inputs = f.input_columns;
  m.columns.outputs = f.output_columns;
  m.columns.configuration =
      Parse(StringToModelConfiguration, Get<std::string>(a, "configuration", where),
            "architecture 'configuration'", where);
  m.columns.rbd = Get<std::vector<std::string>>(a, "rbd_columns", where);
  m.window.past = Get<int>(a, "past", where);
  m.window.future = Get<int>(a, "future", where);
  m.window.stride = Get<int>(a, "stride", where);
  m.window.target_offset = Get<int>(a, "target_offset", where);
  std::string error;
  if (!m.window.IsValid(&error)) throw Error(fmt::format("{}: {}", where, error));
  m.input_scaling = f.input_scaling;
  m.output_scaling = f.output_scaling;
  m.provenance = f.provenance;
  if (a.contains("physics")) m.physics = PhysicsFromFile(f, where);
  if (f.documents.contains(kEnvelopeDocument)) m.envelope = EnvelopeFromFile(f, where);
  if (f.documents.contains(kSupportName)) m.support = SupportFromFile(f, where);
  const int n_in = static_cast<int>(f.input_columns.size());
  const int n_out = static_cast<int>(f.output_columns.size());
  const int steps = m.window.length();
  if (IsLinear(m.kind)) {
    const bool poly = Get<bool>(a, "polynomial", where);
    const int features = poly ? nn::NumPolynomialFeatures(n_in * steps) : n_in * steps;
    nn::LinearModel lm;
    lm.Set(n_in * steps, poly, f.Weight("linear/W", n_out, features),
           f.Weight("linear/b", n_out, 1).col(0));
    m.linear = std::move(lm);
    return m;
  }
  nn::ModelConfig& c = m.network_config;
  c.kind = m.kind;
  c.num_inputs = n_in;
  c.num_outputs = n_out;
  c.past = m.window.past;
  c.future = m.window.future;
  c.units = Get<std::vector<int>>(a, "units", where);
  c.hidden = Get<std::vector<int>>(a, "hidden", where);
  c.activation = nn::ActivationFromString(Get<std::string>(a, "activation", where));
  c.leaky_slope = Get<double>(a, "leaky_slope", where);
  c.dropout = Get<double>(a, "dropout", where);
  if (a.contains("sequence")) {
    c.series = Parse(StringToSequenceMode, Get<std::string>(a, "sequence", where),
                     "architecture 'sequence'", where) == SequenceMode::kSeries;
  }
  if (m.window.target_offset != 0 && c.future != 0) {
    throw Error(fmt::format("{}: a window with a target offset has no future samples", where));
  }
  try {
    m.network = nn::CreateModel<float>(c);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", where, e.what()));
  }
  auto& p = m.network->parameters();
  for (int i = 0; i < p.size(); ++i) {
    const Eigen::MatrixXd& w = f.Weight(p.name(i), p.at(i).rows(), p.at(i).cols());
    if (!w.allFinite()) throw Error(fmt::format("{}: /weights/{}: not finite", where, p.name(i)));
    p.at(i).mutable_value() = w.cast<float>();
  }
  if (f.weights.size() != static_cast<size_t>(p.size())) {
    throw Error(fmt::format("{}: {} weight datasets for a {} model with {} parameters", where,
                            f.weights.size(), f.kind, p.size()));
  }
  return m;
}

TrainedModel LoadTrainedModel(const std::filesystem::path& path) {
  return FromModelFile(io::ReadModelFile(path));
}

}  // namespace dynid::train
