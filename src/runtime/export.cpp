#include "dynid/runtime/export.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <string>
#include <string_view>

#include "dynid/core/build_info.h"
#include "dynid/core/error.h"
#include "dynid/io/atomic_file.h"
#include "dynid/nn/gru_stability.h"

namespace dynid::runtime {
namespace {

Matrix FromEigen(const Eigen::MatrixXd& m) {
  Matrix out;
  out.rows = static_cast<int>(m.rows());
  out.cols = static_cast<int>(m.cols());
  out.data.assign(m.data(), m.data() + m.size());
  return out;
}

Eigen::MatrixXd ToEigen(const Matrix& m) {
  return Eigen::Map<const Eigen::MatrixXd>(m.data.data(), m.rows, m.cols);
}

// The runtime's enum of a value the engine names `name` (the spellings are the same: the file
// formats share them).
template <class E>
E Converted(std::string_view name) {
  E out{};
  if (!FromName(name, &out)) {
    throw Error("export: '" + std::string(name) + "' is not one of the runtime's " +
                AllowedNames<E>());
  }
  return out;
}

class ParamLookup {
 public:
  explicit ParamLookup(const nn::ParameterStore<float>& p) : p_(p) {}
  Matrix operator()(const std::string& name) const {
    for (int i = 0; i < p_.size(); ++i) {
      if (p_.name(i) == name) return FromEigen(p_.at(i).value().cast<double>());
    }
    throw Error("export: the model has no parameter '" + name + "'");
  }

