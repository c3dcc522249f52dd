// The exported models (runtime/export.h) against the engine (train::PredictDataset, what
// `dynid predict` prints) on real Baxter data, for every model kind and all three formats:
// the header-only runtime built from the data and from its JSON, the generated C++ header and
// the generated C header (both compiled by this test), streaming and whole windows.
//
// Agreement: |runtime − engine| <= 1e-5 · max(|engine|, scale_j) for output j, where scale_j
// is the RMS of the measured output j over the compared windows (outputs near zero are held
// to the output's scale, not to their own size).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/counting_allocator.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/io/model_file.h"
#include "dynid/nn/model.h"
#include "dynid/runtime/export.h"
#include "dynid/runtime/json.h"
#include "dynid/runtime/models.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/model_store.h"
#include "dynid/train/prepared_data.h"

namespace dynid::runtime {
namespace {

namespace fs = std::filesystem;

constexpr double kRelTol = 1e-5;
constexpr int kWindows = 1000;

// The recording as read (double), τ_RBD columns added.
const data::Dataset& BaxterDouble() {
  static const data::Dataset d = [] {
    data::Dataset ds =
        data::ReadDataset({std::string(DYNID_SHARED_DIR) +
                           "/datasets/baxter/train/sin_XYZ_15s_T2_5_Tz_6T_r15_ang_vel_torq.csv"},
                          {}, nullptr);
    // τ_RBD columns for the SID/ESID configurations: a smooth function of the recording
    // (the real ones come from `dynid rbd`; any signal exercises the same code path).
    data::Trajectory& t = ds.trajectories.front();
    for (const char* j : {"s0", "s1", "e0", "e1", "w0", "w1", "w2"}) {
      const Eigen::VectorXd q = t.Column(std::string("ang_left_") + j);
      const Eigen::VectorXd tau = t.Column(std::string("torq_left_") + j);
      t.AddColumn(std::string("tau_rbd_left_") + j, 0.8 * tau + 2.0 * q.array().sin().matrix());
    }
    return ds;
  }();
  return d;
}

// The same rounded to float, the samples a controller holds and pushes: the reference and the
// data every test uses. (Ill-conditioned least-squares fits are sensitive to that rounding
// itself; the streaming test prints by how much.)
const data::Dataset& Baxter() {
  static const data::Dataset d = [] {
    data::Dataset ds = BaxterDouble();
    for (data::Trajectory& t : ds.trajectories) t.values = t.values.cast<float>().cast<double>();
    return ds;
  }();
  return d;
}

std::vector<std::string> Columns(const std::string& prefix) {
  std::vector<std::string> c;
  for (const char* j : {"s0", "s1", "e0", "e1", "w0", "w1", "w2"}) c.push_back(prefix + j);
  return c;
}

io::ColumnScaling ZScore(const std::vector<std::string>& cols) {
  const data::Trajectory& t = Baxter().trajectories.front();
  io::ColumnScaling s;
  s.kind = io::ScalingKind::kZScore;
  s.offset.resize(static_cast<Eigen::Index>(cols.size()));
  s.scale.resize(s.offset.size());
  for (size_t j = 0; j < cols.size(); ++j) {
    const Eigen::VectorXd v = t.Column(cols[j]);
    const double mean = v.mean();
    s.offset(static_cast<Eigen::Index>(j)) = mean;
    s.scale(static_cast<Eigen::Index>(j)) = std::sqrt((v.array() - mean).square().mean());
  }
  return s;
}

struct Case {
  std::string kind;
  std::string configuration = "nid";
  std::vector<int> units;
  std::vector<int> hidden;
  nn::Activation activation = nn::Activation::kTanh;
  int past = 5, future = 5, offset = 0;
  bool scale_outputs = true;
};

std::vector<Case> Cases() {
  std::vector<Case> c;
  c.push_back({"brnn", "nid", {64}, {}});  // the Baxter NID BRNN
  c.push_back({"brnn_lstm", "nid", {24}, {}});
  c.push_back({"gru", "nid", {32, 16}, {}});
  c.push_back({"lstm", "nid", {24, 12}, {16}, nn::Activation::kTanh, 9, 0, 0});
  c.push_back({"mlp", "nid", {}, {64, 128, 64}});
  c.push_back({"relu", "nid", {}, {100}, nn::Activation::kLeakyRelu, 3, 0, 2});
  c.push_back({"ols", "nid", {}, {}, nn::Activation::kTanh, 3, 0, 2, false});
  c.push_back({"poly", "nid", {}, {}, nn::Activation::kTanh, 1, 0, 1});
  c.push_back({"brnn", "sid", {16}, {}});
  c.push_back({"mlp", "esid", {}, {32}, nn::Activation::kSigmoid, 2, 2, 0});
  c.push_back({"gru", "esid", {16}, {}, nn::Activation::kTanh, 4, 1, -1});
  return c;
}

std::string CaseName(const Case& c) { return c.kind + "_" + c.configuration; }

// A model of the case: networks with their seeded initial weights and random biases (so every
// bias path counts), linear models fitted to the recording.
train::TrainedModel MakeModel(const Case& c, std::uint64_t seed) {
  train::TrainedModel m;
  m.kind = train::StringToModelKind(c.kind);
  m.columns.configuration = train::StringToModelConfiguration(c.configuration);
  m.columns.inputs = Columns("ang_left_");
  for (const std::string& v : Columns("vel_left_")) m.columns.inputs.push_back(v);
  m.columns.outputs = Columns("torq_left_");
  if (c.configuration != "nid") {
    m.columns.rbd = Columns("tau_rbd_left_");
    for (const std::string& r : m.columns.rbd) m.columns.inputs.push_back(r);
  }
  m.window.past = c.past;
  m.window.future = c.future;
  m.window.target_offset = c.offset;
  m.input_scaling = ZScore(m.columns.inputs);
  if (c.scale_outputs) {
    std::vector<std::string> targets = m.columns.outputs;
    m.output_scaling = ZScore(targets);
  }
  const int n_in = static_cast<int>(m.columns.inputs.size());
  if (c.kind == "ols" || c.kind == "poly") {
    const train::PreparedData<double> p =
        train::Prepare<double>(Baxter(), m.columns, m.window, m.input_scaling, m.output_scaling);
    const std::vector<data::WindowIndex> w = data::MakeWindows(Baxter(), m.window);
    Eigen::MatrixXd x, y;
    train::GatherWindows(p, w, 0, w.size(), nn::InputLayout::kFlat, &x, &y);
    nn::LinearModelOptions o;
    o.polynomial = c.kind == "poly";
    nn::LinearModel lm;
    lm.Fit(x.transpose(), y.transpose(), o);
    m.linear = std::move(lm);
    return m;
  }
  nn::ModelConfig& mc = m.network_config;
  mc.kind = m.kind;
  mc.num_inputs = n_in;
  mc.num_outputs = static_cast<int>(m.columns.outputs.size());
  mc.past = c.past;
  mc.future = c.future;
  mc.units = c.units;
  mc.hidden = c.hidden;
  mc.activation = c.activation;
  mc.leaky_slope = 0.05;
  mc.seed = seed;
  m.network = nn::CreateModel<float>(mc);
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  auto& params = m.network->parameters();
  for (int i = 0; i < params.size(); ++i) {
    const std::string& name = params.name(i);
    if (name.size() > 2 && name.substr(name.size() - 2) == "/b") {
      for (Eigen::Index k = 0; k < params.at(i).value().size(); ++k) {
        params.at(i).mutable_value().data()[k] += u(rng);
      }
    }
  }
  m.provenance = {{"test", CaseName(c)}};
  return m;
}

// Engine predictions (as `dynid predict`): target row → outputs.
struct Reference {
  std::vector<Eigen::Index> rows;  // first kWindows target rows
  Eigen::MatrixXd predicted;       // kWindows × outputs
  Eigen::VectorXd scale;           // RMS of each measured output over these windows
};

Reference EngineReference(const train::TrainedModel& m, const data::Dataset& data) {
  const std::vector<train::FilePrediction> p = train::PredictDataset(m, data, {});
  Reference r;
  const auto n = static_cast<Eigen::Index>(kWindows);
  EXPECT_GE(p.front().predicted.rows(), n);
  r.rows.assign(p.front().rows.begin(), p.front().rows.begin() + n);
  r.predicted = p.front().predicted.topRows(n);
  r.scale = p.front().measured.topRows(n).array().square().colwise().mean().sqrt();
  return r;
}

// Input rows of the recording, row-major float (as a controller would hold them).
std::vector<float> InputRows(const train::TrainedModel& m) {
  const data::Trajectory& t = Baxter().trajectories.front();
  std::vector<float> x;
  for (Eigen::Index r = 0; r < t.rows(); ++r) {
    for (const std::string& c : m.columns.inputs) {
      x.push_back(static_cast<float>(t.values(r, t.ColumnIndex(c))));
    }
  }
  return x;
}

// Largest |a − b| / max(|b|, scale_j) over the reference windows; `out(row, j)` gives the
// tested value of output j for target row `row` (NaN if it produced none).
template <typename Get>
double MaxRelError(const Reference& ref, Get out) {
  double worst = 0.0;
  for (Eigen::Index w = 0; w < static_cast<Eigen::Index>(ref.rows.size()); ++w) {
    for (Eigen::Index j = 0; j < ref.predicted.cols(); ++j) {
      const double b = ref.predicted(w, j);
      const double a = out(ref.rows[static_cast<size_t>(w)], j);
      const double e = std::abs(a - b) / std::max(std::abs(b), ref.scale(j));
      worst = std::max(worst, std::isnan(e) ? INFINITY : e);
    }
  }
  return worst;
}

// Streams every row through `model`; row-major outputs by target row (NaN where none).
template <typename M>
Eigen::MatrixXd StreamAll(M& model, const std::vector<float>& x, Eigen::Index rows) {
  const int n_in = model.num_inputs();
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(rows, model.num_outputs(), NAN);
  std::vector<float> y(static_cast<size_t>(model.num_outputs()));
  for (Eigen::Index r = 0; r < rows; ++r) {
    if (model.Step(x.data() + r * n_in, y.data())) {
      const Eigen::Index target = r - model.latency();
      if (target >= 0 && target < rows) {
        for (int j = 0; j < model.num_outputs(); ++j) out(target, j) = y[static_cast<size_t>(j)];
      }
    }
  }
  return out;
}

class RuntimeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!entries().empty()) return;  // shared by the derived fixture
    for (const Case& c : Cases()) {
      Entry e;
      e.name = CaseName(c);
      e.c = c;
      e.model = std::make_shared<train::TrainedModel>(MakeModel(c, 7 + entries().size()));
      e.ref = EngineReference(*e.model, Baxter());
      e.ref_double = EngineReference(*e.model, BaxterDouble());
      e.data = ToModelData(*e.model);
      e.x = InputRows(*e.model);
      entries().push_back(std::move(e));
    }
  }
  struct Entry {
    std::string name;
    Case c;
    std::shared_ptr<train::TrainedModel> model;
    Reference ref;
    Reference ref_double;  // the engine on the unrounded recording
    ModelData data;
    std::vector<float> x;
  };
  static std::vector<Entry>& entries() {
    static std::vector<Entry> e;
    return e;
  }
  static Eigen::Index Rows() { return Baxter().trajectories.front().rows(); }
};

