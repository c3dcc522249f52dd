#include "dynid/sim/elastic_baxter.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <array>
#include <cmath>
#include <cstring>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/ident/identify.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/urdf.h"
#include "dynid/sim/common.h"
#include "dynid/sim/mujoco_model.h"
#include "dynid/sim/simulate.h"

namespace dynid::sim {
namespace {

namespace fs = std::filesystem;

std::string BaxterUrdf() { return std::string(DYNID_SHARED_DIR) + "/robots/baxter/baxter.urdf"; }

ElasticBaxterOptions Options() {
  ElasticBaxterOptions o;
  o.urdf = BaxterUrdf();
  return o;
}

// paths.set and controller.feedforward: the configuration spellings (docs/simulate.md), each
// converted back by ToString (truth.json's "paths").
TEST(ElasticBaxterSimTest, EnumSpellingsRoundTrip) {
  const std::vector<std::string> sets = {"table1",    "test",      "recordings", "helix", "spiral",
                                         "circle_xy", "circle_xz", "square",     "random"};
  ASSERT_EQ(PathSetNames().size(), sets.size());
  for (size_t i = 0; i < sets.size(); ++i) {
    EXPECT_EQ(PathSetNames()[i].first, sets[i]);
    EXPECT_EQ(ToString(PathSetNames()[i].second), sets[i]);
  }
  EXPECT_EQ(ToString(PathSet::kCircleXz), "circle_xz");
  ASSERT_EQ(FeedforwardKindNames().size(), 3u);
  EXPECT_EQ(ToString(FeedforwardKind::kNone), "none");
  EXPECT_EQ(ToString(FeedforwardKind::kRbd), "rbd");
  EXPECT_EQ(ToString(FeedforwardKind::kModel), "model");
}

TEST(ElasticBaxterSimTest, UndampedUnforcedArmConservesEnergyToFirstOrder) {
  // No damping, friction or control; gravity, the SEAs' springs and s1's spring are
  // conservative. Semi-implicit Euler keeps the energy error bounded and proportional to h.
  ElasticBaxterOptions o = Options();
  o.actuators.spring_damping.assign(7, 0.0);
  o.actuators.coulomb.assign(7, 0.0);
  o.actuators.viscous.assign(7, 0.0);
  o.actuators.spring = {0, 25, 0, 0, 0, 0, 0};
  o.actuators.offset = {0, 38, 0, 0, 0, 0, 0};
  const rbd::Model model = LoadElasticBaxter(o);
  Eigen::VectorXd q(7), qd(7);
  q << 0.2, -0.4, 0.1, 1.2, -0.3, 0.9, 0.1;
  qd << 0.5, -0.3, 0.4, 0.2, 0.6, -0.5, 0.8;
  const double coarse = ElasticBaxterFreeEnergyDrift(o, model, q, qd, 1.0, 5e-4);
  const double fine = ElasticBaxterFreeEnergyDrift(o, model, q, qd, 1.0, 2.5e-4);
  rbd::Data data(model);
  const double kinetic = rbd::KineticEnergy(model, data, q, qd);
  std::printf("energy drift over 1 s: %.3g J (h = 0.5 ms), %.3g J (h = 0.25 ms); T0 = %.3g J\n",
              coarse, fine, kinetic);
  EXPECT_LT(coarse, 0.02 * kinetic);
  EXPECT_NEAR(coarse / fine, 2.0, 0.5);
}

TEST(ElasticBaxterSimTest, PidTracksAHelixAndTheRunIsDeterministic) {
  ElasticBaxterOptions o = Options();
  o.paths = PathSet::kHelix;
  o.duration = 8.0;
  const ElasticBaxterResult a = SimulateElasticBaxter(o);
  ASSERT_EQ(a.dataset.trajectories.size(), 1u);
  const data::Trajectory& t = a.dataset.trajectories[0];
  EXPECT_EQ(t.rows(), 801);  // 100 Hz
  EXPECT_DOUBLE_EQ(t.dt, 0.01);
  EXPECT_EQ(t.columns[0], "ang_left_s0");
  EXPECT_EQ(t.columns[20], "torq_left_w2");
  // Bound (after the first second, the start from rest on a moving reference).
  for (int j = 0; j < 7; ++j) EXPECT_LT(a.max_tracking_error[static_cast<size_t>(j)], 0.03) << j;
  const ElasticBaxterResult b = SimulateElasticBaxter(o);
  EXPECT_EQ(std::memcmp(t.values.data(), b.dataset.trajectories[0].values.data(),
                        sizeof(double) * static_cast<size_t>(t.values.size())),
            0);
}

TEST(ElasticBaxterSimTest, LockedJointsHoldStillWhileThePidWindsUp) {
  ElasticBaxterOptions o = Options();
  o.paths = PathSet::kCircleXy;
  o.radius = 0.15;
  o.duration = 4.0;
  o.log_rate = 500.0;
  o.lock_joint = "all";
  o.lock_start = 2.0;
  o.lock_duration = 0.25;
  const ElasticBaxterResult r = SimulateElasticBaxter(o);
  const data::Trajectory& t = r.dataset.trajectories[0];
  // 500 Hz: rows 1001..1124 lie inside the lock (the row at 2.0 s is logged before it starts).
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(t.values(1124, j), t.values(1002, j)) << j;
    EXPECT_EQ(t.values(1100, 7 + j), 0.0) << j;
  }
  // The commanded torque moves away from its pre-lock value as the error grows.
  EXPECT_GT((t.values.row(1124).tail(7) - t.values.row(1000).tail(7)).cwiseAbs().maxCoeff(), 1.0);
}

// The study's Section 3.5: the rigid-body feedforward (the plant's own URDF RNEA on the desired
// path) leaves the feedback less to do and the hand nearer its circle than the PID with gravity
// compensation; switching the feedback off (Fig. 9E) with no feedforward lets the arm fall.
TEST(ElasticBaxterSimTest, FeedforwardTracksBetterAndTheFeedbackCanBeSwitchedOff) {
  ElasticBaxterOptions o = Options();
  o.paths = PathSet::kCircleXy;
  o.radius = 0.15;
  o.duration = 4.0;
  const auto hand = [&](const ElasticBaxterOptions& options) {
    const nlohmann::json r = SimulateElasticBaxter(options).truth["recordings"][0];
    return std::array<double, 3>{r["hand_error_mean"].get<double>(),
                                 r["feedback_rms"].get<double>(), r["command_rms"].get<double>()};
  };
  const auto pid = hand(o);
  o.controller.feedforward = FeedforwardKind::kRbd;
  const auto rbd = hand(o);
  EXPECT_LT(rbd[0], 0.5 * pid[0]) << rbd[0] << " against " << pid[0];
  EXPECT_LT(rbd[1], 0.5 * pid[1]);
  EXPECT_GT(rbd[2], 5.0 * rbd[1]);  // the feedforward carries the command
  EXPECT_GT(pid[0], 0.0);
  o.controller.feedforward = FeedforwardKind::kNone;
  o.controller.pd_off_start = 2.0;
  o.controller.pd_off_duration = 0.5;
  o.controller.gravity_compensation = false;
  const auto off = hand(o);
  EXPECT_GT(off[0], 3.0 * pid[0]);
  o.controller.feedforward = FeedforwardKind::kModel;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error,
            "controller.feedforward = \"model\" needs controller.model (a dynid export JSON)");
}

