// Issue 17 item 1: an ESID model trained with [physics] computes τ_RBD itself, so it predicts
// from q, q̇ alone, and equals the model trained on `dynid rbd` columns. End to end through the
// built program: dynid rbd, dynid train, dynid predict, dynid eval.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/core/read_file.h"
#include "dynid/data/text_io.h"
#include "dynid/io/model_file.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/urdf.h"
#include "dynid/train/model_store.h"

namespace dynid::train {
namespace {

namespace fs = std::filesystem;
using test_support::RunDynid;
using ::testing::HasSubstr;

std::string BaxterUrdf() {
  const char* env = std::getenv("DYNID_SHARED_DIR");
  return (env != nullptr ? std::string(env) : std::string(DYNID_SHARED_DIR)) +
         "/robots/baxter/baxter.urdf";
}

class PhysicsModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test_support::FreshTestDir("dynid_physics_model");
    fs::create_directories(dir_ / "data");
    // Baxter's left arm on multi-sines at 100 Hz; the "measured" torque is the URDF's RNEA plus
    // joint friction 0.8 tanh(20 q̇) + 0.3 q̇ that the rigid-body model lacks (the residual the
    // network learns). Three files: two train, one validates.
    const rbd::Model model = rbd::LoadUrdfChain(BaxterUrdf(), "left_arm_mount", "left_hand");
    rbd::Data d(model);
    const std::vector<std::string> joints = model.JointNames();
    for (int f = 0; f < 3; ++f) {
      std::ofstream out(dir_ / "data" / ("f" + std::to_string(f) + ".csv"));
      out.precision(17);
      std::string header;
      for (const char* prefix : {"ang_", "vel_", "torq_"}) {
        for (const std::string& j : joints)
          header += (header.empty() ? std::string() : std::string(",")) + prefix + j;
      }
      out << header << "\n";
      for (int k = 0; k < 400; ++k) {
        const double t = 0.01 * k;
        Eigen::VectorXd q(7), qd(7), qdd(7);
        for (int j = 0; j < 7; ++j) {
          const double w = 0.7 + 0.3 * j + 0.2 * f, a = 0.4 - 0.03 * j;
          q[j] = a * std::sin(w * t + f) + 0.1 * j;
          qd[j] = a * w * std::cos(w * t + f);
          qdd[j] = -a * w * w * std::sin(w * t + f);
        }
        Eigen::VectorXd tau = rbd::Rnea(model, d, q, qd, qdd);
        for (int j = 0; j < 7; ++j) tau[j] += 0.8 * std::tanh(20 * qd[j]) + 0.3 * qd[j];
        for (const Eigen::VectorXd* v : {&q, &qd, &tau}) {
          for (int j = 0; j < 7; ++j) out << (v == &q && j == 0 ? "" : ",") << (*v)[j];
        }
        out << "\n";
      }
    }
    const std::string common = R"([model]
kind = "brnn"
configuration = "esid"
units = [8]
[data]
inputs = ["ang_left_*", "vel_left_*"]
outputs = ["torq_left_*"]
past = 3
future = 3
[split]
kind = "trajectory"
validation_files = ["f2.csv"]
[training]
epochs = 2
batch = 64
threads = 1
)";
    // data.dir differs: the rbd columns' copy, or the raw recordings with [physics].
    std::string fed = common;
    fed.insert(fed.find("inputs"), "dir = \"fed\"\nrbd = [\"tau_rbd_left_*\"]\n");
    std::ofstream(dir_ / "fed.toml") << fed;
    std::string phys = common;
    phys.insert(phys.find("inputs"), "dir = \"data\"\n");
    phys += "[physics]\nurdf = \"" + BaxterUrdf() + "\"\nfilter_hz = 10\n";
    std::ofstream(dir_ / "physics.toml") << phys;
  }
  void TearDown() override {
    if (!std::getenv("KEEP")) fs::remove_all(dir_);
  }

  std::string Path(const std::string& name) const { return "'" + (dir_ / name).string() + "'"; }
  // `dynid predict --model M --data D --out O` (names in the test folder): O's values.
  Eigen::MatrixXd Predict(const std::string& model, const std::string& data,
                          const std::string& out) const {
    const test_support::CliRun r = test_support::RunDynid(
        "predict --model " + Path(model) + " --data " + Path(data) + " --out " + Path(out));
    EXPECT_EQ(r.exit_code, 0) << r.out;
    return data::ReadTextFile((dir_ / out).string(), {}, nullptr).values;
  }

  fs::path dir_;
};