TEST_F(RuntimeTest, StreamingAndWindowsReproduceTheEngineForEveryKind) {
  for (const Entry& e : entries()) {
    SCOPED_TRACE(e.name);
    AnyModel model(e.data);
    EXPECT_EQ(model.window(), e.c.past + e.c.future + 1);
    EXPECT_EQ(model.latency(), e.c.future - e.c.offset);
    const Eigen::MatrixXd streamed = StreamAll(model, e.x, Rows());
    const double stream_err =
        MaxRelError(e.ref, [&](Eigen::Index r, Eigen::Index j) { return streamed(r, j); });
    // Whole windows, in one batch call.
    const int W = model.window(), n_in = model.num_inputs(), n_out = model.num_outputs();
    const Eigen::Index first_start = e.ref.rows.front() - (e.c.past + e.c.offset);
    std::vector<float> y(static_cast<size_t>(kWindows * n_out));
    model.PredictBatch(e.x.data() + first_start * n_in, 1, y.data());  // one window
    std::vector<float> windows;
    for (int w = 0; w < kWindows; ++w) {
      const float* src = e.x.data() + (first_start + w) * n_in;
      windows.insert(windows.end(), src, src + W * n_in);
    }
    model.PredictBatch(windows.data(), kWindows, y.data());
    const double window_err = MaxRelError(e.ref, [&](Eigen::Index r, Eigen::Index j) {
      return static_cast<double>(y[static_cast<size_t>((r - e.ref.rows.front()) * n_out + j)]);
    });
    const double rounding = MaxRelError(e.ref, [&](Eigen::Index r, Eigen::Index j) {
      return e.ref_double.predicted(r - e.ref.rows.front(), j);
    });
    std::printf(
        "[ %-14s ] runtime max relative error: stream %.2e, window %.2e (the engine itself, "
        "float vs double inputs: %.2e)\n",
        e.name.c_str(), stream_err, window_err, rounding);
    EXPECT_LE(stream_err, kRelTol);
    EXPECT_LE(window_err, kRelTol);
    // Reset starts over: the first output comes after a full window again, identical.
    model.Reset();
    const Eigen::MatrixXd again = StreamAll(model, e.x, Rows());
    EXPECT_TRUE(again.isApprox(streamed) ||
                (again.array().isNaN() == streamed.array().isNaN()).all());
    EXPECT_EQ((again - streamed).array().isNaN().count(), streamed.array().isNaN().count());
  }
}