 private:
  const nn::ParameterStore<float>& p_;
};

Layer Recurrent(const ParamLookup& p, const std::string& name, LayerType type, int inputs,
                int units, bool reverse) {
  Layer l;
  l.name = name;
  l.type = type;
  l.inputs = inputs;
  l.units = units;
  l.reverse = reverse;
  l.W = p(name + "/W");
  l.U = p(name + "/U");
  l.b = p(name + "/b");
  return l;
}

Layer Dense(const ParamLookup& p, const std::string& name, int inputs, int units, Activation a,
            double slope) {
  Layer l;
  l.name = name;
  l.type = LayerType::kDense;
  l.inputs = inputs;
  l.units = units;
  l.activation = a;
  l.leaky_slope = slope;
  l.W = p(name + "/W");
  l.b = p(name + "/b");
  return l;
}

nlohmann::json RowsJson(const Matrix& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < m.rows; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < m.cols; ++c) row.push_back(m(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

nlohmann::json ScalingJson(const Scaling& s) {
  nlohmann::json j;
  j["kind"] = NameOf(s.kind);
  j["offset"] = s.offset;
  j["scale"] = s.scale;
  return j;
}

// ---- C99 header ------------------------------------------------------------------------------

// Shortest text that reads back as the same float.
std::string FloatLiteral(double v) {
  const auto f = static_cast<float>(v);
  std::string s = fmt::format("{}", f);
  if (s.find_first_of(".e") == std::string::npos && s.find("inf") == std::string::npos) s += ".0";
  return s + "f";
}

// Shortest text that reads back as the same double, with a decimal point.
std::string DoubleLiteral(double v) {
  std::string d = fmt::format("{}", v);
  if (d.find_first_of(".e") == std::string::npos) d += ".0";
  return d;
}

// `static const <type> name[n] = {...};` with `per_line` literals a line (one 0 for an empty v:
// C has no empty arrays).
std::string CArray(const char* type, const std::string& name, const std::vector<double>& v,
                   size_t per_line, std::string (*literal)(double)) {
  std::string s =
      fmt::format("static const {} {}[{}] = {{", type, name, std::max<size_t>(v.size(), 1));
  if (v.empty()) s += literal(0.0);
  for (size_t i = 0; i < v.size(); ++i) {
    if (i % per_line == 0) s += "\n  ";
    s += literal(v[i]);
    if (i + 1 < v.size()) s += ", ";
  }
  return s + "};\n";
}

std::string FloatArray(const std::string& name, const std::vector<double>& v) {
  return CArray("float", name, v, 8, FloatLiteral);
}

std::string DoubleCArray(const std::string& name, const std::vector<double>& v) {
  return CArray("double", name, v, 6, DoubleLiteral);
}

std::string Upper(const std::string& s) {
  std::string u = s;
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

int ActivationCode(Activation a) { return static_cast<int>(a); }

// The kernels every header carries (NAME_ replaced). tanh is Eigen's rational approximation, as
// the engine computes it; σ(x) = ½ tanh(x/2) + ½ as in the engine.
constexpr const char* kCKernels = R"C(
/* The kernels are inlined into their callers, where the sizes are constants, so that the
 * compiler unrolls and vectorises their loops at -O2. */
#if defined(__GNUC__)
#define NAME_INLINE_ static inline __attribute__((always_inline))
#else
#define NAME_INLINE_ static inline
#endif

NAME_INLINE_ float NAME_tanh_(float a) {
  /* Branch-free (selects, the division always done), so that loops over it vectorise. */
  const float clamp = 7.90531110763549805f;
  const float lo = a < -clamp ? -clamp : a;
  const float x = lo > clamp ? clamp : lo;
  const float x2 = x * x;
  float p = x2 * -2.76076847742355e-16f + 2.00018790482477e-13f;
  float q = x2 * 1.19825839466702e-06f + 1.18534705686654e-04f;
  float r;
  p = x2 * p + -8.60467152213735e-11f;
  p = x2 * p + 5.12229709037114e-08f;
  p = x2 * p + 1.48572235717979e-05f;
  p = x2 * p + 6.37261928875436e-04f;
  p = x2 * p + 4.89352455891786e-03f;
  p = x * p;
  q = x2 * q + 2.26843463243900e-03f;
  q = x2 * q + 4.89352518554385e-03f;
  r = p / q;
  return fabsf(a) < 0.0004f ? a : r;
}

NAME_INLINE_ float NAME_sigmoid_(float x) { return 0.5f * NAME_tanh_(0.5f * x) + 0.5f; }

/* y += A x, A rows x cols column-major with leading dimension ld; four columns per pass, so
 * that y is read and written a quarter as often. */
NAME_INLINE_ void NAME_gemv_(const float* restrict A, int ld, const float* restrict x, int rows,
                       int cols, float* restrict y) {
  int i, j = 0;
  for (; j + 4 <= cols; j += 4) {
    const float x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
    const float* restrict a0 = A + (long)j * ld;
    const float* restrict a1 = a0 + ld;
    const float* restrict a2 = a1 + ld;
    const float* restrict a3 = a2 + ld;
    for (i = 0; i < rows; ++i) y[i] += a0[i] * x0 + a1[i] * x1 + a2[i] * x2 + a3[i] * x3;
  }
  for (; j < cols; ++j) {
    const float xj = x[j];
    const float* restrict a = A + (long)j * ld;
    for (i = 0; i < rows; ++i) y[i] += a[i] * xj;
  }
}

/* y = f(W x + b), W rows x cols column-major; act: 0 linear, 1 tanh, 2 sigmoid, 3 relu,
 * 4 leaky relu. */
NAME_INLINE_ void NAME_dense_(const float* restrict W, const float* restrict b,
                        const float* restrict x, int rows, int cols, int act, float slope,
                        float* restrict y) {
  int i;
  for (i = 0; i < rows; ++i) y[i] = b[i];
  NAME_gemv_(W, rows, x, rows, cols, y);
  for (i = 0; i < rows; ++i) {
    const float v = y[i];
    if (act == 1) {
      y[i] = NAME_tanh_(v);
    } else if (act == 2) {
      y[i] = NAME_sigmoid_(v);
    } else if (act == 3) {
      y[i] = v > 0.0f ? v : 0.0f;
    } else if (act == 4) {
      y[i] = v > 0.0f ? v : slope * v;
    }
  }
}

/* y = W x + b in double (the linear models: their least-squares weights need it). */
NAME_INLINE_ void NAME_affine_d_(const double* restrict W, const double* restrict b,
                           const double* restrict x, int rows, int cols, double* restrict y) {
  int i, j;
  for (i = 0; i < rows; ++i) y[i] = b[i];
  for (j = 0; j < cols; ++j) {
    const double xj = x[j];
    const double* restrict w = W + (long)j * rows;
    for (i = 0; i < rows; ++i) y[i] += w[i] * xj;
  }
}

/* One GRU step: p = W x + b of the sample (3n, gates [z; r; h]), h (n) in place, U 3n x n
 * column-major, g scratch of 4n; first: h is zero (no recurrent products). */
NAME_INLINE_ void NAME_gru_step_(const float* restrict U, const float* restrict p, int n,
                           int first, float* restrict h, float* restrict g) {
  int i;
  float* restrict rx = g + 3 * n;
  for (i = 0; i < 3 * n; ++i) g[i] = p[i];
  if (!first) NAME_gemv_(U, 3 * n, h, 2 * n, n, g);
  for (i = 0; i < 2 * n; ++i) g[i] = NAME_sigmoid_(g[i]);
  if (!first) {
    for (i = 0; i < n; ++i) rx[i] = g[n + i] * h[i];
    NAME_gemv_(U + 2 * n, 3 * n, rx, n, n, g + 2 * n);
  }
  for (i = 0; i < n; ++i) {
    const float hc = NAME_tanh_(g[2 * n + i]);
    h[i] = hc + g[i] * (h[i] - hc);
  }
}

/* One LSTM step: p (4n, gates [i; f; g; o]), s = [h; c] (2n) in place, U 4n x n, a scratch 4n. */
NAME_INLINE_ void NAME_lstm_step_(const float* restrict U, const float* restrict p, int n,
                            int first, float* restrict s, float* restrict a) {
  int k;
  float* h = s;
  float* c = s + n;
  for (k = 0; k < 4 * n; ++k) a[k] = p[k];
  if (!first) NAME_gemv_(U, 4 * n, h, 4 * n, n, a);
  for (k = 0; k < n; ++k) {
    const float ig = NAME_sigmoid_(a[k]);
    const float fg = NAME_sigmoid_(a[n + k]);
    const float gg = NAME_tanh_(a[2 * n + k]);
    const float og = NAME_sigmoid_(a[3 * n + k]);
    c[k] = fg * c[k] + ig * gg;
    h[k] = og * NAME_tanh_(c[k]);
  }
}
)C";

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) {
    s.replace(p, from.size(), to);
  }
  return s;
}

int MaxWidth(const ModelData& m) {
  int w = m.num_inputs * m.window();
  for (const Layer& l : m.layers) w = std::max({w, l.units * 4, l.inputs});
  return w;
}

// Body of NAME_project_ (layer-0 projections of one normalised sample) and NAME_eval_.
struct CCode {
  int proj = 0;  // floats cached per sample
  std::string project, eval;
};

// The C names of layer i's parameters: NAME_L<i>_W, _U, _b.
std::string LayerArray(const std::string& N, size_t i, const char* what) {
  return fmt::format("{}_L{}_{}", N, i, what);
}

// A call of NAME_dense_ for layer i from x to y.
std::string DenseCall(const ModelData& m, const std::string& N, size_t i, const std::string& x,
                      const std::string& y) {
  const Layer& l = m.layers[i];
  return fmt::format("  {}_dense_({}, {}, {}, {}, {}, {}, {}, {});\n", N, LayerArray(N, i, "W"),
                     LayerArray(N, i, "b"), x, l.units, l.inputs, ActivationCode(l.activation),
                     FloatLiteral(l.leaky_slope), y);
}

// The dense layers from `first` to the output yn, alternating buffers da and db.
std::string DenseChain(const ModelData& m, const std::string& N, size_t first,
                       const std::string& x0) {
  std::string s;
  std::string in = x0;
  for (size_t i = first; i < m.layers.size(); ++i) {
    const std::string out = i + 1 == m.layers.size() ? "yn" : (i % 2 != 0 ? "da" : "db");
    s += DenseCall(m, N, i, in, out);
    in = out;
  }
  return s;
}

std::string DenseBuffers(const ModelData& m) {
  return fmt::format("  float da[{0}], db[{0}];\n", MaxWidth(m));
}

// brnn, brnn_lstm: both directions' layer-0 projections are cached per sample; the forward
// cell runs over past + t, the backward one over future + t, then the dense output.
CCode CBidirectional(const ModelData& m, const std::string& N) {
  CCode c;
  const auto& L = m.layers;
  const bool lstm = m.kind == ModelKind::kBrnnLstm;
  const int n = L[0].units;
  const int g = L[0].gates() * n;
  c.proj = 2 * g;
  c.project = fmt::format(
      "  {0}_dense_({1}, {2}, xn, {4}, {5}, 0, 0.0f, p);\n"
      "  {0}_dense_({3}, {6}, xn, {4}, {5}, 0, 0.0f, p + {4});\n",
      N, LayerArray(N, 0, "W"), LayerArray(N, 0, "b"), LayerArray(N, 1, "W"), g, m.num_inputs,
      LayerArray(N, 1, "b"));
  const std::string step = lstm ? "lstm_step_" : "gru_step_";
  const int state = lstm ? 2 * n : n;
  c.eval = fmt::format(
      "  float hf[{state2}], hb[{state}], g[{g4}];\n"
      "  int s;\n"
      "  for (s = 0; s < {state}; ++s) hf[s] = hb[s] = 0.0f;\n"
      "  for (s = {state}; s < {state2}; ++s) hf[s] = 0.0f;\n"
      "  for (s = 0; s <= {past}; ++s) {N}_{step}({Uf}, p + s * {ps}, {n}, s == 0, hf, g);\n"
      "  for (s = {last}; s >= {past}; --s)\n"
      "    {N}_{step}({Ub}, p + s * {ps} + {gn}, {n}, s == {last}, hb, g);\n"
      "  for (s = 0; s < {n}; ++s) hf[{n} + s] = hb[s];\n"
      "  (void)xn;\n",
      fmt::arg("state2", 2 * n), fmt::arg("state", state), fmt::arg("g4", 4 * n),
      fmt::arg("past", m.past), fmt::arg("N", N), fmt::arg("step", step),
      fmt::arg("Uf", LayerArray(N, 0, "U")), fmt::arg("Ub", LayerArray(N, 1, "U")),
      fmt::arg("ps", c.proj), fmt::arg("n", n), fmt::arg("last", m.window() - 1),
      fmt::arg("gn", g));
  c.eval += DenseCall(m, N, 2, "hf", "yn");
  return c;
}

// gru, lstm: stacked cells over the window (gru: past + t), layer 0's projections cached per
// sample, each later layer projecting the previous one's sequence; then the dense layers.
CCode CStacked(const ModelData& m, const std::string& N) {
  CCode c;
  const auto& L = m.layers;
  const bool lstm = m.kind == ModelKind::kLstm;
  const std::string step = lstm ? "lstm_step_" : "gru_step_";
  const int steps = lstm ? m.window() : m.past + 1;
  const int width = MaxWidth(m);
  size_t cells = 0;
  while (cells < L.size() && L[cells].type == internal::CellOf(m.kind)) ++cells;
  c.proj = L[0].gates() * L[0].units;
  c.project = fmt::format("  {}_dense_({}, {}, xn, {}, {}, 0, 0.0f, p);\n", N,
                          LayerArray(N, 0, "W"), LayerArray(N, 0, "b"), c.proj, m.num_inputs);
  c.eval = fmt::format(
      "  float seq[2][{steps} * {width}], st[{width}], pr[{width}], g[{width}];\n{bufs}"
      "  int t, k;\n  (void)xn;\n",
      fmt::arg("steps", steps), fmt::arg("width", width), fmt::arg("bufs", DenseBuffers(m)));
  for (size_t l = 0; l < cells; ++l) {
    const Layer& layer = L[l];
    const int n = layer.units;
    const int state = lstm ? 2 * n : n;
    const bool last = l + 1 == cells;
    std::string proj = l == 0 ? fmt::format("p + t * {}", c.proj) : "pr";
    c.eval += fmt::format("  for (k = 0; k < {}; ++k) st[k] = 0.0f;\n", state);
    c.eval += fmt::format("  for (t = 0; t < {}; ++t) {{\n", steps);
    if (l > 0) {
      c.eval += "  " + fmt::format("  {}_dense_({}, {}, seq[{}] + t * {}, {}, {}, 0, 0.0f, pr);\n",
                                   N, LayerArray(N, l, "W"), LayerArray(N, l, "b"), (l - 1) % 2,
                                   L[l - 1].units, layer.gates() * n, layer.inputs);
    }
    c.eval += fmt::format("    {}_{}({}, {}, {}, t == 0, st, g);\n", N, step, LayerArray(N, l, "U"),
                          proj, n);
    if (!last) {
      c.eval +=
          fmt::format("    for (k = 0; k < {0}; ++k) seq[{1}][t * {0} + k] = st[k];\n", n, l % 2);
    }
    c.eval += "  }\n";
  }
  c.eval += "  (void)seq;\n  (void)pr;\n  (void)da;\n  (void)db;\n" + DenseChain(m, N, cells, "st");
  return c;
}

// ols, poly: the (polynomial) features and the affine map, in double.
CCode CLeastSquares(const ModelData& m, const std::string& N) {
  CCode c;
  const Layer& l = m.layers[0];
  const int nf = l.type == LayerType::kPoly ? NumPolynomialFeatures(l.inputs) : l.inputs;
  c.eval = fmt::format(
      "  double f[{nf}], yd[{out}];\n  int i, j, q = {n};\n  (void)p;\n  (void)q;\n  (void)j;\n"
      "  for (i = 0; i < {n}; ++i) f[i] = xn[i];\n",
      fmt::arg("nf", nf), fmt::arg("out", l.units), fmt::arg("n", l.inputs));
  if (l.type == LayerType::kPoly) {
    c.eval += fmt::format(
        "  for (i = 0; i < {n}; ++i)\n    for (j = i; j < {n}; ++j) f[q++] = f[i] * f[j];\n",
        fmt::arg("n", l.inputs));
  }
  c.eval += fmt::format(
      "  {0}_affine_d_({1}, {2}, f, {3}, {4}, yd);\n"
      "  for (i = 0; i < {3}; ++i) yn[i] = (float)yd[i];\n",
      N, LayerArray(N, 0, "W"), LayerArray(N, 0, "b"), l.units, nf);
  return c;
}

CCode CNetwork(const ModelData& m, const std::string& N) {
  switch (m.kind) {
    case ModelKind::kBrnn:
    case ModelKind::kBrnnLstm:
      return CBidirectional(m, N);
    case ModelKind::kGru:
    case ModelKind::kLstm:
      return CStacked(m, N);
    case ModelKind::kMlp:
    case ModelKind::kRelu: {
      CCode c;
      c.eval = DenseBuffers(m) + "  (void)p;\n" + DenseChain(m, N, 0, "xn") +
               "  (void)da;\n  (void)db;\n";
      return c;
    }
    case ModelKind::kOls:
    case ModelKind::kPoly:
      break;
  }
  return CLeastSquares(m, N);
}

std::string CommentColumns(const std::vector<std::string>& cols) {
  std::string s;
  for (size_t i = 0; i < cols.size(); ++i) s += fmt::format(" *   {:>3}  {}\n", i, cols[i]);
  return s;
}

// The header's comment (usage and columns), include guard and size macros.
std::string CPreamble(const ModelData& m, const std::string& N, const std::string& guard) {
  const bool esid = !m.rbd_inputs.empty();
  return fmt::format(
      "/* {N}.h: a {kind} model ({config}) exported by dynid {ver} (dynid export --format c).\n"
      " * Self-contained C99: no allocation, no I/O, only <math.h>. docs/export.md.\n"
      " *\n"
      " *   {N}_state st; {N}_init(&st);\n"
      " *   each tick: if ({N}_step(&st, x, y)) use y;   x: {N}_NUM_INPUTS inputs, y: outputs\n"
      " *\n"
      " * {N}_step pushes one sample (physical units) and, once {N}_WINDOW samples are in,\n"
      " * writes the outputs (physical units) of the sample {N}_LATENCY samples before the one\n"
      " * just pushed (negative: after it) and returns 1; before that it returns 0.\n"
      " * {N}_predict_window takes a whole window, row-major ({N}_WINDOW x {N}_NUM_INPUTS).\n"
      "{esid} *\n * inputs:\n{inputs} * outputs:\n{outputs} */\n"
      "#ifndef {guard}\n#define {guard}\n\n#include <math.h>\n\n"
      "#define {N}_NUM_INPUTS {ni}\n#define {N}_NUM_OUTPUTS {no}\n#define {N}_WINDOW {w}\n"
      "#define {N}_LATENCY {lat}\n#define {N}_FORMAT_VERSION {fv}\n\n",
      fmt::arg("N", N), fmt::arg("kind", NameOf(m.kind)),
      fmt::arg("config", NameOf(m.configuration)), fmt::arg("ver", VersionString()),
      fmt::arg("esid", esid ? " * ESID: each output adds its tau_RBD input column at the target "
                              "sample.\n"
                            : ""),
      fmt::arg("inputs", CommentColumns(m.input_columns)),
      fmt::arg("outputs", CommentColumns(m.output_columns)), fmt::arg("guard", guard),
      fmt::arg("ni", m.num_inputs), fmt::arg("no", m.num_outputs), fmt::arg("w", m.window()),
      fmt::arg("lat",
               m.latency() < 0 ? fmt::format("({})", m.latency()) : std::to_string(m.latency())),
      fmt::arg("fv", m.format_version));
}

// NAME_state: the window of normalised samples (and projections, tau_RBD), each twice so that
// a window is contiguous from any slot.
std::string CStateStruct(const ModelData& m, const std::string& N, int proj) {
  const int W = m.window(), NI = m.num_inputs, NO = m.num_outputs;
  std::string s = "typedef struct {\n";
  s += fmt::format(
      "  float x[{}]; /* normalised samples, each stored twice (slot, slot + window) */\n",
      2 * W * NI);
  if (proj > 0) {
    s += fmt::format("  float p[{}]; /* per-sample input projections W x + b, likewise */\n",
                     2 * W * proj);
  }
  if (!m.rbd_inputs.empty())
    s += fmt::format("  float r[{}]; /* per-sample tau_RBD */\n", 2 * W * NO);
  s += fmt::format(
      "  int head;   /* slot of the next sample */\n  int filled; /* samples held, up to "
      "the window */\n}} {}_state;\n\n",
      N);
  return s;
}

// Normalisation (identity for "none") and weights; ESID's tau_RBD columns.
std::string CParameters(const ModelData& m, const std::string& N) {
  const int NI = m.num_inputs, NO = m.num_outputs;
  std::vector<double> ioff(static_cast<size_t>(NI), 0.0), isc(static_cast<size_t>(NI), 1.0);
  std::vector<double> ooff(static_cast<size_t>(NO), 0.0), osc(static_cast<size_t>(NO), 1.0);
  if (m.input_scaling.kind != ScalingKind::kNone)
    ioff = m.input_scaling.offset, isc = m.input_scaling.scale;
  if (m.output_scaling.kind != ScalingKind::kNone)
    ooff = m.output_scaling.offset, osc = m.output_scaling.scale;
  std::string s = "/* Normalisation in double, as the engine's. */\n";
  s += DoubleCArray(N + "_in_offset_", ioff) + DoubleCArray(N + "_in_scale_", isc);
  s += DoubleCArray(N + "_out_offset_", ooff) + DoubleCArray(N + "_out_scale_", osc);
  for (size_t i = 0; i < m.layers.size(); ++i) {
    const Layer& l = m.layers[i];
    s += fmt::format("/* layer {}: {} ({}), {} -> {} */\n", i, l.name, NameOf(l.type), l.inputs,
                     l.units);
    if (l.type == LayerType::kLinear || l.type == LayerType::kPoly) {
      s += DoubleCArray(fmt::format("{}_L{}_W", N, i), l.W.data);
      s += DoubleCArray(fmt::format("{}_L{}_b", N, i), l.b.data);
      continue;
    }
    s += FloatArray(fmt::format("{}_L{}_W", N, i), l.W.data);
    if (l.recurrent()) s += FloatArray(fmt::format("{}_L{}_U", N, i), l.U.data);
    s += FloatArray(fmt::format("{}_L{}_b", N, i), l.b.data);
  }
  if (!m.rbd_inputs.empty()) {
    s += fmt::format("static const int {}_rbd_[{}] = {{", N, NO);
    for (int j = 0; j < NO; ++j) s += fmt::format("{}{}", j != 0 ? ", " : "", m.rbd_inputs[j]);
    s += "};\n";
  }
  return s;
}

// NAME_project_ and NAME_eval_ around the network's code.
std::string CProjectAndEval(const std::string& N, const CCode& code) {
  std::string s = fmt::format(
      "\n/* Layer-0 projections of one normalised sample. */\n"
      "static inline void {0}_project_(const float* restrict xn, float* restrict p) {{\n{1}"
      "{2}}}\n\n",
      N, code.project.empty() ? "  (void)xn;\n  (void)p;\n" : code.project, "");
  s += fmt::format(
      "/* Normalised outputs of one window of normalised samples xn and their projections p. */\n"
      "static inline void {0}_eval_(const float* restrict xn, const float* restrict p, "
      "float* restrict yn) {{\n{1}}}\n\n",
      N, code.eval);
  return s;
}

std::string CInitAndReset(const ModelData& m, const std::string& N, int ps) {
  const int W = m.window(), NI = m.num_inputs, NO = m.num_outputs;
  const bool esid = !m.rbd_inputs.empty();
  return fmt::format(
      "static inline void {N}_reset({N}_state* st) {{\n  st->head = 0;\n  st->filled = 0;\n}}\n\n"
      "static inline void {N}_init({N}_state* st) {{\n  int i;\n"
      "  for (i = 0; i < {xs}; ++i) st->x[i] = 0.0f;\n{pinit}{rinit}  {N}_reset(st);\n}}\n\n",
      fmt::arg("N", N), fmt::arg("xs", 2 * W * NI),
      fmt::arg(
          "pinit",
          ps > 0 ? fmt::format("  for (i = 0; i < {}; ++i) st->p[i] = 0.0f;\n", 2 * W * ps) : ""),
      fmt::arg(
          "rinit",
          esid ? fmt::format("  for (i = 0; i < {}; ++i) st->r[i] = 0.0f;\n", 2 * W * NO) : ""));
}

// NAME_step: normalise and store one sample (and its projections, tau_RBD), then evaluate the
// window once it is full.
std::string CStep(const ModelData& m, const std::string& N, int ps) {
  const int W = m.window(), NI = m.num_inputs, NO = m.num_outputs;
  const bool esid = !m.rbd_inputs.empty();
  const std::string rbd_add_step =
      esid ? fmt::format(" + st->r[(start + {}) * {} + j]", m.target_index(), NO) : "";
  return fmt::format(
      "static inline int {N}_step({N}_state* st, const float* x, float* y) {{\n"
      "  const int slot = st->head;\n"
      "  float* xs = st->x + slot * {ni};\n"
      "  float yn[{no}];\n"
      "  int j, start;\n"
      "  for (j = 0; j < {ni}; ++j) {{\n"
      "    xs[j] = (float)(((double)x[j] - {N}_in_offset_[j]) / {N}_in_scale_[j]);\n"
      "    xs[{wni} + j] = xs[j];\n"
      "  }}\n{proj}{rbd}"
      "  st->head = slot + 1 == {w} ? 0 : slot + 1;\n"
      "  if (st->filled < {w}) ++st->filled;\n"
      "  if (st->filled < {w}) return 0;\n"
      "  start = st->head; /* the oldest sample of the window */\n"
      "  {N}_eval_(st->x + start * {ni}, {pwin}, yn);\n"
      "  for (j = 0; j < {no}; ++j)\n"
      "    y[j] = (float)({N}_out_offset_[j] + {N}_out_scale_[j] * (double)yn[j]{add});\n"
      "  return 1;\n}}\n\n",
      fmt::arg("N", N), fmt::arg("ni", NI), fmt::arg("no", NO), fmt::arg("wni", W * NI),
      fmt::arg("w", W),
      fmt::arg("proj", ps > 0 ? fmt::format("  {0}_project_(xs, st->p + slot * {1});\n"
                                            "  for (j = 0; j < {1}; ++j) st->p[(slot + {2}) * {1} "
                                            "+ j] = st->p[slot * {1} + j];\n",
                                            N, ps, W)
                              : ""),
      fmt::arg("rbd", esid ? fmt::format("  for (j = 0; j < {0}; ++j) {{\n"
                                         "    st->r[slot * {0} + j] = x[{1}_rbd_[j]];\n"
                                         "    st->r[(slot + {2}) * {0} + j] = x[{1}_rbd_[j]];\n"
                                         "  }}\n",
                                         NO, N, W)
                           : ""),
      fmt::arg("pwin", ps > 0 ? fmt::format("st->p + start * {}", ps) : "0"),
      fmt::arg("add", rbd_add_step));
}

// NAME_predict_window (a whole window at once) and the end of the include guard.
std::string CPredictWindow(const ModelData& m, const std::string& N, int ps,
                           const std::string& guard) {
  const int W = m.window(), NI = m.num_inputs, NO = m.num_outputs;
  const std::string rbd_add_window =
      m.rbd_inputs.empty()
          ? ""
          : fmt::format(" + window[{} * {} + {}_rbd_[j]]", m.target_index(), NI, N);
  return fmt::format(
      "static inline void {N}_predict_window(const float* window, float* y) {{\n"
      "  float xn[{wni}];\n{pdecl}"
      "  float yn[{no}];\n"
      "  int s, j;\n"
      "  for (s = 0; s < {w}; ++s) {{\n"
      "    for (j = 0; j < {ni}; ++j)\n"
      "      xn[s * {ni} + j] =\n"
      "          (float)(((double)window[s * {ni} + j] - {N}_in_offset_[j]) / {N}_in_scale_[j]);\n"
      "{pcall}  }}\n"
      "  {N}_eval_(xn, {pwin}, yn);\n"
      "  for (j = 0; j < {no}; ++j)\n"
      "    y[j] = (float)({N}_out_offset_[j] + {N}_out_scale_[j] * (double)yn[j]{add});\n"
      "}}\n\n#endif /* {guard} */\n",
      fmt::arg("N", N), fmt::arg("ni", NI), fmt::arg("no", NO), fmt::arg("wni", W * NI),
      fmt::arg("w", W), fmt::arg("guard", guard),
      fmt::arg("pdecl", ps > 0 ? fmt::format("  float p[{}];\n", W * ps) : ""),
      fmt::arg("pcall",
               ps > 0 ? fmt::format("    {}_project_(xn + s * {}, p + s * {});\n", N, NI, ps) : ""),
      fmt::arg("pwin", ps > 0 ? "p" : "0"), fmt::arg("add", rbd_add_window));
}

std::string CHeader(const ModelData& m, const std::string& N) {
  const std::string guard = Upper(N) + "_H_";
  const CCode code = CNetwork(m, N);
  std::string s = CPreamble(m, N, guard);
  s += CStateStruct(m, N, code.proj);
  s += CParameters(m, N);
  s += Replace(kCKernels, "NAME", N);
  s += CProjectAndEval(N, code);
  s += CInitAndReset(m, N, code.proj);
  s += CStep(m, N, code.proj);
  s += CPredictWindow(m, N, code.proj, guard);
  return s;
}

// ---- C++ header --------------------------------------------------------------------------

std::string DoubleArray(const std::string& name, const std::vector<double>& v) {
  std::string s = fmt::format("inline constexpr double {}[] = {{", name);
  if (v.empty()) s += "0.0";
  for (size_t i = 0; i < v.size(); ++i) {
    if (i % 6 == 0) s += "\n    ";
    s += fmt::format("{}", v[i]);
    if (i + 1 < v.size()) s += ", ";
  }
  return s + "};\n";
}

// A C++ string literal (octal escapes are never ambiguous).
std::string Quote(const std::string& text) {
  std::string s = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      s += '\\';
      s += ch;
    } else if (c < 0x20 || c == 0x7f) {
      s += fmt::format("\\{:03o}", c);
    } else {
      s += ch;
    }
  }
  return s + "\"";
}