// A learned feedforward replaces the gravity and spring compensation (its training commands held
// both): with a model that outputs zero, the loop is the bare PID, bit for bit, whatever
// controller.spring_compensation says. Adding the compensation on top of the model again biased
// s1 by about 10 Nm (the first full run of reproduce baxter-brnn table4).
TEST(ElasticBaxterSimTest, ModelFeedforwardCarriesTheCompensationItself) {
  const fs::path dir = test_support::FreshTestDir("dynid_elastic_feedforward");
  const std::vector<std::string> joints = {"left_s0", "left_s1", "left_e0", "left_e1",
                                           "left_w0", "left_w1", "left_w2"};
  nlohmann::json inputs = nlohmann::json::array(), outputs = nlohmann::json::array();
  for (const char* prefix : {"ang_", "vel_"}) {
    for (const std::string& j : joints) inputs.push_back(prefix + j);
  }
  for (const std::string& j : joints) outputs.push_back("torq_" + j);
  const nlohmann::json model = {
      {"format", "dynid-runtime-model"},
      {"format_version", 1},
      {"kind", "ols"},
      {"configuration", "nid"},
      {"num_inputs", 14},
      {"num_outputs", 7},
      {"window", {{"past", 0}, {"future", 0}, {"target_offset", 0}}},
      {"columns", {{"inputs", inputs}, {"outputs", outputs}}},
      {"normalization", {{"inputs", {{"kind", "none"}}}, {"outputs", {{"kind", "none"}}}}},
      {"rbd_inputs", nlohmann::json::array()},
      {"layers",
       {{{"name", "linear"},
         {"type", "linear"},
         {"inputs", 14},
         {"units", 7},
         {"reverse", false},
         {"activation", "linear"},
         {"leaky_slope", 0.01},
         {"W", std::vector<std::vector<double>>(7, std::vector<double>(14, 0.0))},
         {"b", std::vector<double>(7, 0.0)}}}}};
  std::ofstream(dir / "zero.json") << model.dump();
  ElasticBaxterOptions o = Options();
  o.paths = PathSet::kCircleXy;
  o.duration = 2.0;
  o.controller.gravity_compensation = false;
  o.controller.spring_compensation = false;
  const ElasticBaxterResult bare = SimulateElasticBaxter(o);
  o.controller.feedforward = FeedforwardKind::kModel;
  o.controller.model = (dir / "zero.json").string();
  o.controller.spring_compensation = true;  // left out with a model
  o.controller.gravity_compensation = true;
  const ElasticBaxterResult zero = SimulateElasticBaxter(o);
  EXPECT_EQ(zero.dataset.trajectories[0].values, bare.dataset.trajectories[0].values);
  // With a model whose columns are not the arm's, it says which.
  nlohmann::json wrong = model;
  wrong["columns"]["inputs"][0] = "ang_right_s0";
  std::ofstream(dir / "wrong.json") << wrong.dump();
  o.controller.model = (dir / "wrong.json").string();
  try {
    SimulateElasticBaxter(o);
    ADD_FAILURE() << "a model with another arm's columns ran";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("input 'ang_right_s0' is not an ang_/vel_ column"),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

// The realism check (issue 14): along the joint paths of real recordings, the simulated commanded
// torques' RMS per joint (pooled over the files) against the recorded one. Two of the twelve
// files here (the random targets and the fastest helix) (docs/simulate.md has the table of all
// twelve): within 30% on six joints; s0 misses it (1.41 on all twelve: along the real paths the
// URDF's own RNEA needs 1.20 times the real s0 torque RMS, and the identified inertia correction
// about s0 is negative, which the simulator cannot take).
TEST(ElasticBaxterSimTest, SimulatedTorqueRmsIsWithinThirtyPercentOfTheRealOnes) {
  ElasticBaxterOptions o = Options();
  o.paths = PathSet::kRecordings;
  o.recordings_dir = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";
  o.recordings_files = {"Random_*", "sin_XYZ_10s_T2_5_Tz_4T_r18_*"};
  const ElasticBaxterResult r = SimulateElasticBaxter(o);
  data::ReadOptions ro;
  ro.on_bad_row = data::OnBadRow::kSkip;
  ASSERT_EQ(r.dataset.trajectories.size(), 2u);
  std::vector<double> sim2(7, 0.0), real2(7, 0.0);
  double sim_n = 0, real_n = 0;
  for (const data::Trajectory& sim : r.dataset.trajectories) {
    const std::vector<data::Trajectory> real =
        data::ReadFile(o.recordings_dir + "/" + sim.name + ".csv", ro, nullptr);
    for (int j = 0; j < 7; ++j) {
      const auto k = static_cast<size_t>(j);
      sim2[k] += sim.values.col(14 + j).squaredNorm();
      real2[k] += real[0].Column(sim.columns[static_cast<size_t>(14 + j)]).squaredNorm();
    }
    sim_n += static_cast<double>(sim.rows());
    real_n += static_cast<double>(real[0].rows());
  }
  for (int j = 0; j < 7; ++j) {
    const auto k = static_cast<size_t>(j);
    const double ratio = std::sqrt(sim2[k] / sim_n) / std::sqrt(real2[k] / real_n);
    std::printf("%s: simulated / real torque RMS = %.3f\n",
                r.dataset.trajectories[0].columns[k + 14].c_str(), ratio);
    EXPECT_NEAR(ratio, 1.0, j == 0 ? 0.5 : 0.3) << j;
  }
}

// Per joint simulated / real commanded-torque RMS of r's recordings against the real files.
std::vector<double> TorqueRmsRatios(const ElasticBaxterResult& r, const std::string& dir) {
  data::ReadOptions ro;
  ro.on_bad_row = data::OnBadRow::kSkip;
  std::vector<double> sim2(7, 0.0), real2(7, 0.0), ratio(7, 0.0);
  double sim_n = 0, real_n = 0;
  for (const data::Trajectory& sim : r.dataset.trajectories) {
    const std::vector<data::Trajectory> real =
        data::ReadFile(dir + "/" + sim.name + ".csv", ro, nullptr);
    for (size_t k = 0; k < 7; ++k) {
      sim2[k] += sim.values.col(static_cast<Eigen::Index>(14 + k)).squaredNorm();
      real2[k] += real[0].Column(sim.columns[14 + k]).squaredNorm();
    }
    sim_n += static_cast<double>(sim.rows());
    real_n += static_cast<double>(real[0].rows());
  }
  for (size_t k = 0; k < 7; ++k)
    ratio[k] = std::sqrt(sim2[k] / sim_n) / std::sqrt(real2[k] / real_n);
  return ratio;
}

// experiments/baxter_sim/identify_plant.toml with `overrides`, writing plant.json and
// plant.urdf into `dir`: `files` recordings, converged, every link written.
ident::IdentifyResult IdentifyPlant(const std::filesystem::path& dir, size_t files,
                                    std::vector<std::string> overrides) {
  setenv("DYNID_SHARED_DIR", DYNID_SHARED_DIR, 0);
  overrides.push_back("output.params=\"" + (dir / "plant.json").string() + "\"");
  overrides.push_back("output.urdf=\"" + (dir / "plant.urdf").string() + "\"");
  const ident::IdentifyConfig config = ident::LoadIdentifyConfig(
      std::string(DYNID_SOURCE_DIR) + "/experiments/baxter_sim/identify_plant.toml", overrides);
  EXPECT_EQ(config.files.size(), files);
  ident::IdentifyResult id = ident::RunIdentify(config);
  EXPECT_TRUE(id.warnings.empty());
  EXPECT_NE(id.json["solver"].get<std::string>().find(", converged"), std::string::npos);
  return id;
}

// The identified plant on motions it was not identified on: `dynid identify` (solver
// "consistent", experiments/baxter_sim/identify_plant.toml) on the other ten recordings, then
// the two held-out ones simulated with robot.plant_parameters: every joint's commanded-torque
// RMS within 30% of the real (with the URDF's plant s0 is 35% high: the test above).
TEST(ElasticBaxterSimTest, IdentifiedPlantMatchesHeldOutRecordingsWithinThirtyPercent) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "an identification on 400,000 torque samples: the release suite runs it";
#endif
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_plant_test");
  IdentifyPlant(dir, 10, {"data.exclude=[\"Random_*\", \"sin_XYZ_10s_T2_5_Tz_4T_r18_*\"]"});
  ElasticBaxterOptions o = Options();
  o.paths = PathSet::kRecordings;
  o.recordings_dir = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";
  o.recordings_files = {"Random_*", "sin_XYZ_10s_T2_5_Tz_4T_r18_*"};
  o.plant_parameters = (dir / "plant.json").string();
  const ElasticBaxterResult r = SimulateElasticBaxter(o);
  ASSERT_EQ(r.dataset.trajectories.size(), 2u);
  EXPECT_EQ(r.truth["plant_parameters"], o.plant_parameters);
  const std::vector<double> ratio = TorqueRmsRatios(r, o.recordings_dir);
  for (size_t k = 0; k < 7; ++k) {
    std::printf("%s: simulated / real torque RMS = %.3f\n",
                r.dataset.trajectories[0].columns[k + 14].c_str(), ratio[k]);
    EXPECT_NEAR(ratio[k], 1.0, 0.3) << k;
  }
}

// The shipped plant file is what the shipped identification gives today (it is not edited by
// hand and does not go stale), and every link of it is physically consistent.
TEST(ElasticBaxterSimTest, ShippedPlantParametersAreTheShippedIdentification) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "an identification on 475,000 torque samples: the release suite runs it";
#endif
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_plant_test");
  const std::string shipped =
      std::string(DYNID_SOURCE_DIR) + "/experiments/baxter_sim/baxter_plant_params.json";
  IdentifyPlant(dir, 12, {});
  std::ifstream a(shipped), b(dir / "plant.json");
  ASSERT_TRUE(a.good()) << shipped;
  const nlohmann::json want = nlohmann::json::parse(a), got = nlohmann::json::parse(b);
  ASSERT_EQ(want["parameters"].size(), got["parameters"].size());
  for (const auto& [name, entry] : got["parameters"].items()) {
    const double v = entry["value"].get<double>(),
                 w = want["parameters"][name]["value"].get<double>();
    EXPECT_NEAR(w, v, 1e-6 * (1.0 + std::abs(v))) << name;
  }
}