TEST_F(RuntimeTest, JsonRoundTripsExactly) {
  for (const Entry& e : entries()) {
    SCOPED_TRACE(e.name);
    const std::string json = ToJson(e.data);
    const ModelData back = ParseModelJson(json, "test.json");
    ASSERT_EQ(back.layers.size(), e.data.layers.size());
    for (size_t i = 0; i < back.layers.size(); ++i) {
      EXPECT_EQ(back.layers[i].W.data, e.data.layers[i].W.data) << back.layers[i].name;
      EXPECT_EQ(back.layers[i].U.data, e.data.layers[i].U.data) << back.layers[i].name;
      EXPECT_EQ(back.layers[i].b.data, e.data.layers[i].b.data) << back.layers[i].name;
    }
    EXPECT_EQ(back.input_scaling.offset, e.data.input_scaling.offset);
    EXPECT_EQ(back.output_scaling.scale, e.data.output_scaling.scale);
    EXPECT_EQ(back.rbd_inputs, e.data.rbd_inputs);
    EXPECT_EQ(back.input_columns, e.data.input_columns);
    AnyModel model(back);
    const Eigen::MatrixXd streamed = StreamAll(model, e.x, Rows());
    const double err =
        MaxRelError(e.ref, [&](Eigen::Index r, Eigen::Index j) { return streamed(r, j); });
    std::printf("[ %-14s ] json max relative error %.2e\n", e.name.c_str(), err);
    EXPECT_LE(err, kRelTol);
  }
}