std::string Strings(const std::vector<std::string>& v) {
  std::string s = "{";
  for (size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i != 0 ? ", " : "", Quote(v[i]));
  return s + "}";
}

std::string Doubles(const std::vector<double>& v) {
  std::string s = "{";
  for (size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i != 0 ? ", " : "", v[i]);
  return s + "}";
}

std::string CppType(const ModelData& m) {
  switch (m.kind) {
    case ModelKind::kBrnn:
    case ModelKind::kBrnnLstm:
      return fmt::format("::dynid::runtime::Brnn<::dynid::runtime::{}, {}, {}, {}>",
                         m.kind == ModelKind::kBrnn ? "Gru" : "Lstm", m.num_inputs, m.num_outputs,
                         m.layers[0].units);
    case ModelKind::kGru:
      return "::dynid::runtime::GruStack";
    case ModelKind::kLstm:
      return "::dynid::runtime::LstmStack";
    case ModelKind::kMlp:
    case ModelKind::kRelu:
      return "::dynid::runtime::Mlp";
    case ModelKind::kOls:
    case ModelKind::kPoly:
      break;
  }
  return "::dynid::runtime::Linear";
}

std::string CppHeader(const ModelData& m, const std::string& N) {
  const std::string guard = Upper(N) + "_HPP_";
  std::string s = fmt::format(
      "// {N}.h: a {kind} model ({config}) exported by dynid {ver} (dynid export --format cpp)\n"
      "// for dynid's header-only runtime (dynid/runtime/models.h, docs/export.md):\n"
      "//   {N}::Model model = {N}::Create();   // allocates once\n"
      "//   each tick: if (model.Step(x, y)) use y;  // no allocation, no exceptions\n"
      "#ifndef {guard}\n#define {guard}\n\n#include \"dynid/runtime/models.h\"\n\n"
      "namespace {N} {{\n\n"
      "inline constexpr int kNumInputs = {ni};\ninline constexpr int kNumOutputs = {no};\n"
      "inline constexpr int kWindow = {w};\ninline constexpr int kLatency = {lat};\n\n"
      "using Model = {type};\n\nnamespace weights {{\n",
      fmt::arg("N", N), fmt::arg("kind", NameOf(m.kind)),
      fmt::arg("config", NameOf(m.configuration)), fmt::arg("ver", VersionString()),
      fmt::arg("guard", guard), fmt::arg("ni", m.num_inputs), fmt::arg("no", m.num_outputs),
      fmt::arg("w", m.window()), fmt::arg("lat", m.latency()), fmt::arg("type", CppType(m)));
  for (size_t i = 0; i < m.layers.size(); ++i) {
    const Layer& l = m.layers[i];
    s += DoubleArray(fmt::format("L{}_W", i), l.W.data);
    if (l.recurrent()) s += DoubleArray(fmt::format("L{}_U", i), l.U.data);
    s += DoubleArray(fmt::format("L{}_b", i), l.b.data);
  }
  s += "}  // namespace weights\n\n";
  s += "// The model as data (the same as the JSON export).\n";
  s += "inline ::dynid::runtime::ModelData Data() {\n";
  s += "  namespace rt = ::dynid::runtime;\n";
  s +=
      "  auto mat = [](int rows, int cols, const double* v) {\n"
      "    rt::Matrix m;\n    m.rows = rows;\n    m.cols = cols;\n"
      "    m.data.assign(v, v + static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));\n"
      "    return m;\n  };\n";
  s += "  rt::ModelData d;\n";
  s += fmt::format(
      "  d.format_version = {};\n  d.kind = rt::ModelKind::{};\n"
      "  d.configuration = rt::Configuration::{};\n",
      m.format_version, EnumeratorOf(m.kind), EnumeratorOf(m.configuration));
  s += fmt::format("  d.num_inputs = {};\n  d.num_outputs = {};\n", m.num_inputs, m.num_outputs);
  s += fmt::format("  d.past = {};\n  d.future = {};\n  d.target_offset = {};\n", m.past, m.future,
                   m.target_offset);
  s += fmt::format("  d.input_columns = {};\n  d.output_columns = {};\n", Strings(m.input_columns),
                   Strings(m.output_columns));
  for (const auto& [field, sc] :
       {std::pair{"input_scaling", &m.input_scaling}, {"output_scaling", &m.output_scaling}}) {
    s += fmt::format(
        "  d.{0}.kind = rt::ScalingKind::{1};\n  d.{0}.offset = {2};\n  d.{0}.scale = {3};\n",
        field, EnumeratorOf(sc->kind), sc->offset.empty() ? "{}" : Doubles(sc->offset),
        sc->scale.empty() ? "{}" : Doubles(sc->scale));
  }
  if (!m.rbd_inputs.empty())
    s += fmt::format("  d.rbd_inputs = {{{}}};\n", fmt::join(m.rbd_inputs, ", "));
  for (size_t i = 0; i < m.layers.size(); ++i) {
    const Layer& l = m.layers[i];
    s += "  {\n    rt::Layer l;\n";
    s += fmt::format(
        "    l.name = {};\n    l.type = rt::LayerType::{};\n    l.inputs = {};\n"
        "    l.units = {};\n",
        Quote(l.name), EnumeratorOf(l.type), l.inputs, l.units);
    s += fmt::format(
        "    l.reverse = {};\n    l.activation = rt::Activation::{};\n"
        "    l.leaky_slope = {};\n",
        l.reverse ? "true" : "false", EnumeratorOf(l.activation), l.leaky_slope);
    s += fmt::format("    l.W = mat({}, {}, weights::L{}_W);\n", l.W.rows, l.W.cols, i);
    if (l.recurrent())
      s += fmt::format("    l.U = mat({}, {}, weights::L{}_U);\n", l.U.rows, l.U.cols, i);
    s += fmt::format("    l.b = mat({}, 1, weights::L{}_b);\n", l.b.rows, i);
    s += "    d.layers.push_back(std::move(l));\n  }\n";
  }
  for (const Stability& st : m.stability) {
    s += fmt::format("  d.stability.push_back({{{}, {}, {}}});\n", Quote(st.layer), st.nu_iss,
                     st.nu_diss);
  }
  s += fmt::format("  d.dynid_version = {};\n  d.provenance_json = {};\n", Quote(m.dynid_version),
                   Quote(m.provenance_json));
  s += "  return d;\n}\n\n";
  s += "inline Model Create() { return Model(Data()); }\n\n";
  s += fmt::format("}}  // namespace {}\n\n#endif  // {}\n", N, guard);
  return s;
}

