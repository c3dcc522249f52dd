// Single-step latency, batch 1, of every model kind as a control loop runs it: one new sample
// in, the outputs of one window out (physical units, normalisation included).
//
//   BM_Engine/<model>      the engine's inference path (what `dynid predict` runs): the window
//                          gathered from a ring of normalised samples, TrainedModel::
//                          PredictNormalized on a batch of 1, outputs denormalised;
//   BM_Runtime/<model>     runtime::AnyModel::Step (header-only runtime, sizes from the data);
//   BM_RuntimeFixed/...    runtime::Brnn<Gru, 14, 7, 64>::Step (sizes as template parameters,
//                          what `dynid export --format cpp` instantiates);
//   BM_RuntimeFixed2Threads/...  the same after SetThreads(2) (forward chains on a helper);
//   BM_C/<model>           NAME_step of the exported C header, compiled here with
//                          `cc -std=c99 -O2` (no -march: any x86-64) into a shared object;
//   BM_CNative/<model>     the same header with `cc -std=c99 -O3 -march=native`.
// Models: the Baxter study's BRNN (14 inputs, 64 GRU units per direction, window 11 = 5 past +
// t + 5 future, 7 outputs) and its LSTM-cell, unidirectional-GRU and 64-128-64 MLP variants;
// the LSTM study's scheme 1 (100 units, dense 25, window 10); the hexapod study's regressors
// (4 samples of 3 measured + 3 desired angles → 3 outputs 2 samples ahead: OLS, 2nd-order
// polynomial, leaky-ReLU 100); the joint-module network (3-10-1 tanh). Weights are seeded
// random (speed does not depend on their values). PyTorch's peer: runtime_peer_torch.py;
// benchmarks/compare_runtime_peers.sh runs both and prints the ratios.
//
//   build/release/benchmarks/dynid_runtime_benchmark
#include <benchmark/benchmark.h>
#include <dlfcn.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "dynid/nn/model.h"
#include "dynid/runtime/export.h"
#include "dynid/runtime/models.h"
#include "dynid/train/model_store.h"
#include "dynid/train/trainer.h"

namespace {

using namespace dynid;  // NOLINT(build/namespaces): a benchmark program

struct Spec {
  std::string name, kind;
  int inputs, outputs, past, future, offset;
  std::vector<int> units, hidden;
  nn::Activation activation = nn::Activation::kTanh;
};

std::vector<Spec> Specs() {
  using A = nn::Activation;
  return {
      {"baxter_brnn", "brnn", 14, 7, 5, 5, 0, {64}, {}},
      {"baxter_brnn_lstm", "brnn_lstm", 14, 7, 5, 5, 0, {64}, {}},
      {"baxter_gru", "gru", 14, 7, 5, 5, 0, {64}, {}},
      {"baxter_mlp", "mlp", 14, 7, 5, 5, 0, {}, {64, 128, 64}},
      {"lstm_scheme1", "lstm", 14, 7, 9, 0, 0, {100}, {25}},
      {"hexapod_ols", "ols", 6, 3, 3, 0, 2, {}, {}},
      {"hexapod_poly", "poly", 6, 3, 3, 0, 2, {}, {}},
      {"hexapod_relu100", "relu", 6, 3, 3, 0, 2, {}, {100}, A::kLeakyRelu},
      {"joint_module_3_10_1", "mlp", 3, 1, 0, 0, 0, {}, {10}, A::kTanh},
  };
}

io::ColumnScaling RandomScaling(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.5, 2.0);
  io::ColumnScaling s;
  s.kind = io::ScalingKind::kZScore;
  s.offset.resize(n);
  s.scale.resize(n);
  for (int i = 0; i < n; ++i) s.offset(i) = u(rng) - 1.0, s.scale(i) = u(rng);
  return s;
}

train::TrainedModel Make(const Spec& s) {
  std::mt19937 rng(11);
  train::TrainedModel m;
  m.kind = train::StringToModelKind(s.kind);
  for (int i = 0; i < s.inputs; ++i) m.columns.inputs.push_back(fmt::format("x{}", i));
  for (int i = 0; i < s.outputs; ++i) m.columns.outputs.push_back(fmt::format("y{}", i));
  m.window.past = s.past;
  m.window.future = s.future;
  m.window.target_offset = s.offset;
  m.input_scaling = RandomScaling(s.inputs, rng);
  m.output_scaling = RandomScaling(s.outputs, rng);
  const int flat = s.inputs * m.window.length();
  if (s.kind == "ols" || s.kind == "poly") {
    const int f = s.kind == "poly" ? nn::NumPolynomialFeatures(flat) : flat;
    nn::LinearModel lm;
    lm.Set(flat, s.kind == "poly", Eigen::MatrixXd::Random(s.outputs, f) * 0.1,
           Eigen::VectorXd::Random(s.outputs));
    m.linear = std::move(lm);
    return m;
  }
  train::ModelSpec spec;
  spec.kind = m.kind;
  spec.units.assign(s.units.begin(), s.units.end());
  spec.hidden.assign(s.hidden.begin(), s.hidden.end());
  spec.activation = s.activation;
  m.network_config = train::NetworkConfigOf(spec, s.inputs, s.outputs, m.window);
  m.network = nn::CreateModel<float>(m.network_config);
  return m;
}