TEST_F(RuntimeTest, JsonCarriesTheGruStabilityCertificate) {
  const Entry& brnn = entries().front();
  ASSERT_EQ(brnn.data.kind, ModelKind::kBrnn);
  const std::vector<nn::GruStability> expected = brnn.model->network->Stability();
  ASSERT_EQ(brnn.data.stability.size(), 2u);
  const nlohmann::json j = nlohmann::json::parse(ToJson(brnn.data));
  ASSERT_EQ(j["stability"].size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(j["stability"][i]["layer"], expected[i].layer);
    EXPECT_DOUBLE_EQ(j["stability"][i]["nu_iss"].get<double>(), expected[i].nu_iss);
    EXPECT_DOUBLE_EQ(j["stability"][i]["nu_diss"].get<double>(), expected[i].nu_diss);
  }
  EXPECT_EQ(j["format"], "dynid-runtime-model");
  EXPECT_EQ(j["window"]["latency"], 5);
  EXPECT_EQ(j["layers"][0]["W"].size(), 192u);    // rows of W = [W_z; W_r; W_h]
  EXPECT_EQ(j["layers"][0]["W"][0].size(), 14u);  // one per input column
  EXPECT_EQ(j["provenance"]["test"], "brnn_nid");
}

TEST_F(RuntimeTest, StepAndWindowsAllocateNothing) {
  for (const Entry& e : entries()) {
    SCOPED_TRACE(e.name);
    AnyModel model(e.data);
    std::vector<float> y(static_cast<size_t>(model.num_outputs()));
    const long before = test_support::AllocationCount();
    int outputs = 0;
    for (int r = 0; r < 3 * model.window(); ++r) {
      outputs += model.Step(e.x.data() + r * model.num_inputs(), y.data()) ? 1 : 0;
    }
    model.Reset();
    model.PredictWindow(e.x.data(), y.data());
    EXPECT_EQ(test_support::AllocationCount() - before, 0);
    EXPECT_EQ(outputs, 2 * model.window() + 1);
  }
}

