// A trained model as plain data: what `dynid export --format json` writes and what the
// header-only runtime (runtime/models.h) is built from. Depends on the standard library only.
//
// Weights are kept in double, exactly as the model file holds them (float32 networks, float64
// linear models); the runtime rounds them to float when it is constructed. Matrices are
// column-major (as Eigen): entry (r, c) is data[c * rows + r].
#ifndef DYNID_RUNTIME_MODEL_DATA_H_
#define DYNID_RUNTIME_MODEL_DATA_H_

#include <cstddef>
#include <string>
#include <vector>

namespace dynid::runtime {

// Version of the JSON format and of ModelData's meaning. Version 1 has no rigid-body part:
// SID/ESID models take τ_RBD as input columns. A later version may add one (issue 17).
inline constexpr int kFormatVersion = 1;
inline constexpr const char* kJsonFormat = "dynid-runtime-model";

enum class Activation { kLinear, kTanh, kSigmoid, kRelu, kLeakyRelu };

inline const char* ActivationName(Activation a) {
  switch (a) {
    case Activation::kTanh:
      return "tanh";
    case Activation::kSigmoid:
      return "sigmoid";
    case Activation::kRelu:
      return "relu";
    case Activation::kLeakyRelu:
      return "leaky_relu";
    case Activation::kLinear:
      break;
  }
  return "linear";
}

inline bool ActivationFromName(const std::string& name, Activation* a) {
  for (Activation c : {Activation::kLinear, Activation::kTanh, Activation::kSigmoid,
                       Activation::kRelu, Activation::kLeakyRelu}) {
    if (name == ActivationName(c)) {
      *a = c;
      return true;
    }
  }
  return false;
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

// One layer. type "gru" / "lstm": W (gates·units × inputs), U (gates·units × units), b
// (gates·units × 1), gates in the order [z; r; h] (GRU) or [i; f; g; o] (LSTM); "dense":
// y = f(W x + b), W units × inputs; "linear": y = W x + b on the flattened window; "poly": the
// same on its second-order polynomial features.
struct Layer {
  std::string name;  // weight group in the model file: "gru_fwd", "dense0", "output", "linear"
  std::string type;  // "gru", "lstm", "dense", "linear", "poly"
  int inputs = 0;
  int units = 0;         // state size (recurrent) or output width
  bool reverse = false;  // recurrent: reads its part of the window from the end backwards
  Activation activation = Activation::kLinear;
  double leaky_slope = 0.01;
  Matrix W, U, b;

  int gates() const { return type == "lstm" ? 4 : type == "gru" ? 3 : 1; }
  bool recurrent() const { return type == "gru" || type == "lstm"; }
};

// normalised = (x − offset) / scale per column; kind "none" has empty vectors.
struct Scaling {
  std::string kind = "none";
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
  std::string kind;
  std::string configuration = "nid";  // nid | sid | esid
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

inline bool ModelData::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error != nullptr) *error = m;
    return false;
  };
  const auto n = static_cast<std::size_t>(num_inputs);
  const auto m = static_cast<std::size_t>(num_outputs);
  if (format_version < 1 || format_version > kFormatVersion) {
    return fail("format_version " + std::to_string(format_version) + " is not supported (1.." +
                std::to_string(kFormatVersion) + ")");
  }
  if (num_inputs < 1 || num_outputs < 1) return fail("needs at least one input and one output");
  if (past < 0 || future < 0) return fail("past and future must be >= 0");
  if (input_columns.size() != n || output_columns.size() != m) {
    return fail("column names do not match num_inputs / num_outputs");
  }
  auto check_scaling = [&](const Scaling& s, std::size_t size) {
    if (s.kind == "none") return s.offset.empty() && s.scale.empty();
    if (s.offset.size() != size || s.scale.size() != size) return false;
    for (double v : s.scale) {
      if (!(v > 0.0) || v > 1e300) return false;
    }
    return true;
  };
  if (!check_scaling(input_scaling, n)) return fail("normalization/inputs: bad sizes");
  if (!check_scaling(output_scaling, m)) return fail("normalization/outputs: bad sizes");
  if (!rbd_inputs.empty()) {
    if (rbd_inputs.size() != m) return fail("rbd_inputs: needs one input per output");
    for (int r : rbd_inputs) {
      if (r < 0 || r >= num_inputs) return fail("rbd_inputs: index out of range");
    }
    if (target_index() < 0 || target_index() >= window()) {
      return fail(
          "esid needs its target sample inside the window (target_offset in [-past, future])");
    }
  }
  if (layers.empty()) return fail("no layers");
  for (const Layer& l : layers) {
    if (l.inputs < 1 || l.units < 1) return fail(l.name + ": sizes must be positive");
    const int rows = l.gates() * l.units;
    const int cols = l.type == "poly" ? NumPolynomialFeatures(l.inputs) : l.inputs;
    if (!l.W.HasShape(rows, cols)) return fail(l.name + "/W: wrong shape");
    if (!l.b.HasShape(rows, 1)) return fail(l.name + "/b: wrong shape");
    if (l.recurrent() ? !l.U.HasShape(rows, l.units) : !l.U.data.empty()) {
      return fail(l.name + "/U: wrong shape");
    }
    if (l.type != "gru" && l.type != "lstm" && l.type != "dense" && l.type != "linear" &&
        l.type != "poly") {
      return fail(l.name + ": unknown layer type '" + l.type + "'");
    }
  }
  const int flat = window() * num_inputs;
  const Layer& last = layers.back();
  if (last.units != num_outputs) return fail(last.name + ": does not produce num_outputs");
  auto chain = [&](std::size_t first, int in) {  // dense layers from `first`, fed `in` values
    for (std::size_t i = first; i < layers.size(); ++i) {
      if (layers[i].type != "dense" || layers[i].inputs != in) return false;
      in = layers[i].units;
    }
    return layers.back().activation == Activation::kLinear;
  };
  if (kind == "brnn" || kind == "brnn_lstm") {
    const std::string cell = kind == "brnn" ? "gru" : "lstm";
    if (layers.size() != 3 || layers[0].type != cell || layers[1].type != cell ||
        layers[0].reverse || !layers[1].reverse || layers[0].inputs != num_inputs ||
        layers[1].inputs != num_inputs || layers[0].units != layers[1].units ||
        !chain(2, 2 * layers[0].units)) {
      return fail(kind + ": layers must be [" + cell + " fwd, " + cell + " bwd, dense output]");
    }
    return true;
  }
  if (kind == "gru" || kind == "lstm") {
    std::size_t i = 0;
    int in = num_inputs;
    for (; i < layers.size() && layers[i].type == kind; ++i) {
      if (layers[i].inputs != in || layers[i].reverse) return fail(layers[i].name + ": bad input");
      in = layers[i].units;
    }
    if (i == 0 || !chain(i, in)) {
      return fail(kind + ": layers must be " + kind + " layers, then dense layers");
    }
    if (kind == "gru" && i + 1 != layers.size()) return fail("gru: one dense output layer");
    return true;
  }
  if (kind == "mlp" || kind == "relu") {
    if (!chain(0, flat)) return fail(kind + ": layers must be dense on the flattened window");
    return true;
  }
  if (kind == "ols" || kind == "poly") {
    const std::string type = kind == "ols" ? "linear" : "poly";
    if (layers.size() != 1 || layers[0].type != type || layers[0].inputs != flat) {
      return fail(kind + ": one '" + type + "' layer on the flattened window");
    }
    return true;
  }
  return fail("unknown model kind '" + kind + "'");
}

}  // namespace dynid::runtime

#endif  // DYNID_RUNTIME_MODEL_DATA_H_