constexpr int kSamples = 1024;  // rotating inputs

std::vector<float> Samples(int n) {
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<float> x(static_cast<size_t>(kSamples * n));
  for (float& v : x) v = g(rng);
  return x;
}

void BM_Engine(benchmark::State& state, const Spec& spec) {
  const train::TrainedModel m = Make(spec);
  const int n_in = spec.inputs, n_out = spec.outputs, W = m.window.length();
  const std::vector<float> x = Samples(n_in);
  const io::ColumnScaling& is = m.input_scaling;
  const io::ColumnScaling& os = m.output_scaling;
  Eigen::MatrixXf ring = Eigen::MatrixXf::Zero(n_in, W);  // normalised, oldest first
  const bool seq = m.layout() == nn::InputLayout::kSequence;
  Eigen::MatrixXf window = seq ? Eigen::MatrixXf(n_in, W) : Eigen::MatrixXf(n_in * W, 1);
  std::vector<double> y(static_cast<size_t>(n_out));
  long k = 0;
  for (auto _ : state) {
    const float* s = x.data() + (k++ % kSamples) * n_in;
    // Slide the window and normalise the new sample (as Prepare does, in double).
    for (int c = 0; c + 1 < W; ++c) ring.col(c) = ring.col(c + 1);
    for (int j = 0; j < n_in; ++j) {
      ring(j, W - 1) = static_cast<float>((s[j] - is.offset(j)) / is.scale(j));
    }
    std::copy(ring.data(), ring.data() + ring.size(), window.data());
    const Eigen::MatrixXf p = m.PredictNormalized(window, 1);
    for (int j = 0; j < n_out; ++j)
      y[static_cast<size_t>(j)] = os.offset(j) + os.scale(j) * p(j, 0);
    benchmark::DoNotOptimize(y.data());
  }
}

template <typename Model>
void RunSteps(benchmark::State& state, Model& model, int n_in, int n_out) {
  const std::vector<float> x = Samples(n_in);
  std::vector<float> y(static_cast<size_t>(n_out));
  long k = 0;
  for (int i = 0; i < 2 * model.window(); ++i) model.Step(x.data() + i * n_in, y.data());
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.Step(x.data() + (k++ % kSamples) * n_in, y.data()));
    benchmark::ClobberMemory();
  }
}

void BM_Runtime(benchmark::State& state, const Spec& spec) {
  runtime::AnyModel model(runtime::ToModelData(Make(spec)));
  RunSteps(state, model, spec.inputs, spec.outputs);
}

void BM_RuntimeFixedBrnn(benchmark::State& state, const Spec& spec) {
  runtime::Brnn<runtime::Gru, 14, 7, 64> model(runtime::ToModelData(Make(spec)));
  RunSteps(state, model, spec.inputs, spec.outputs);
}

// The same with SetThreads(2): the forward chains on a helper thread (the second core).
void BM_RuntimeFixedBrnn2(benchmark::State& state, const Spec& spec) {
  runtime::Brnn<runtime::Gru, 14, 7, 64> model(runtime::ToModelData(Make(spec)));
  if (!model.SetThreads(2)) state.SkipWithError("SetThreads(2) refused");
  RunSteps(state, model, spec.inputs, spec.outputs);
}

// The exported C header behind a tiny wrapper, compiled into a shared object and loaded.
struct CModel {
  using Init = void (*)();
  using Step = int (*)(const float*, float*);
  void* handle = nullptr;
  Init init = nullptr;
  Step step = nullptr;
};