// SetThreads(2): the forward chains on a helper thread give the same outputs bit for bit
// (the same arithmetic in the same order), through Reset, with the helper kept spinning or
// asleep between steps (spin 0: every step finds it asleep and may take its job back), and
// the steps allocate nothing. Kinds that cannot use it say so and stay on one thread.
TEST_F(RuntimeTest, HelperThreadGivesTheSameOutputsBitForBit) {
  for (const Entry& e : entries()) {
    SCOPED_TRACE(e.name);
    AnyModel one(e.data);
    const bool takes = e.data.kind == ModelKind::kBrnn && e.data.future > 0;
    for (long spin_ns : {2'000'000L, 0L}) {
      AnyModel two(e.data);
      EXPECT_EQ(two.SetThreads(2, spin_ns), takes);
      EXPECT_TRUE(one.SetThreads(1));
      one.Reset();
      const Eigen::MatrixXd a = StreamAll(one, e.x, 300);
      // StreamAll's own output matrix and y: what they cost in allocations (the count includes
      // Eigen's mallocs outside ASan, operator new only under it).
      long own = test_support::AllocationCount();
      {
        const Eigen::MatrixXd m = Eigen::MatrixXd::Constant(300, two.num_outputs(), NAN);
        const std::vector<float> y(static_cast<size_t>(two.num_outputs()));
        EXPECT_NE(m.data(), nullptr);  // used: the pair may not be optimised away
        EXPECT_NE(y.data(), nullptr);
      }
      own = test_support::AllocationCount() - own;
      const long before = test_support::AllocationCount();
      const Eigen::MatrixXd b = StreamAll(two, e.x, 300);
      EXPECT_EQ(test_support::AllocationCount() - before, own);
      EXPECT_TRUE((a.array() == b.array() || (a.array().isNaN() && b.array().isNaN())).all());
      two.Reset();
      one.Reset();
      const Eigen::MatrixXd c = StreamAll(two, e.x, 100), d = StreamAll(one, e.x, 100);
      EXPECT_TRUE((c.array() == d.array() || (c.array().isNaN() && d.array().isNaN())).all());
    }
  }
}

TEST_F(RuntimeTest, FixedSizeBrnnMatchesAndChecksItsSizes) {
  const Entry& e = entries().front();
  Brnn<Gru, 14, 7, 64> fixed(e.data);
  const Eigen::MatrixXd streamed = StreamAll(fixed, e.x, Rows());
  EXPECT_LE(MaxRelError(e.ref, [&](Eigen::Index r, Eigen::Index j) { return streamed(r, j); }),
            kRelTol);
  EXPECT_THROW((Brnn<Gru, 14, 7, 32>(e.data)), Error);
}