bool IsIdentifier(const std::string& s) {
  if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0])) != 0) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
  });
}

}  // namespace

const char* ExportFormatToString(ExportFormat format) {
  switch (format) {
    case ExportFormat::kC:
      return "c";
    case ExportFormat::kCpp:
      return "cpp";
    case ExportFormat::kJson:
      break;
  }
  return "json";
}

bool StringToExportFormat(const std::string& name, ExportFormat* format) {
  const auto all = {ExportFormat::kC, ExportFormat::kCpp, ExportFormat::kJson};
  const auto* it = std::find_if(all.begin(), all.end(),
                                [&](ExportFormat f) { return name == ExportFormatToString(f); });
  if (it == all.end()) return false;
  *format = *it;
  return true;
}

bool ExportOptions::IsValid(std::string* error) const {
  if (!IsIdentifier(name)) {
    if (error != nullptr) *error = "export name '" + name + "' is not a C identifier";
    return false;
  }
  return true;
}

namespace {

Scaling ScalingOf(const io::ColumnScaling& s) {
  Scaling out;
  out.kind = Converted<ScalingKind>(io::ScalingKindToString(s.kind));
  if (s.kind != io::ScalingKind::kNone) {
    out.offset.assign(s.offset.data(), s.offset.data() + s.offset.size());
    out.scale.assign(s.scale.data(), s.scale.data() + s.scale.size());
  }
  return out;
}

// The kind, columns, window and normalisation of a model (its layers apart).
ModelData ModelShape(const train::TrainedModel& model) {
  ModelData d;
  d.kind = Converted<ModelKind>(train::ModelKindToString(model.kind));
  d.configuration =
      Converted<Configuration>(train::ModelConfigurationToString(model.columns.configuration));
  d.num_inputs = static_cast<int>(model.columns.inputs.size());
  d.num_outputs = static_cast<int>(model.columns.outputs.size());
  d.past = model.window.past;
  d.future = model.window.future;
  d.target_offset = model.window.target_offset;
  d.input_columns = model.columns.inputs;
  d.output_columns = model.columns.outputs;
  d.input_scaling = ScalingOf(model.input_scaling);
  d.output_scaling = ScalingOf(model.output_scaling);
  return d;
}

// ESID: the input column of each output's tau_RBD.
void AddRbdInputs(const train::TrainedModel& model, ModelData* d) {
  if (d->configuration != Configuration::kEsid) return;
  for (const std::string& r : model.columns.rbd) {
    const auto it = std::find(d->input_columns.begin(), d->input_columns.end(), r);
    if (it == d->input_columns.end()) {
      throw Error("export: esid model has no input column '" + r + "' for its tau_RBD");
    }
    d->rbd_inputs.push_back(static_cast<int>(it - d->input_columns.begin()));
  }
}

// ols, poly: one affine layer on the flattened window (poly: on its polynomial features).
void AddLinearLayer(const train::TrainedModel& model, ModelData* d) {
  Layer l;
  l.name = "linear";
  l.type = model.linear->polynomial() ? LayerType::kPoly : LayerType::kLinear;
  l.inputs = d->num_inputs * d->window();
  l.units = d->num_outputs;
  l.W = FromEigen(model.linear->W());
  l.b = FromEigen(model.linear->b());
  d->layers.push_back(std::move(l));
}

// The recurrent layers (both directions of a brnn, or the stack of a gru/lstm) and the dense
// ones (hidden, where the kind has them, then the output), with each GRU's stability bounds.
void AddNetworkLayers(const train::TrainedModel& model, ModelData* d) {
  const nn::ModelConfig& c = model.network_config;
  const ParamLookup p(model.network->parameters());
  const auto act = Converted<Activation>(nn::ActivationToString(c.activation));
  const ModelKind k = d->kind;
  const bool bidirectional = k == ModelKind::kBrnn || k == ModelKind::kBrnnLstm;
  const LayerType cell = internal::CellOf(k);
  const std::string cell_name = NameOf(cell);  // also the weight groups' prefix
  int in = 0;
  if (bidirectional) {
    const int n = c.units.front();
    d->layers.push_back(Recurrent(p, cell_name + "_fwd", cell, d->num_inputs, n, false));
    d->layers.push_back(Recurrent(p, cell_name + "_bwd", cell, d->num_inputs, n, true));
    in = 2 * n;
  } else if (k == ModelKind::kGru || k == ModelKind::kLstm) {
    in = d->num_inputs;
    for (size_t i = 0; i < c.units.size(); ++i) {
      d->layers.push_back(
          Recurrent(p, fmt::format("{}{}", cell_name, i), cell, in, c.units[i], false));
      in = c.units[i];
    }
  } else {
    in = d->num_inputs * d->window();
  }
  if (!bidirectional && k != ModelKind::kGru) {
    for (size_t i = 0; i < c.hidden.size(); ++i) {
      d->layers.push_back(Dense(p, fmt::format("dense{}", i), in, c.hidden[i], act, c.leaky_slope));
      in = c.hidden[i];
    }
  }
  d->layers.push_back(Dense(p, "output", in, d->num_outputs, Activation::kLinear, c.leaky_slope));
  for (const Layer& l : d->layers) {
    if (l.type != LayerType::kGru) continue;
    const nn::GruStabilityBounds b =
        nn::ComputeGruStability(ToEigen(l.W), ToEigen(l.U), ToEigen(l.b));
    d->stability.push_back({l.name, b.nu_iss, b.nu_diss});
  }
}

}  // namespace
ModelData ToModelData(const train::TrainedModel& model) {
  if (model.network && model.network_config.series) {
    // The runtime's models are many-to-one on a window; a series model needs the LSTM's state
    // carried from step to step, which the runtime does not have yet.
    throw Error(
        "a sequence-to-sequence model (data.sequence = \"series\") cannot be exported: the "
        "runtime runs windowed many-to-one models only; train with data.sequence = \"window\" "
        "to export");
  }
  ModelData d = ModelShape(model);
  AddRbdInputs(model, &d);
  if (model.is_linear()) {
    AddLinearLayer(model, &d);
  } else {
    AddNetworkLayers(model, &d);
  }
  d.provenance_json = model.provenance.is_null() ? "{}" : model.provenance.dump();
  d.dynid_version = model.provenance.is_object() && model.provenance.contains("dynid_version") &&
                            model.provenance["dynid_version"].is_string()
                        ? model.provenance["dynid_version"].get<std::string>()
                        : VersionString();
  std::string error;
  if (!d.IsValid(&error)) throw Error("export: " + error);
  return d;
}