Eigen::MatrixXd PredictionValues(const fs::path& csv) {
  return data::ReadTextFile(csv.string(), {}, nullptr).values;
}

TEST_F(PhysicsModelTest, PredictsFromQAndQdAloneAsTheColumnFedModel) {
  test_support::CliRun r = RunDynid("rbd --urdf '" + BaxterUrdf() + "' --data " + Path("data") +
                                    " --out " + Path("fed") + " --filter-hz 10");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunDynid("train --quiet --config " + Path("fed.toml") + " --out " + Path("run_fed"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunDynid("train --config " + Path("physics.toml") + " --out " + Path("run_phys"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("physics: " + BaxterUrdf() +
                               " from 'left_arm_mount' to 'left_hand', 7 joints, URDF inertias, "
                               "no friction; qdd: central differences of vel_{joint} after a "
                               "zero-phase 2nd-order Butterworth low-pass at 10 Hz"));

  // The raw file has no τ_RBD column; the physics model computes it.
  ASSERT_EQ(ReadFileText(dir_ / "data" / "f2.csv").find("tau_rbd"), std::string::npos);
  const Eigen::MatrixXd phys = Predict("run_phys/model.h5", "data/f2.csv", "phys.csv");
  const Eigen::MatrixXd fed = Predict("run_fed/model.h5", "fed/f2.csv", "fed.csv");
  ASSERT_EQ(phys.rows(), 394);
  ASSERT_EQ(phys.rows(), fed.rows());
  ASSERT_EQ(phys.cols(), fed.cols());
  EXPECT_LT((phys - fed).cwiseAbs().maxCoeff(), 1e-5);

  // Given a file whose τ_RBD columns hold something else, the physics model uses its own.
  data::Trajectory wrong = data::ReadTextFile((dir_ / "fed" / "f2.csv").string(), {}, nullptr);
  for (Eigen::Index c = 0; c < wrong.values.cols(); ++c) {
    if (wrong.columns[static_cast<size_t>(c)].rfind("tau_rbd_", 0) == 0)
      wrong.values.col(c).setConstant(99.0);
  }
  data::WriteTextFile((dir_ / "wrong_rbd.csv").string(), wrong, ',');
  r = RunDynid("predict --model " + Path("run_phys/model.h5") + " --data " + Path("wrong_rbd.csv") +
               " --out " + Path("phys_on_fed.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_LT((PredictionValues(dir_ / "phys_on_fed.csv") - phys).cwiseAbs().maxCoeff(), 1e-9);

  // eval agrees with predict's agreement.
  r = RunDynid("eval --json --model " + Path("run_phys/model.h5") + " --data " +
               Path("data/f2.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json e_phys = nlohmann::json::parse(r.out);
  r = RunDynid("eval --json --model " + Path("run_fed/model.h5") + " --data " + Path("fed/f2.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json e_fed = nlohmann::json::parse(r.out);
  EXPECT_NEAR(e_phys["mae_mean"].get<double>(), e_fed["mae_mean"].get<double>(), 1e-6);

  // An ensemble of two seeds: eval combines them and reports their spread; predict adds
  // <out>_spread columns.
  r = RunDynid("train --quiet --config " + Path("physics.toml") + " --set training.seed=2 --out " +
               Path("run_phys2"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunDynid("eval --json --combine shrink --model " + Path("run_phys/model.h5") + " --model " +
               Path("run_phys2/model.h5") + " --data " + Path("data/f2.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json e_ens = nlohmann::json::parse(r.out);
  EXPECT_EQ(e_ens["members"], 2);
  EXPECT_EQ(e_ens["combine"], "shrink");
  ASSERT_EQ(e_ens["spread_mean"].size(), 7u);
  for (const auto& v : e_ens["spread_mean"]) EXPECT_GT(v.get<double>(), 0.0);
  r = RunDynid("predict --model " + Path("run_phys/model.h5") + " --model " +
               Path("run_phys2/model.h5") + " --data " + Path("data/f2.csv") + " --out " +
               Path("ens.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(ReadFileText(dir_ / "ens.csv").substr(0, 400),
              HasSubstr(",torq_left_w2,torq_left_s0_spread,"));

  // The model file carries the URDF and says how it computes τ_RBD; format version 3.
  const io::ModelFile m = io::ReadModelFile(dir_ / "run_phys" / "model.h5");
  ASSERT_EQ(m.documents.count("physics_urdf"), 1u);
  EXPECT_EQ(m.documents.at("physics_urdf"), ReadFileText(BaxterUrdf()));
  EXPECT_EQ(m.architecture["physics"]["filter_hz"], 10.0);
  EXPECT_EQ(m.architecture["physics"]["base"], "left_arm_mount");
  // The training files' pooled sampling period (no time column: estimated from q, q̇).
  EXPECT_NEAR(m.architecture["physics"]["dt"].get<double>(), 0.01, 1e-6);
  EXPECT_EQ(m.input_columns.back(), "tau_rbd_left_w2");
  // The envelope and the input support.
  EXPECT_EQ(io::ReadModelFile(dir_ / "run_fed" / "model.h5").documents.size(), 2u);

  // The input envelope is over the training files f0, f1 only (f2 validates), and shrinking
  // outside it changes nothing on a training file: every target row lies inside.
  const TrainedModel phys_model = LoadTrainedModel(dir_ / "run_phys" / "model.h5");
  ASSERT_EQ(phys_model.envelope.min.size(), 21);
  // `dynid eval --json FLAGS` of the physics model on one file.
  auto eval_json = [&](const std::string& flags, const std::string& file) {
    const test_support::CliRun run = RunDynid("eval --json " + flags + " --model " +
                                              Path("run_phys/model.h5") + " --data " + Path(file));
    EXPECT_EQ(run.exit_code, 0) << run.out;
    return nlohmann::json::parse(run.out);
  };
  const Eigen::MatrixXd f0 = PredictionValues(dir_ / "data" / "f0.csv");
  const Eigen::MatrixXd f1 = PredictionValues(dir_ / "data" / "f1.csv");
  EXPECT_EQ(phys_model.envelope.min(0), std::min(f0.col(0).minCoeff(), f1.col(0).minCoeff()));
  EXPECT_EQ(phys_model.envelope.max(7), std::max(f0.col(7).maxCoeff(), f1.col(7).maxCoeff()));
  const nlohmann::json inside = eval_json("--shrink-outside", "data/f0.csv");
  EXPECT_EQ(inside["shrink_outside"], true);
  EXPECT_EQ(inside["shrink_gain_mean"], 1.0);
  EXPECT_EQ(eval_json("", "data/f0.csv")["mae_mean"], inside["mae_mean"]);
  // f2 leaves the training range somewhere (other frequencies and phases): gains below 1.
  const double gain =
      eval_json("--shrink-outside", "data/f2.csv")["shrink_gain_mean"].get<double>();
  EXPECT_GT(gain, 0.0);
  EXPECT_LT(gain, 1.0);
  // The input support: the training rows' q, q̇ (not τ_RBD), ℓ measured on the validation file
  // f2, whose rows the support also holds. Every target row of f0 is a support row, so
  // --shrink-far keeps its residual whole; with q 2 rad beyond f2's the residual shrinks.
  ASSERT_EQ(phys_model.support.columns.size(), 14u);
  EXPECT_EQ(phys_model.support.columns.front(), "ang_left_s0");
  EXPECT_EQ(phys_model.support.columns.back(), "vel_left_w2");
  EXPECT_EQ(phys_model.support.stride, 1);
  EXPECT_GT(phys_model.support.length, 0.0);
  const nlohmann::json near = eval_json("--shrink-far", "data/f0.csv");
  EXPECT_EQ(near["shrink_far"], true);
  EXPECT_EQ(near["shrink_gain_mean"], 1.0);
  EXPECT_EQ(near["mae_mean"], inside["mae_mean"]);
  data::Trajectory moved = data::ReadTextFile((dir_ / "data" / "f2.csv").string(), {}, nullptr);
  for (Eigen::Index c = 0; c < moved.values.cols(); ++c) {
    if (moved.columns[static_cast<size_t>(c)].rfind("ang_", 0) == 0) {
      moved.values.col(c).array() += 2.0;
    }
  }
  data::WriteTextFile((dir_ / "moved.csv").string(), moved, ',');
  const double far_gain = eval_json("--shrink-far", "moved.csv")["shrink_gain_mean"].get<double>();
  EXPECT_GT(far_gain, 0.0);
  EXPECT_LT(far_gain, 0.9);
  r = RunDynid("predict --shrink-far --model " + Path("run_phys/model.h5") + " --data " +
               Path("moved.csv") + " --out " + Path("moved_pred.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(ReadFileText(dir_ / "moved_pred.csv").substr(0, 600),
              HasSubstr(",shrink_gain,support_distance\n"));
  r = RunDynid("eval --shrink-far --shrink-outside --model " + Path("run_phys/model.h5") +
               " --data " + Path("moved.csv"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("excludes"));
  // A model file without the envelope and the support (as written before they were recorded):
  // refused by name.
  io::ModelFile old = io::ReadModelFile(dir_ / "run_phys" / "model.h5");
  old.documents.erase("input_envelope");
  old.documents.erase("input_support");
  old.arrays.clear();
  io::WriteModelFile(dir_ / "old.h5", old);
  r = RunDynid("eval --shrink-far --model " + Path("old.h5") + " --data " + Path("data/f2.csv"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr((dir_ / "old.h5").string() +
                               ": --shrink-far: the model file has no input support"));
  r = RunDynid("eval --shrink-outside --model " + Path("old.h5") + " --data " +
               Path("data/f2.csv"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr((dir_ / "old.h5").string() +
                               ": --shrink-outside: the model file has no input envelope"));
  r = RunDynid("eval --model " + Path("old.h5") + " --data " + Path("data/f2.csv"));
  EXPECT_EQ(r.exit_code, 0) << r.out;  // without the flag it evaluates as before
}

// physics.kinematics_delay: the model reads the kinematics that much later for its τ_RBD, as
// `dynid rbd --kinematics-delay` does for the columns, so the two models predict the same; the
// model file is format version 4, which a dynid that does not know the delay refuses.
TEST_F(PhysicsModelTest, KinematicsDelayModelEqualsTheColumnFedOne) {
  test_support::CliRun r =
      RunDynid("rbd --urdf '" + BaxterUrdf() + "' --data " + Path("data") + " --out " +
               Path("fed") + " --filter-hz 10 --kinematics-delay 0.015");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunDynid("train --quiet --config " + Path("fed.toml") + " --out " + Path("run_fed"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunDynid("train --config " + Path("physics.toml") +
               " --set physics.kinematics_delay=0.015 --out " + Path("run_phys"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("; kinematics read 0.015 s later than the torques"));
  const Eigen::MatrixXd phys = Predict("run_phys/model.h5", "data/f2.csv", "phys.csv");
  const Eigen::MatrixXd fed = Predict("run_fed/model.h5", "fed/f2.csv", "fed.csv");
  ASSERT_EQ(phys.rows(), 394);
  ASSERT_EQ(phys.rows(), fed.rows());
  EXPECT_LT((phys - fed).cwiseAbs().maxCoeff(), 1e-5);
  // Not the aligned model's τ_RBD: the columns of `dynid rbd` without the delay differ.
  r = RunDynid("rbd --urdf '" + BaxterUrdf() + "' --data " + Path("data/f2.csv") + " --out " +
               Path("aligned") + " --filter-hz 10");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const Eigen::MatrixXd aligned = PredictionValues(dir_ / "aligned" / "f2.csv");
  const Eigen::MatrixXd late = PredictionValues(dir_ / "fed" / "f2.csv");
  EXPECT_GT((aligned.rightCols(7) - late.rightCols(7)).cwiseAbs().maxCoeff(), 1e-2);

  const io::ModelFile m = io::ReadModelFile(dir_ / "run_phys" / "model.h5");
  EXPECT_EQ(m.format_version, 4);
  EXPECT_EQ(m.architecture["physics"]["kinematics_delay"], 0.015);
  EXPECT_EQ(io::ReadModelFile(dir_ / "run_fed" / "model.h5").format_version, 3);
  // The exported code takes τ_RBD as inputs; export says how to compute them.
  r = RunDynid("export --format c --model " + Path("run_phys/model.h5") + " --out " +
               Path("model.h"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("its tau_rbd_{joint} inputs are the rigid-body torques of "));
  EXPECT_THAT(r.out, HasSubstr("; kinematics read 0.015 s later than the torques"));
}

TEST_F(PhysicsModelTest, ConfigErrorsNameTheKey) {
  auto train = [&](const std::string& sets) {
    return RunDynid("train --quiet --config " + Path("physics.toml") + " " + sets + " --out " +
                    Path("o"));
  };
  test_support::CliRun r = train("--set model.configuration=nid");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("[physics] needs model.configuration = \"sid\" or \"esid\""));
  r = train("--set 'data.rbd=[\"tau_rbd_left_*\"]'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("--set 'data.rbd=[\"tau_rbd_left_*\"]': data.rbd selects τ_RBD "
                               "columns; with [physics] the model computes them"));
  r = train("--set physics.urdf=/nowhere/robot.urdf");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("/nowhere/robot.urdf: cannot open the URDF file"));
  r = train("--set physics.q=angle");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("column pattern 'angle' has no {joint} (physics q)"));
  r = train("--set 'data.outputs=[\"torq_left_s1\", \"torq_left_s0\"]'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out,
              HasSubstr("data.outputs selects torq_left_s1, torq_left_s0; with [physics] the "
                        "outputs are the chain's torques physics.tau = 'torq_{joint}', in "
                        "chain order: torq_left_s0, torq_left_s1, "));
  r = train("--set physics.tipp=x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, HasSubstr("unknown key 'physics.tipp'"));
  EXPECT_FALSE(fs::exists(dir_ / "o" / "model.h5"));
}

// Issue 17 item 5: experiments/baxter/recommended.sh TRAIN_DIR OUT_DIR leaves a model.h5 that
// `dynid eval` runs on a recording with only the q, q̇ and τ columns (one epoch here: the route,
// not its accuracy, which experiments/baxter/README.md reports by leave-one-trajectory-out).
TEST(RecommendedRouteTest, LeavesAModelThatRunsOnQQdTauRecordings) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "an identification on 130,000 torque samples: the release suite runs it";
#endif
  const fs::path dir = test_support::FreshTestDir("dynid_recommended");
  const char* env = std::getenv("DYNID_SHARED_DIR");
  const fs::path shared = env != nullptr ? fs::path(env) : fs::path(DYNID_SHARED_DIR);
  const fs::path recordings = shared / "datasets" / "baxter" / "train";
  fs::create_directories(dir / "train");
  for (const char* f :
       {"sin_XYZ_10s_T2_Tz_5T_r10_ang_vel_torq.csv", "sin_XYZ_12s_T2_Tz_6T_r5_ang_vel_torq.csv",
        "sin_XYZ_15s_T2_5_Tz_6T_r18_ang_vel_torq.csv"}) {
    fs::create_symlink(recordings / f, dir / "train" / f);
  }
  const test_support::CliRun r = test_support::RunShell(
      "DYNID='" + std::string(DYNID_CLI_PATH) + "' DYNID_SHARED_DIR='" + shared.string() + "' '" +
      std::string(DYNID_SOURCE_DIR) + "/experiments/baxter/recommended.sh' '" +
      (dir / "train").string() + "' '" + (dir / "out").string() +
      "' --quiet --set training.epochs=1 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // The identification is the consistent one, and the model holds it.
  const nlohmann::json identify =
      nlohmann::json::parse(ReadFileText(dir / "out" / "identify.json"));
  EXPECT_THAT(identify["solver"].get<std::string>(), HasSubstr("consistent: "));
  EXPECT_EQ(identify["urdf_updated"].size(), 7u) << identify["warnings"].dump();
  const io::ModelFile m = io::ReadModelFile(dir / "out" / "model.h5");
  ASSERT_EQ(m.documents.count("physics_parameters"), 1u);
  EXPECT_EQ(m.documents.at("physics_parameters"), ReadFileText(dir / "out" / "params.json"));
  // The q̈ cut-off is chosen on the training files among the default 7, and the model's
  // rigid-body part computes q̈ with the same one.
  ASSERT_TRUE(identify.contains("filter_selection")) << identify.dump();
  EXPECT_EQ(identify["filter_selection"]["ols_rmse"].size(), 7u);
  EXPECT_EQ(m.architecture["physics"]["filter_hz"], identify["filter_hz"]);
  // So is the kinematics delay, among the default 7 (-10 to 20 ms).
  ASSERT_TRUE(identify.contains("delay_selection")) << identify.dump();
  EXPECT_EQ(identify["delay_selection"]["ols_rmse"].size(), 7u);
  EXPECT_EQ(m.architecture["physics"]["kinematics_delay"], identify["kinematics_delay"]);
  // And the springs: s1's alone or one at every joint, by leaving one training file out; the
  // model's parameter file carries the chosen set.
  ASSERT_TRUE(identify.contains("spring_selection")) << identify.dump();
  EXPECT_EQ(identify["spring_selection"]["loo_rmse"].size(), 2u);
  EXPECT_TRUE(identify["spring_selection"]["loo_rmse"].contains("left_s1"));
  EXPECT_TRUE(identify["spring_selection"]["loo_rmse"].contains("all"));
  // A held-out recording as released: q, q̇, τ only.
  const fs::path test_file = recordings / "Random_ang_vel_torq.csv";
  ASSERT_EQ(ReadFileText(test_file).find("tau_rbd"), std::string::npos);
  const test_support::CliRun e =
      RunDynid("eval --json --model '" + (dir / "out" / "model.h5").string() + "' --data '" +
               test_file.string() + "'");
  ASSERT_EQ(e.exit_code, 0) << e.out;
  const double mae = nlohmann::json::parse(e.out)["mae_mean"].get<double>();
  EXPECT_GT(mae, 0.0);
  EXPECT_LT(mae, 1.5);  // Nm; the URDF model alone is 1.0 here, the identified one 0.37
  fs::remove_all(dir);
}

// Issue 17: the same route, recommended.toml unchanged, on another robot given its URDF and its
// q, q̇, τ columns: the simulated hydraulic arm (docs/simulate.md). Its torques are the URDF's
// Newton–Euler plus Coulomb and viscous friction plus sensor noise, so the identified model is
// the whole truth and the held-out error must sit at the noise floor (0.798 σ per joint).
TEST(RecommendedRouteTest, TrainsUnchangedOnAnotherRobot) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "an identification and a training run: the release suite runs them";
#endif
  const fs::path dir = test_support::FreshTestDir("dynid_recommended_arm");
  const std::string source = DYNID_SOURCE_DIR;
  test_support::CliRun r =
      RunDynid("simulate hydraulic_arm --config '" + source +
               "/experiments/hydraulic_arm/simulate.toml' --set recordings.series=14 --out '" +
               (dir / "arm").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  fs::create_directories(dir / "train");
  fs::create_directories(dir / "test");
  for (int s = 0; s < 14; ++s) {
    const std::string name = fmt::format("series_{:03d}.csv", s);
    fs::create_symlink(dir / "arm" / name, dir / (s < 12 ? "train" : "test") / name);
  }
  r = test_support::RunShell("DYNID='" + std::string(DYNID_CLI_PATH) + "' '" + source +
                             "/experiments/baxter/recommended.sh' '" + (dir / "train").string() +
                             "' '" + (dir / "out").string() + "' --urdf '" + source +
                             "/datasets/robots/hydraulic_arm.urdf' --base base_link --tip "
                             "tool_tip --q 'q_{joint}' --qd 'qd_{joint}' --tau 'tau_{joint}' "
                             "--quiet --set training.epochs=3 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // The simulated torques belong to their own sample: no delay is found where there is none.
  const nlohmann::json identify =
      nlohmann::json::parse(ReadFileText(dir / "out" / "identify.json"));
  EXPECT_EQ(identify["kinematics_delay"], 0.0) << identify["delay_selection"].dump();
  // Its joints have no spring: none is chosen over one at every joint (which would only fit the
  // training series' noise).
  EXPECT_EQ(identify["spring_selection"]["choice"], "none") << identify["spring_selection"].dump();
  r = RunDynid("eval --json --model '" + (dir / "out" / "model.h5").string() + "' --data '" +
               (dir / "test").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json e = nlohmann::json::parse(r.out);
  EXPECT_EQ(e["outputs"],
            nlohmann::json({"tau_j1", "tau_j2", "tau_j3", "tau_j4", "tau_j5", "tau_j6", "tau_j7"}));
  const double sigma[7] = {20, 40, 20, 5, 3, 2, 1};  // experiments/hydraulic_arm/simulate.toml
  for (int j = 0; j < 7; ++j) {
    const double floor = 0.798 * sigma[j];
    EXPECT_GT(e["mae"][j].get<double>(), 0.9 * floor) << "joint " << j;
    EXPECT_LT(e["mae"][j].get<double>(), 1.25 * floor) << "joint " << j;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dynid::train