CModel CompileC(const Spec& spec, const std::string& flags) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / fmt::format("dynid_runtime_bench_{}", getpid());
  std::filesystem::create_directories(dir);
  runtime::ExportOptions o;
  o.format = runtime::ExportFormat::kC;
  o.name = spec.name;
  std::ofstream(dir / (spec.name + ".h"))
      << runtime::ExportText(runtime::ToModelData(Make(spec)), o);
  const std::string tag = flags.find("native") != std::string::npos ? "native" : "portable";
  const std::filesystem::path src = dir / fmt::format("{}_{}.c", spec.name, tag);
  const std::filesystem::path so = dir / fmt::format("{}_{}.so", spec.name, tag);
  std::ofstream(src) << fmt::format(
      "#include \"{0}.h\"\nstatic {0}_state st;\nvoid bench_init(void) {{ {0}_init(&st); }}\n"
      "int bench_step(const float* x, float* y) {{ return {0}_step(&st, x, y); }}\n",
      spec.name);
  const std::string cmd = fmt::format("cc -std=c99 {} -fPIC -shared '{}' -o '{}' -lm", flags,
                                      src.string(), so.string());
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
  CModel c;
  c.handle = dlopen(so.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (c.handle == nullptr) throw std::runtime_error(dlerror());
  c.init = reinterpret_cast<CModel::Init>(dlsym(c.handle, "bench_init"));
  c.step = reinterpret_cast<CModel::Step>(dlsym(c.handle, "bench_step"));
  std::filesystem::remove_all(dir);  // the loaded object stays mapped
  return c;
}

void BM_C(benchmark::State& state, const Spec& spec, const std::string& flags) {
  const CModel c = CompileC(spec, flags);
  c.init();
  const std::vector<float> x = Samples(spec.inputs);
  std::vector<float> y(static_cast<size_t>(spec.outputs));
  const int W = spec.past + spec.future + 1;
  for (int i = 0; i < 2 * W; ++i) c.step(x.data() + i * spec.inputs, y.data());
  long k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(c.step(x.data() + (k++ % kSamples) * spec.inputs, y.data()));
    benchmark::ClobberMemory();
  }
}

// The arithmetic bound of this machine: independent fused multiply-adds on Eigen's float
// packets (8 lanes with AVX2, 4 with SSE2), ten chains deep so latency is hidden. Counter
// `GMAC/s`: float multiply-adds per second.
void BM_PeakFma(benchmark::State& state) {
  using P = runtime::internal::Packet;
  constexpr int kLanes = runtime::internal::kPacket;
  P a[10];
  for (int i = 0; i < 10; ++i)
    a[i] = Eigen::internal::pset1<P>(1.0f + 1e-3f * static_cast<float>(i));
  const P m = Eigen::internal::pset1<P>(0.999999f), c = Eigen::internal::pset1<P>(1e-7f);
  constexpr int kInner = 1000;
  for (auto _ : state) {
    for (int k = 0; k < kInner; ++k) {
      for (int i = 0; i < 10; ++i) a[i] = Eigen::internal::pmadd(a[i], m, c);
    }
    benchmark::DoNotOptimize(a);
  }
  state.counters["GMAC/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kInner * 10 * kLanes * 1e-9,
                         benchmark::Counter::kIsRate);
}

}  // namespace

int main(int argc, char** argv) {
  // DYNID_RUNTIME_JSON_DIR=D: also write each model's JSON export to D/<model>.json (for
  // runtime_portable_bench.cpp, the header-only runtime built without -march).
  if (const char* dir = std::getenv("DYNID_RUNTIME_JSON_DIR")) {
    for (const Spec& s : Specs()) {
      std::ofstream(std::filesystem::path(dir) / (s.name + ".json"))
          << runtime::ToJson(runtime::ToModelData(Make(s)));
    }
  }
  benchmark::RegisterBenchmark("BM_PeakFma", BM_PeakFma);
  for (const Spec& s : Specs()) {
    benchmark::RegisterBenchmark(("BM_Engine/" + s.name).c_str(), BM_Engine, s);
    benchmark::RegisterBenchmark(("BM_Runtime/" + s.name).c_str(), BM_Runtime, s);
    if (s.name == "baxter_brnn") {
      benchmark::RegisterBenchmark(("BM_RuntimeFixed/" + s.name).c_str(), BM_RuntimeFixedBrnn, s);
      benchmark::RegisterBenchmark(("BM_RuntimeFixed2Threads/" + s.name).c_str(),
                                   BM_RuntimeFixedBrnn2, s);
    }
    benchmark::RegisterBenchmark(("BM_C/" + s.name).c_str(), BM_C, s, std::string("-O2"));
    benchmark::RegisterBenchmark(("BM_CNative/" + s.name).c_str(), BM_C, s,
                                 std::string("-O3 -march=native"));
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