namespace {

// f() with its errors prefixed by the model file's name (unless they start with it).
template <class F>
auto NamingTheFile(const std::filesystem::path& model_file, F f) {
  try {
    return f();
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.rfind(model_file.string(), 0) == 0) throw;
    throw Error(model_file.string() + ": " + what);
  }
}

}  // namespace

ModelData LoadModelData(const std::filesystem::path& model_file) {
  return NamingTheFile(model_file,
                       [&] { return ToModelData(train::LoadTrainedModel(model_file)); });
}

std::string ToJson(const ModelData& m) {
  nlohmann::ordered_json j;
  j["format"] = kJsonFormat;
  j["format_version"] = m.format_version;
  j["kind"] = NameOf(m.kind);
  j["configuration"] = NameOf(m.configuration);
  j["num_inputs"] = m.num_inputs;
  j["num_outputs"] = m.num_outputs;
  j["window"] = {{"past", m.past},
                 {"future", m.future},
                 {"target_offset", m.target_offset},
                 {"length", m.window()},
                 {"latency", m.latency()}};
  j["columns"] = {{"inputs", m.input_columns}, {"outputs", m.output_columns}};
  j["normalization"] = {{"inputs", ScalingJson(m.input_scaling)},
                        {"outputs", ScalingJson(m.output_scaling)}};
  j["rbd_inputs"] = m.rbd_inputs;
  j["rigid_body"] = nullptr;  // reserved: a rigid-body part (format version 2)
  nlohmann::ordered_json layers = nlohmann::ordered_json::array();
  for (const Layer& l : m.layers) {
    nlohmann::ordered_json lj;
    lj["name"] = l.name;
    lj["type"] = NameOf(l.type);
    lj["inputs"] = l.inputs;
    lj["units"] = l.units;
    lj["reverse"] = l.reverse;
    lj["activation"] = NameOf(l.activation);
    lj["leaky_slope"] = l.leaky_slope;
    lj["W"] = RowsJson(l.W);
    if (l.recurrent()) lj["U"] = RowsJson(l.U);
    lj["b"] = l.b.data;
    layers.push_back(std::move(lj));
  }
  j["layers"] = std::move(layers);
  nlohmann::ordered_json st = nlohmann::ordered_json::array();
  for (const Stability& s : m.stability) {
    st.push_back({{"layer", s.layer}, {"nu_iss", s.nu_iss}, {"nu_diss", s.nu_diss}});
  }
  j["stability"] = std::move(st);
  j["dynid_version"] = m.dynid_version;
  j["provenance"] = nlohmann::ordered_json::parse(m.provenance_json);
  return j.dump() + "\n";
}

std::string ExportText(const ModelData& model, const ExportOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  if (!model.IsValid(&error)) throw Error("export: " + error);
  switch (options.format) {
    case ExportFormat::kC:
      return CHeader(model, options.name);
    case ExportFormat::kCpp:
      return CppHeader(model, options.name);
    case ExportFormat::kJson:
      break;
  }
  return ToJson(model);
}

ExportSummary ExportModelFile(const std::filesystem::path& model_file,
                              const std::filesystem::path& out, const ExportOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const train::TrainedModel model =
      NamingTheFile(model_file, [&] { return train::LoadTrainedModel(model_file); });
  const ModelData data = NamingTheFile(model_file, [&] { return ToModelData(model); });
  io::WriteFileAtomic(out, ExportText(data, options));
  ExportSummary summary;
  if (model.physics) {
    summary.rigid_body = fmt::format(
        "its {} inputs are the rigid-body torques of {}; qdd: {}", model.physics->options().column,
        model.physics->ModelDescription(), model.physics->AccelerationDescription());
  }
  return summary;
}

}  // namespace dynid::runtime