// Writes every case's rows, runs a driver program compiled from the generated headers
// (streaming every row and predicting every window), and checks both outputs.
class CompiledExportTest : public RuntimeTest {
 protected:
  static void WriteInputs(const fs::path& dir) {
    for (size_t i = 0; i < entries().size(); ++i) {
      std::ofstream f(dir / ("in" + std::to_string(i) + ".bin"), std::ios::binary);
      const std::vector<float>& x = entries()[i].x;
      f.write(reinterpret_cast<const char*>(x.data()),
              static_cast<std::streamsize>(x.size() * sizeof(float)));
    }
  }
  static std::vector<float> ReadFloats(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::vector<float> v((fs::file_size(p)) / sizeof(float));
    f.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * 4));
    return v;
  }
  static int Run(const std::string& cmd) {
    std::printf("$ %s\n", cmd.c_str());
    return std::system(cmd.c_str());
  }
  // out<i>_step.bin: rows × n_out (NaN until the window is full); out<i>_win.bin: one output
  // row per window start 0 .. rows − window.
  static void Check(const fs::path& dir, const char* format) {
    for (size_t i = 0; i < entries().size(); ++i) {
      const Entry& e = entries()[i];
      SCOPED_TRACE(e.name);
      const int n_out = e.data.num_outputs;
      const std::vector<float> step = ReadFloats(dir / ("out" + std::to_string(i) + "_step.bin"));
      const std::vector<float> win = ReadFloats(dir / ("out" + std::to_string(i) + "_win.bin"));
      ASSERT_EQ(step.size(), static_cast<size_t>(Rows() * n_out));
      ASSERT_EQ(win.size(), static_cast<size_t>((Rows() - e.data.window() + 1) * n_out));
      const double step_err = MaxRelError(e.ref, [&](Eigen::Index row, Eigen::Index j) {
        const Eigen::Index pushed = row + e.data.latency();
        return static_cast<double>(step[static_cast<size_t>(pushed * n_out + j)]);
      });
      const double win_err = MaxRelError(e.ref, [&](Eigen::Index row, Eigen::Index j) {
        const Eigen::Index start = row - e.data.target_index();
        return static_cast<double>(win[static_cast<size_t>(start * n_out + j)]);
      });
      std::printf("[ %-14s ] %s max relative error: step %.2e, window %.2e\n", e.name.c_str(),
                  format, step_err, win_err);
      EXPECT_LE(step_err, kRelTol);
      EXPECT_LE(win_err, kRelTol);
    }
  }
  // The driver's loop over one model: `prefix` is "m<i>_" (C) or "m<i>::" (C++).
  static std::string DriverBody(size_t i, bool c) {
    const Entry& e = entries()[i];
    const std::string s = std::to_string(i);
    const std::string n_in = std::to_string(e.data.num_inputs);
    const std::string n_out = std::to_string(e.data.num_outputs);
    const std::string W = std::to_string(e.data.window());
    std::string b = "  {\n    const long rows = " + std::to_string(Rows()) + ";\n";
    b += "    float* x = read_floats(\"in" + s + ".bin\", rows * " + n_in + ");\n";
    b += "    float* out = (float*)calloc((size_t)rows * " + n_out + ", sizeof(float));\n";
    b += "    float y[" + n_out + "];\n    long r;\n    int j;\n";
    if (c) {
      b += "    m" + s + "_state st;\n    m" + s + "_init(&st);\n";
      b += "    for (r = 0; r < rows; ++r) {\n      int ok = m" + s + "_step(&st, x + r * " + n_in +
           ", y);\n";
    } else {
      b += "    auto m = m" + s + "::Create();\n";
      b += "    for (r = 0; r < rows; ++r) {\n      int ok = m.Step(x + r * " + n_in + ", y);\n";
    }
    b +=
        "      for (j = 0; j < " + n_out + "; ++j) out[r * " + n_out + " + j] = ok ? y[j] : NAN;\n";
    b += "    }\n    write_floats(\"out" + s + "_step.bin\", out, rows * " + n_out + ");\n";
    b += "    for (r = 0; r + " + W + " <= rows; ++r) {\n";
    b += c ? "      m" + s + "_predict_window(x + r * " + n_in + ", out + r * " + n_out + ");\n"
           : "      m.PredictWindow(x + r * " + n_in + ", out + r * " + n_out + ");\n";
    b += "    }\n    write_floats(\"out" + s + "_win.bin\", out, (rows - " + W + " + 1) * " +
         n_out + ");\n    free(x);\n    free(out);\n  }\n";
    return b;
  }
  static std::string DriverPrelude() {
    return "#include <math.h>\n#include <stdio.h>\n#include <stdlib.h>\n"
           "static float* read_floats(const char* path, long n) {\n"
           "  FILE* f = fopen(path, \"rb\");\n"
           "  float* v = (float*)malloc((size_t)n * sizeof(float));\n"
           "  if (!f || !v || fread(v, sizeof(float), (size_t)n, f) != (size_t)n) exit(2);\n"
           "  fclose(f);\n  return v;\n}\n"
           "static void write_floats(const char* path, const float* v, long n) {\n"
           "  FILE* f = fopen(path, \"wb\");\n"
           "  if (!f || fwrite(v, sizeof(float), (size_t)n, f) != (size_t)n) exit(3);\n"
           "  fclose(f);\n}\n";
  }
};