// robot.plant_parameters: what it takes from the file, and one clear error per bad file.
TEST(ElasticBaxterSimTest, PlantParametersReplaceInertiasAndFrictionWithClearErrors) {
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_plant_test");
  ElasticBaxterOptions o = Options();
  const rbd::Model model = LoadElasticBaxter(o);
  const std::vector<std::string> joints = model.JointNames();
  const Eigen::VectorXd urdf = model.InertialParameters();
  nlohmann::json params = nlohmann::json::object();
  for (size_t j = 0; j < 7; ++j) {
    for (int i = 0; i < 10; ++i) {
      params[joints[j] + "." + rbd::kInertialParameterSuffixes[i]] = {
          {"value", (i == 0 ? 0.9 : 1.0) * urdf(static_cast<Eigen::Index>(10 * j) + i)}};
    }
    params[joints[j] + ".fc"] = {{"value", 0.1 * static_cast<double>(j + 1)}};
  }
  params["left_s1.k"] = {{"value", 20.0}};
  auto write = [&](const std::string& name, const nlohmann::json& p) {
    const std::string path = (dir / name).string();
    std::ofstream(path) << nlohmann::json{{"parameters", p}}.dump();
    return path;
  };
  o.plant_parameters = write("good.json", params);
  ElasticBaxterOptions resolved;
  const rbd::Model plant = LoadPlantParameters(o, model, &resolved);
  EXPECT_DOUBLE_EQ(plant.InertialParameters()(0), 0.9 * urdf(0));
  EXPECT_DOUBLE_EQ(plant.InertialParameters()(15), urdf(15));
  EXPECT_DOUBLE_EQ(resolved.actuators.coulomb[2], 0.3);
  EXPECT_DOUBLE_EQ(resolved.actuators.viscous[2], 0.0);
  EXPECT_DOUBLE_EQ(resolved.actuators.spring[1], 20.0);
  EXPECT_DOUBLE_EQ(resolved.actuators.armature[2], 0.0);
  auto expect_error = [&](const std::string& path, const std::string& message) {
    o.plant_parameters = path;
    try {
      LoadPlantParameters(o, model, &resolved);
      ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), message);
    }
  };
  nlohmann::json missing = params;
  missing.erase("left_w2.I_zz");
  expect_error(write("missing.json", missing),
               (dir / "missing.json").string() + ": no parameter 'left_w2.I_zz'");
  nlohmann::json other = params;
  other["right_s0.m"] = {{"value", 1.0}};
  expect_error(write("other.json", other),
               (dir / "other.json").string() +
                   ": parameter 'right_s0.m' is not of the chain's joints (left_s0 … left_w2)");
  nlohmann::json stribeck = params;
  stribeck["left_e0.fs"] = {{"value", 0.1}};
  expect_error(write("stribeck.json", stribeck),
               (dir / "stribeck.json").string() +
                   ": parameter 'left_e0.fs': Stribeck friction is not simulated");
  nlohmann::json unknown = params;
  unknown["left_e0.mystery"] = {{"value", 0.1}};
  expect_error(write("unknown.json", unknown),
               (dir / "unknown.json").string() + ": unknown parameter 'left_e0.mystery'");
  std::ofstream(dir / "empty.json") << "{}";
  expect_error((dir / "empty.json").string(),
               (dir / "empty.json").string() +
                   ": not a parameter file (no \"parameters\" object; docs/rbd.md)");
  expect_error((dir / "absent.json").string(),
               "key 'robot.plant_parameters': cannot read " + (dir / "absent.json").string());
  // The file holds ξ: joints.* beside it is refused, naming the key.
  SimulateRequest request;
  request.robot = "elastic_baxter";
  request.out = (dir / "out").string();
  request.overrides = {"robot.urdf=" + BaxterUrdf(),
                       "robot.plant_parameters=" + (dir / "good.json").string(),
                       "joints.coulomb=[0,0,0,0,0,0,0]"};
  try {
    RunSimulate(request);
    ADD_FAILURE() << "no error for joints.coulomb with robot.plant_parameters";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_TRUE(what.ends_with(
        "key 'joints.coulomb' cannot be set with robot.plant_parameters (the file holds ξ)"))
        << what;
  }
}

}  // namespace
}  // namespace dynid::sim
