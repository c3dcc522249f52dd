// A trained model as plain data: what `dynid export --format json` writes and what the
// header-only runtime (runtime/models.h) is built from. Depends on the standard library only.
//
// Weights are kept in double, exactly as the model file holds them (float32 networks, float64
// linear models); the runtime rounds them to float when it is constructed. Matrices are
// column-major (as Eigen): entry (r, c) is data[c * rows + r].
#ifndef DYNID_RUNTIME_MODEL_DATA_H_
#define DYNID_RUNTIME_MODEL_DATA_H_

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace dynid::runtime {

// Version of the JSON format and of ModelData's meaning. Version 1 has no rigid-body part:
// SID/ESID models take τ_RBD as input columns. A later version may add one (issue 17).
inline constexpr int kFormatVersion = 1;
inline constexpr const char* kJsonFormat = "dynid-runtime-model";

// The enums of the JSON format. Each is spelled there (and in the exported sources' comments) by
// its name in the tables below, and the C++ export writes its enumerator; the JSON reader
// (json.h) parses the names once, so the model's code compares enums, not strings.
enum class ModelKind { kBrnn, kBrnnLstm, kGru, kLstm, kMlp, kRelu, kOls, kPoly };
enum class Configuration { kNid, kSid, kEsid };
enum class LayerType { kGru, kLstm, kDense, kLinear, kPoly };
enum class ScalingKind { kNone, kZScore, kMinMax01, kMinMax11 };
enum class Activation { kLinear, kTanh, kSigmoid, kRelu, kLeakyRelu };

namespace internal {

template <class E>
struct Spelling {
  E value;
  const char* name;        // in the JSON: "brnn_lstm"
  const char* enumerator;  // in C++: "kBrnnLstm"
};

// In the order error messages list them.
inline constexpr Spelling<ModelKind> kModelKinds[] = {
    {ModelKind::kBrnn, "brnn", "kBrnn"}, {ModelKind::kBrnnLstm, "brnn_lstm", "kBrnnLstm"},
    {ModelKind::kGru, "gru", "kGru"},    {ModelKind::kLstm, "lstm", "kLstm"},
    {ModelKind::kMlp, "mlp", "kMlp"},    {ModelKind::kRelu, "relu", "kRelu"},
    {ModelKind::kOls, "ols", "kOls"},    {ModelKind::kPoly, "poly", "kPoly"}};
inline constexpr Spelling<Configuration> kConfigurations[] = {
    {Configuration::kNid, "nid", "kNid"},
    {Configuration::kSid, "sid", "kSid"},
    {Configuration::kEsid, "esid", "kEsid"}};
inline constexpr Spelling<LayerType> kLayerTypes[] = {{LayerType::kGru, "gru", "kGru"},
                                                      {LayerType::kLstm, "lstm", "kLstm"},
                                                      {LayerType::kDense, "dense", "kDense"},
                                                      {LayerType::kLinear, "linear", "kLinear"},
                                                      {LayerType::kPoly, "poly", "kPoly"}};
inline constexpr Spelling<ScalingKind> kScalingKinds[] = {
    {ScalingKind::kNone, "none", "kNone"},
    {ScalingKind::kZScore, "zscore", "kZScore"},
    {ScalingKind::kMinMax01, "minmax01", "kMinMax01"},
    {ScalingKind::kMinMax11, "minmax11", "kMinMax11"}};
inline constexpr Spelling<Activation> kActivations[] = {
    {Activation::kLinear, "linear", "kLinear"},
    {Activation::kTanh, "tanh", "kTanh"},
    {Activation::kSigmoid, "sigmoid", "kSigmoid"},
    {Activation::kRelu, "relu", "kRelu"},
    {Activation::kLeakyRelu, "leaky_relu", "kLeakyRelu"}};

// The table of E, chosen by overload.
inline std::span<const Spelling<ModelKind>> SpellingsOf(ModelKind /*tag*/) { return kModelKinds; }
inline std::span<const Spelling<Configuration>> SpellingsOf(Configuration /*tag*/) {
  return kConfigurations;
}
inline std::span<const Spelling<LayerType>> SpellingsOf(LayerType /*tag*/) { return kLayerTypes; }
inline std::span<const Spelling<ScalingKind>> SpellingsOf(ScalingKind /*tag*/) {
  return kScalingKinds;
}
inline std::span<const Spelling<Activation>> SpellingsOf(Activation /*tag*/) {
  return kActivations;
}

template <class E>
const Spelling<E>* SpellingOf(E value) {
  for (const Spelling<E>& s : SpellingsOf(E{})) {
    if (s.value == value) return &s;
  }
  return nullptr;  // a value cast from outside the enum
}

}  // namespace internal

// The name of `value` in the JSON format ("brnn", "esid", "dense", "zscore", "tanh"), or "?"
// for a value outside the enum.
template <class E>
const char* NameOf(E value) {
  const internal::Spelling<E>* s = internal::SpellingOf(value);
  return s != nullptr ? s->name : "?";
}

// The enumerator of `value` as C++ spells it ("kBrnn"), for the exported sources.
template <class E>
const char* EnumeratorOf(E value) {
  const internal::Spelling<E>* s = internal::SpellingOf(value);
  return s != nullptr ? s->enumerator : "?";
}

// The value named `name`; false (and `value` unchanged) if no value of E has that name.
template <class E>
bool FromName(std::string_view name, E* value) {
  const std::span<const internal::Spelling<E>> all = internal::SpellingsOf(E{});
  const auto found =
      std::ranges::find_if(all, [&](const internal::Spelling<E>& s) { return name == s.name; });
  if (found == all.end()) return false;
  *value = found->value;
  return true;
}

// The names of E, in order, for error messages: "none, zscore, minmax01, minmax11".
template <class E>
std::string AllowedNames() {
  std::string names;
  for (const internal::Spelling<E>& s : internal::SpellingsOf(E{})) {
    if (!names.empty()) names += ", ";
    names += s.name;
  }
  return names;
}

// Second-order polynomial features of n inputs: n + n(n+1)/2 (nn/linear_model.h's order).
inline int NumPolynomialFeatures(int n) { return n + n * (n + 1) / 2; }

struct Matrix {
  int rows = 0;
  int cols = 0;
  std::vector<double> data;  // column-major, rows * cols
  double operator()(int r, int c) const {
    return data[static_cast<std::size_t>(c) * static_cast<std::size_t>(rows) +
                static_cast<std::size_t>(r)];
  }
  bool HasShape(int r, int c) const {
    return rows == r && cols == c &&
           data.size() == static_cast<std::size_t>(r) * static_cast<std::size_t>(c);
  }
};

// One layer. type gru / lstm: W (gates·units × inputs), U (gates·units × units), b
// (gates·units × 1), gates in the order [z; r; h] (GRU) or [i; f; g; o] (LSTM); dense:
// y = f(W x + b), W units × inputs; linear: y = W x + b on the flattened window; poly: the
// same on its second-order polynomial features.
struct Layer {
  std::string name;  // weight group in the model file: "gru_fwd", "dense0", "output", "linear"
  LayerType type = LayerType::kDense;
  int inputs = 0;
  int units = 0;         // state size (recurrent) or output width
  bool reverse = false;  // recurrent: reads its part of the window from the end backwards
  Activation activation = Activation::kLinear;
  double leaky_slope = 0.01;
  Matrix W, U, b;

  int gates() const { return type == LayerType::kLstm ? 4 : type == LayerType::kGru ? 3 : 1; }
  bool recurrent() const { return type == LayerType::kGru || type == LayerType::kLstm; }
};

// normalised = (x − offset) / scale per column; kind none has empty vectors.
struct Scaling {
  ScalingKind kind = ScalingKind::kNone;
  std::vector<double> offset;
  std::vector<double> scale;
};

// ν_ISS and ν_δISS of one GRU layer (negative: the condition holds), nn/gru_stability.h.
struct Stability {
  std::string layer;
  double nu_iss = 0.0;
  double nu_diss = 0.0;
};

// Layer structure by kind (window = past + 1 + future samples of num_inputs columns):
//   brnn / brnn_lstm  [fwd cell over samples 0..past, bwd cell (reverse) over past..window−1,
//                      dense "output" on [h_fwd; h_bwd]]
//   gru               [gru0 .. gruK over samples 0..past (each feeds the next), dense output]
//   lstm              [lstm0 .. lstmK over the whole window, dense hidden layers, output]
//   mlp / relu        [dense layers on the flattened window (sample-major), output]
//   ols / poly        [one "linear" / "poly" layer on the flattened window]
struct ModelData {
  int format_version = kFormatVersion;
  ModelKind kind = ModelKind::kBrnn;
  Configuration configuration = Configuration::kNid;
  int num_inputs = 0;
  int num_outputs = 0;
  int past = 0;
  int future = 0;
  int target_offset = 0;  // the output belongs to sample past + target_offset of the window
  std::vector<std::string> input_columns;
  std::vector<std::string> output_columns;
  Scaling input_scaling;
  Scaling output_scaling;
  // esid: for each output, the input column holding its τ_RBD, whose value at the target
  // sample is added to the denormalised output. Empty otherwise.
  std::vector<int> rbd_inputs;
  std::vector<Layer> layers;
  std::vector<Stability> stability;
  std::string provenance_json = "{}";  // the model file's provenance, as JSON text
  std::string dynid_version;

  int window() const { return past + 1 + future; }
  // Samples between an input and the output it completes: the output of Step() after pushing
  // sample k belongs to sample k − latency() (negative: a prediction ahead of the input).
  int latency() const { return future - target_offset; }
  int target_index() const { return past + target_offset; }

  // Shapes consistent with the kind; `error` gets one line naming the layer.
  bool IsValid(std::string* error) const;
};

namespace internal {

inline bool ModelDataScalingFits(const Scaling& s, std::size_t size) {
  if (s.kind == ScalingKind::kNone) return s.offset.empty() && s.scale.empty();
  if (s.offset.size() != size || s.scale.size() != size) return false;
  // Positive and finite (NaN fails both comparisons).
  return std::all_of(s.scale.begin(), s.scale.end(),
                     [](double v) { return v > 0.0 && v <= 1e300; });
}

// The format version, sizes, columns, normalisation and ESID inputs: the error, or "".
inline std::string ModelDataHeaderError(const ModelData& d) {
  const auto n = static_cast<std::size_t>(d.num_inputs);
  const auto m = static_cast<std::size_t>(d.num_outputs);
  if (d.format_version < 1 || d.format_version > kFormatVersion) {
    return "format_version " + std::to_string(d.format_version) + " is not supported (1.." +
           std::to_string(kFormatVersion) + ")";
  }
  if (d.num_inputs < 1 || d.num_outputs < 1) return "needs at least one input and one output";
  if (d.past < 0 || d.future < 0) return "past and future must be >= 0";
  if (d.input_columns.size() != n || d.output_columns.size() != m) {
    return "column names do not match num_inputs / num_outputs";
  }
  if (!ModelDataScalingFits(d.input_scaling, n)) return "normalization/inputs: bad sizes";
  if (!ModelDataScalingFits(d.output_scaling, m)) return "normalization/outputs: bad sizes";
  if (!d.rbd_inputs.empty()) {
    if (d.rbd_inputs.size() != m) return "rbd_inputs: needs one input per output";
    for (int r : d.rbd_inputs) {
      if (r < 0 || r >= d.num_inputs) return "rbd_inputs: index out of range";
    }
    if (d.target_index() < 0 || d.target_index() >= d.window()) {
      return "esid needs its target sample inside the window (target_offset in [-past, future])";
    }
  }
  return "";
}

// Each layer's sizes, parameter shapes and type on its own: the error, or "".
inline std::string ModelDataLayerError(const ModelData& d) {
  if (d.layers.empty()) return "no layers";
  for (const Layer& l : d.layers) {
    if (SpellingOf(l.type) == nullptr) {
      return l.name + ": unknown layer type " + std::to_string(static_cast<int>(l.type));
    }
    if (l.inputs < 1 || l.units < 1) return l.name + ": sizes must be positive";
    const int rows = l.gates() * l.units;
    const int cols = l.type == LayerType::kPoly ? NumPolynomialFeatures(l.inputs) : l.inputs;
    if (!l.W.HasShape(rows, cols)) return l.name + "/W: wrong shape";
    if (!l.b.HasShape(rows, 1)) return l.name + "/b: wrong shape";
    if (l.recurrent() ? !l.U.HasShape(rows, l.units) : !l.U.data.empty()) {
      return l.name + "/U: wrong shape";
    }
  }
  return "";
}

// True if the layers from `first` on are dense, the first fed `in` values, the last linear.
inline bool ModelDataDenseChain(const ModelData& d, std::size_t first, int in) {
  for (std::size_t i = first; i < d.layers.size(); ++i) {
    if (d.layers[i].type != LayerType::kDense || d.layers[i].inputs != in) return false;
    in = d.layers[i].units;
  }
  return d.layers.back().activation == Activation::kLinear;
}

// The recurrent cell of brnn, gru (GRU) and brnn_lstm, lstm (LSTM).
inline LayerType CellOf(ModelKind kind) {
  return kind == ModelKind::kBrnn || kind == ModelKind::kGru ? LayerType::kGru : LayerType::kLstm;
}

// brnn / brnn_lstm: [cell fwd, cell bwd, dense output]; the error, or "".
inline std::string BidirectionalLayersError(const ModelData& d) {
  const std::vector<Layer>& layers = d.layers;
  const LayerType cell = CellOf(d.kind);
  if (layers.size() != 3 || layers[0].type != cell || layers[1].type != cell || layers[0].reverse ||
      !layers[1].reverse || layers[0].inputs != d.num_inputs || layers[1].inputs != d.num_inputs ||
      layers[0].units != layers[1].units || !ModelDataDenseChain(d, 2, 2 * layers[0].units)) {
    const std::string c = NameOf(cell);
    return std::string(NameOf(d.kind)) + ": layers must be [" + c + " fwd, " + c +
           " bwd, dense output]";
  }
  return "";
}

// gru / lstm: stacked cells of the kind, then dense layers (gru: the output alone).
inline std::string StackedLayersError(const ModelData& d) {
  const std::vector<Layer>& layers = d.layers;
  const LayerType cell = CellOf(d.kind);
  std::size_t i = 0;
  int in = d.num_inputs;
  for (; i < layers.size() && layers[i].type == cell; ++i) {
    if (layers[i].inputs != in || layers[i].reverse) return layers[i].name + ": bad input";
    in = layers[i].units;
  }
  if (i == 0 || !ModelDataDenseChain(d, i, in)) {
    const std::string kind = NameOf(d.kind);
    return kind + ": layers must be " + kind + " layers, then dense layers";
  }
  if (d.kind == ModelKind::kGru && i + 1 != layers.size()) return "gru: one dense output layer";
  return "";
}

// The sequence of layers the kind has: the error, or "".
inline std::string ModelDataKindError(const ModelData& d) {
  const std::vector<Layer>& layers = d.layers;
  const std::string kind = NameOf(d.kind);
  const int flat = d.window() * d.num_inputs;
  const Layer& last = layers.back();
  if (last.units != d.num_outputs) return last.name + ": does not produce num_outputs";
  switch (d.kind) {
    case ModelKind::kBrnn:
    case ModelKind::kBrnnLstm:
      return BidirectionalLayersError(d);
    case ModelKind::kGru:
    case ModelKind::kLstm:
      return StackedLayersError(d);
    case ModelKind::kMlp:
    case ModelKind::kRelu:
      if (!ModelDataDenseChain(d, 0, flat)) {
        return kind + ": layers must be dense on the flattened window";
      }
      return "";
    case ModelKind::kOls:
    case ModelKind::kPoly: {
      const LayerType type = d.kind == ModelKind::kOls ? LayerType::kLinear : LayerType::kPoly;
      if (layers.size() != 1 || layers[0].type != type || layers[0].inputs != flat) {
        return kind + ": one '" + NameOf(type) + "' layer on the flattened window";
      }
      return "";
    }
  }
  return "unknown model kind " + std::to_string(static_cast<int>(d.kind));
}

}  // namespace internal

inline bool ModelData::IsValid(std::string* error) const {
  std::string e = internal::ModelDataHeaderError(*this);
  if (e.empty()) e = internal::ModelDataLayerError(*this);
  if (e.empty()) e = internal::ModelDataKindError(*this);
  if (e.empty()) return true;
  if (error != nullptr) *error = e;
  return false;
}

}  // namespace dynid::runtime

#endif  // DYNID_RUNTIME_MODEL_DATA_H_