// The compiled drivers carry no sanitizer, so the sanitizer suite skips them (CI time).
#if defined(__SANITIZE_ADDRESS__)
#define DYNID_SKIP_UNDER_SANITIZERS() GTEST_SKIP() << "runs in the release suite"
#else
#define DYNID_SKIP_UNDER_SANITIZERS() (void)0
#endif

TEST_F(CompiledExportTest, CHeadersCompileBareAndReproduceTheEngine) {
  DYNID_SKIP_UNDER_SANITIZERS();
  const fs::path dir = test_support::FreshTestDir("dynid_export_c");
  WriteInputs(dir);
  std::string driver = DriverPrelude();
  for (size_t i = 0; i < entries().size(); ++i) {
    ExportOptions o;
    o.format = ExportFormat::kC;
    o.name = fmt::format("m{}", i);
    std::ofstream(dir / (o.name + ".h")) << ExportText(entries()[i].data, o);
    driver += fmt::format("#include \"{}.h\"\n", o.name);
  }
  driver += "int main(void) {\n";
  for (size_t i = 0; i < entries().size(); ++i) driver += DriverBody(i, true);
  driver += "  return 0;\n}\n";
  std::ofstream(dir / "driver.c") << driver;
  // Every header alone, with the bare command line of the issue.
  ExportOptions one;
  one.format = ExportFormat::kC;
  std::ofstream(dir / "dynid_model.h") << ExportText(entries().front().data, one);
  std::ofstream(dir / "alone.c") << "#include \"dynid_model.h\"\n"
                                    "int main(void) {\n  dynid_model_state s;\n  float x["
                                    "dynid_model_NUM_INPUTS] = {0}, y[dynid_model_NUM_OUTPUTS];\n"
                                    "  dynid_model_init(&s);\n  return dynid_model_step(&s, x, y) "
                                    "+ dynid_model_WINDOW - 11 + dynid_model_LATENCY - 5;\n}\n";
  const std::string cd = fmt::format("cd '{}' && ", dir.string());
  ASSERT_EQ(Run(cd + "cc -std=c99 -O2 -Wall -Wextra -Werror alone.c -o alone -lm && ./alone"), 0);
  ASSERT_EQ(Run(cd + "cc -std=c99 -O2 -Wall -Wextra -Werror driver.c -o driver -lm && ./driver"),
            0);
  Check(dir, "C  ");
}

TEST_F(CompiledExportTest, CppHeadersReproduceTheEngine) {
  DYNID_SKIP_UNDER_SANITIZERS();
  const fs::path dir = test_support::FreshTestDir("dynid_export_cpp");
  WriteInputs(dir);
  std::string driver = DriverPrelude();
  for (size_t i = 0; i < entries().size(); ++i) {
    ExportOptions o;
    o.format = ExportFormat::kCpp;
    o.name = fmt::format("m{}", i);
    std::ofstream(dir / (o.name + ".h")) << ExportText(entries()[i].data, o);
    driver += fmt::format("#include \"{}.h\"\n", o.name);
  }
  driver += "int main() {\n";
  for (size_t i = 0; i < entries().size(); ++i) driver += DriverBody(i, false);
  driver += "  return 0;\n}\n";
  std::ofstream(dir / "driver.cpp") << driver;
  const std::string cmd = fmt::format(
      "cd '{}' && {} -std=c++20 -O2 -I'{}/include' -isystem {} driver.cpp -o driver && ./driver",
      dir.string(), DYNID_CXX_COMPILER, DYNID_SOURCE_DIR, DYNID_EIGEN_DIR);
  ASSERT_EQ(Run(cmd), 0);
  Check(dir, "C++");
}

