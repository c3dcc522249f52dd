// A 1 kHz simulated control loop running exported C models, as a controller embeds them: a
// three-joint plant I q̈ + b q̇ + g sin q = τ tracks a desired trajectory with PD feedback plus
// the feedforward torque of an OLS inverse-dynamics model (window past 5, future 5) fitted to
// the plant's data and exported as C. The model needs the desired trajectory 5 samples ahead:
// at tick k the loop pushes desired(k + NAME_LATENCY) and gets the torque for tick k (see
// docs/export.md). Each tick also steps the Baxter-sized BRNN (64 units, window 11) on real
// recordings, to time it inside the loop. 10,000 ticks; worst, 99.9th percentile and mean
// step times are reported.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "common/temp_dir.h"
#include "dynid/data/reader.h"
#include "dynid/nn/linear_model.h"
#include "dynid/nn/model.h"
#include "dynid/runtime/export.h"
#include "dynid/train/model_store.h"
#include "dynid/train/prepared_data.h"

namespace dynid::runtime {
namespace {

namespace fs = std::filesystem;

constexpr int kJoints = 3;
constexpr double kI[kJoints] = {0.5, 0.3, 0.1};
constexpr double kB[kJoints] = {2.0, 1.0, 0.5};
constexpr double kG[kJoints] = {10.0, 5.0, 1.0};
constexpr double kDt = 1e-3;

// Exact inverse dynamics on a multisine, sampled at 1 kHz: the fitting data.
data::Dataset PlantData() {
  data::Trajectory t;
  t.name = "plant";
  const int rows = 6000;
  t.values.resize(rows, 4 * kJoints);
  for (int j = 0; j < kJoints; ++j) {
    t.columns.push_back("sin_q" + std::to_string(j));
    t.columns.push_back("qd" + std::to_string(j));
    t.columns.push_back("qdd" + std::to_string(j));
    t.columns.push_back("tau" + std::to_string(j));
  }
  for (int r = 0; r < rows; ++r) {
    const double s = r * kDt;
    for (int j = 0; j < kJoints; ++j) {
      double q = 0, qd = 0, qdd = 0;
      for (int k = 1; k <= 3; ++k) {
        const double w = 1.1 * k + 0.4 * j, a = 0.6 / k;
        q += a * std::sin(w * s + k);
        qd += a * w * std::cos(w * s + k);
        qdd -= a * w * w * std::sin(w * s + k);
      }
      t.values(r, 4 * j) = std::sin(q);
      t.values(r, 4 * j + 1) = qd;
      t.values(r, 4 * j + 2) = qdd;
      t.values(r, 4 * j + 3) = kI[j] * qdd + kB[j] * qd + kG[j] * std::sin(q);
    }
  }
  data::Dataset d;
  d.trajectories.push_back(std::move(t));
  return d;
}

train::TrainedModel FitPlantModel() {
  const data::Dataset d = PlantData();
  train::TrainedModel m;
  m.kind = train::ModelKind::kOls;
  for (int j = 0; j < kJoints; ++j) {
    for (const char* c : {"sin_q", "qd", "qdd"}) m.columns.inputs.push_back(c + std::to_string(j));
    m.columns.outputs.push_back("tau" + std::to_string(j));
  }
  m.window.past = 5;
  m.window.future = 5;
  m.input_scaling.kind = io::ScalingKind::kZScore;
  const data::Trajectory& t = d.trajectories.front();
  const auto n_in = static_cast<Eigen::Index>(m.columns.inputs.size());
  m.input_scaling.offset.resize(n_in);
  m.input_scaling.scale.resize(n_in);
  for (Eigen::Index j = 0; j < n_in; ++j) {
    const Eigen::VectorXd v = t.Column(m.columns.inputs[static_cast<size_t>(j)]);
    m.input_scaling.offset(j) = v.mean();
    m.input_scaling.scale(j) = std::sqrt((v.array() - v.mean()).square().mean());
  }
  const train::PreparedData<double> p =
      train::Prepare<double>(d, m.columns, m.window, m.input_scaling, m.output_scaling);
  const std::vector<data::WindowIndex> w = data::MakeWindows(d, m.window);
  Eigen::MatrixXd x, y;
  train::GatherWindows(p, w, 0, w.size(), nn::InputLayout::kFlat, &x, &y);
  nn::LinearModel lm;
  lm.Fit(x.transpose(), y.transpose(), {});
  m.linear = std::move(lm);
  return m;
}

train::TrainedModel BaxterBrnn() {
  train::TrainedModel m;
  m.kind = train::ModelKind::kBrnn;
  for (const char* p : {"ang_left_", "vel_left_"}) {
    for (const char* j : {"s0", "s1", "e0", "e1", "w0", "w1", "w2"}) {
      m.columns.inputs.push_back(std::string(p) + j);
    }
  }
  for (const char* j : {"s0", "s1", "e0", "e1", "w0", "w1", "w2"}) {
    m.columns.outputs.push_back(std::string("torq_left_") + j);
  }
  m.window.past = 5;
  m.window.future = 5;
  nn::ModelConfig& c = m.network_config;
  c.kind = nn::ModelKind::kBrnn;
  c.num_inputs = 14;
  c.num_outputs = 7;
  c.units = {64};
  m.network = nn::CreateModel<float>(c);
  return m;
}

std::string Driver(int rows) {
  std::string d = R"C(#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "plant_model.h"
#include "baxter_brnn.h"

static const double I[3] = {0.5, 0.3, 0.1}, B[3] = {2.0, 1.0, 0.5}, G[3] = {10.0, 5.0, 1.0};
static const double KP[3] = {40.0, 25.0, 8.0}, KD[3] = {4.0, 2.5, 0.8};

static void desired(double s, int j, double* q, double* qd, double* qdd) {
  int k;
  *q = *qd = *qdd = 0.0;
  for (k = 1; k <= 2; ++k) {
    const double w = 1.3 * k + 0.3 * j, a = 0.5 / k;
    *q += a * sin(w * s + 0.5 * k);
    *qd += a * w * cos(w * s + 0.5 * k);
    *qdd -= a * w * w * sin(w * s + 0.5 * k);
  }
}

static void model_input(double s, float* x) {
  int j;
  for (j = 0; j < 3; ++j) {
    double q, qd, qdd;
    desired(s, j, &q, &qd, &qdd);
    x[3 * j] = (float)sin(q);
    x[3 * j + 1] = (float)qd;
    x[3 * j + 2] = (float)qdd;
  }
}

static int cmp(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}

/* Worst, 99.9th percentile, median and mean of n step times (sorts them). */
static void stats(double* t, int n, double* worst, double* p999, double* p50, double* mean) {
  int i;
  double s = 0.0;
  for (i = 0; i < n; ++i) s += t[i];
  qsort(t, (size_t)n, sizeof(double), cmp);
  *worst = t[n - 1];
  *p999 = t[(int)(0.999 * (n - 1))];
  *p50 = t[n / 2];
  *mean = s / n;
}

static double times[10000], times_brnn[10000];

static double now_us(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec * 1e6 + t.tv_nsec * 1e-3;
}

/* Runs 10,000 ticks; feedforward on or off. Prints RMS tracking error, step times. */
static void run(int feedforward, const float* baxter, int baxter_rows) {
  plant_model_state st;
  baxter_brnn_state bs;
  double q[3], qd[3], e2 = 0.0, worst, p999, p50, mean, worst_b, p999_b, p50_b, mean_b;
  float x[plant_model_NUM_INPUTS], tau_ff[3], yb[baxter_brnn_NUM_OUTPUTS];
  int j, k, sub, outputs = 0;
  const double dt = 1e-3;
  plant_model_init(&st);
  baxter_brnn_init(&bs);
  for (j = 0; j < 3; ++j) {
    double qdd;
    desired(0.0, j, &q[j], &qd[j], &qdd);
  }
  /* Look-ahead: the window of tick 0 spans desired(-5 dt) .. desired(+5 dt). */
  for (k = -plant_model_WINDOW + plant_model_LATENCY + 1; k < plant_model_LATENCY; ++k) {
    model_input(k * dt, x);
    plant_model_step(&st, x, tau_ff);
  }
  for (k = 0; k < 10000; ++k) {
    double t0, t1;
    int ok;
    model_input((k + plant_model_LATENCY) * dt, x);
    t0 = now_us();
    ok = plant_model_step(&st, x, tau_ff);
    t1 = now_us();
    times[k] = t1 - t0;
    if (!ok) exit(4);
    t0 = now_us();
    outputs += baxter_brnn_step(&bs, baxter + (k % baxter_rows) * baxter_brnn_NUM_INPUTS, yb);
    t1 = now_us();
    times_brnn[k] = t1 - t0;
    for (j = 0; j < 3; ++j) {
      double qr, qdr, qddr, tau;
      desired(k * dt, j, &qr, &qdr, &qddr);
      e2 += (qr - q[j]) * (qr - q[j]);
      tau = KP[j] * (qr - q[j]) + KD[j] * (qdr - qd[j]) + (feedforward ? tau_ff[j] : 0.0);
      for (sub = 0; sub < 10; ++sub) { /* the plant, 0.1 ms semi-implicit Euler steps */
        const double qdd = (tau - B[j] * qd[j] - G[j] * sin(q[j])) / I[j];
        qd[j] += 1e-4 * qdd;
        q[j] += 1e-4 * qd[j];
      }
    }
  }
  stats(times, 10000, &worst, &p999, &p50, &mean);
  stats(times_brnn, 10000, &worst_b, &p999_b, &p50_b, &mean_b);
  printf("%s rms_error %.6e worst_us %.3f p999_us %.3f p50_us %.4f mean_us %.4f "
         "brnn_worst_us %.3f brnn_p999_us %.3f brnn_p50_us %.4f brnn_mean_us %.4f "
         "brnn_outputs %d\n",
         feedforward ? "ff" : "pd", sqrt(e2 / 30000.0), worst, p999, p50, mean, worst_b, p999_b,
         p50_b, mean_b, outputs);
}

int main(void) {
  const int rows = ROWS;
  float* baxter = (float*)malloc(sizeof(float) * rows * baxter_brnn_NUM_INPUTS);
  FILE* f = fopen("baxter.bin", "rb");
  if (!f || !baxter ||
      fread(baxter, sizeof(float), (size_t)rows * baxter_brnn_NUM_INPUTS, f) !=
          (size_t)rows * baxter_brnn_NUM_INPUTS)
    return 2;
  fclose(f);
  run(0, baxter, rows);
  run(1, baxter, rows);
  free(baxter);
  return 0;
}
)C";
  const std::string key = "ROWS;";
  d.replace(d.find(key), key.size(), std::to_string(rows) + ";");
  return d;
}

struct LoopResult {
  double rms = 0, worst_us = 0, p999_us = 0, p50_us = 0, mean_us = 0;
  double brnn_worst_us = 0, brnn_p999_us = 0, brnn_p50_us = 0, brnn_mean_us = 0;
  int brnn_outputs = 0;
};

TEST(ControlLoopTest, ExportedCModelRunsA1kHzLoopForTenThousandTicks) {
  const fs::path dir = test_support::FreshTestDir("dynid_control_loop");
  ExportOptions o;
  o.format = ExportFormat::kC;
  o.name = "plant_model";
  std::ofstream(dir / "plant_model.h") << ExportText(ToModelData(FitPlantModel()), o);
  o.name = "baxter_brnn";
  const train::TrainedModel brnn = BaxterBrnn();
  std::ofstream(dir / "baxter_brnn.h") << ExportText(ToModelData(brnn), o);
  const data::Dataset baxter = data::ReadDataset(
      {std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train/Random_ang_vel_torq.csv"}, {},
      nullptr);
  const data::Trajectory& t = baxter.trajectories.front();
  {
    std::ofstream f(dir / "baxter.bin", std::ios::binary);
    for (Eigen::Index r = 0; r < t.rows(); ++r) {
      for (const std::string& c : brnn.columns.inputs) {
        const auto v = static_cast<float>(t.values(r, t.ColumnIndex(c)));
        f.write(reinterpret_cast<const char*>(&v), sizeof v);
      }
    }
  }
  std::ofstream(dir / "loop.c") << Driver(static_cast<int>(t.rows()));
  const std::string cmd = "cd '" + dir.string() +
                          "' && cc -std=c99 -O2 -Wall -Wextra -Werror loop.c -o loop -lm && "
                          "./loop > loop.txt";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(dir / "loop.txt");
  LoopResult pd, ff;
  for (LoopResult* r : {&pd, &ff}) {
    std::string tag, k[11];
    in >> tag >> k[0] >> r->rms >> k[1] >> r->worst_us >> k[2] >> r->p999_us >> k[3] >> r->p50_us >>
        k[4] >> r->mean_us >> k[5] >> r->brnn_worst_us >> k[6] >> r->brnn_p999_us >> k[7] >>
        r->brnn_p50_us >> k[8] >> r->brnn_mean_us >> k[9] >> r->brnn_outputs;
    ASSERT_TRUE(in) << "unreadable loop output";
  }
  std::printf(
      "1 kHz loop, 10,000 ticks: RMS tracking error PD %.3e rad, PD + OLS feedforward %.3e rad\n"
      "  OLS (past 5, future 5) step: worst %.3f us, 99.9%% %.3f us, median %.3f us, mean %.3f us\n"
      "  BRNN 64 units, window 11 step: worst %.3f us, 99.9%% %.3f us, median %.3f us, "
      "mean %.3f us\n",
      pd.rms, ff.rms, ff.worst_us, ff.p999_us, ff.p50_us, ff.mean_us, ff.brnn_worst_us,
      ff.brnn_p999_us, ff.brnn_p50_us, ff.brnn_mean_us);
  // The feedforward of the exported model removes most of the tracking error.
  EXPECT_LT(ff.rms, 0.05 * pd.rms);
  EXPECT_GT(pd.rms, 1e-3);
  // Both steps fit the 1 ms tick. The worst case is reported, not asserted: on a shared
  // machine (another build, the other ctest job) the scheduler preempts single steps for
  // milliseconds, so the assertion takes the median.
  EXPECT_LT(ff.p50_us + ff.brnn_p50_us, 1000.0);
  EXPECT_EQ(ff.brnn_outputs, 10000 - 10);
}

}  // namespace
}  // namespace dynid::runtime