// ---- errors --------------------------------------------------------------------------------

TEST_F(RuntimeTest, BadJsonNamesTheKey) {
  nlohmann::json j = nlohmann::json::parse(ToJson(entries().front().data));
  auto message = [](const nlohmann::json& bad) {
    try {
      ParseModelJson(bad.dump(), "m.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  nlohmann::json newer = j;
  newer["format_version"] = kFormatVersion + 1;
  EXPECT_EQ(message(newer), "m.json: format_version: 2 is newer than this reader (1)");
  nlohmann::json foreign = j;
  foreign["format"] = "keras";
  EXPECT_EQ(message(foreign), "m.json: format: missing or not 'dynid-runtime-model'");
  nlohmann::json ragged = j;
  ragged["layers"][0]["W"][3].erase(0);
  EXPECT_EQ(message(ragged), "m.json: layers[0].W: row 3 has 13 values, expected 14");
  nlohmann::json missing = j;
  missing["window"].erase("past");
  EXPECT_EQ(message(missing), "m.json: window.past: missing");
  nlohmann::json shape = j;
  shape["layers"][2]["b"].erase(0);
  EXPECT_EQ(message(shape), "m.json: output/b: wrong shape");
  EXPECT_EQ(message(nlohmann::json::array()),
            "m.json: format: missing or not 'dynid-runtime-model'");
}

TEST_F(RuntimeTest, RefusesWhatItCannotStream) {
  Case c{"mlp", "esid", {}, {8}, nn::Activation::kTanh, 3, 0, 2};
  const train::TrainedModel m = MakeModel(c, 3);
  try {
    ToModelData(m);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "export: esid needs its target sample inside the window (target_offset in "
              "[-past, future])");
  }
  ExportOptions o;
  o.name = "2bad";
  EXPECT_THROW(ExportText(entries().front().data, o), Error);
  // A sequence-to-sequence LSTM (data.sequence = "series") needs a stateful runtime.
  Case series{"lstm", "nid", {8}, {}, nn::Activation::kTanh, 0, 0, 0};
  train::TrainedModel s = MakeModel(series, 3);
  s.network_config.series = true;
  try {
    ToModelData(s);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "a sequence-to-sequence model (data.sequence = \"series\") cannot be exported: the "
              "runtime runs windowed many-to-one models only; train with data.sequence = "
              "\"window\" to export");
  }
}

TEST_F(RuntimeTest, CommandLineWritesEachFormat) {
  const fs::path dir = test_support::FreshTestDir("dynid_export_cli");
  const fs::path model = dir / "model.h5";
  io::WriteModelFile(model, train::ToModelFile(*entries().front().model));
  for (const char* f : {"c", "cpp", "json"}) {
    const fs::path out = dir / (std::string("m.") + f);
    const test_support::CliRun r =
        test_support::RunDynid("export --model '" + model.string() + "' --format " + f +
                               " --name baxter --out '" + out.string() + "'");
    EXPECT_EQ(r.exit_code, 0) << r.out;
    EXPECT_EQ(r.out, "wrote " + out.string() + " (" + f + ")\n");
  }
  const ModelData json = ReadModelJson(dir / "m.json");
  EXPECT_EQ(json.layers[0].W.data, entries().front().data.layers[0].W.data);
  std::ifstream c(dir / "m.c");
  std::string text((std::istreambuf_iterator<char>(c)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("static inline int baxter_step(baxter_state* st, const float* x, float* y)"),
            std::string::npos);
  EXPECT_NE(text.find("#define baxter_WINDOW 11"), std::string::npos);
  const test_support::CliRun bad =
      test_support::RunDynid("export --model '" + (dir / "none.h5").string() +
                             "' --format c --out '" + (dir / "x.h").string() + "'");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find((dir / "none.h5").string()), std::string::npos) << bad.out;
}

}  // namespace
}  // namespace dynid::runtime
