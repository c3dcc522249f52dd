#include "dynid/sim/simulate.h"

#include <fmt/format.h>

#include <ctime>
#include <filesystem>
#include <functional>

#include "dynid/core/error.h"
#include "dynid/io/config.h"
#include "dynid/sim/elastic_baxter.h"
#include "dynid/sim/hexapod_leg.h"
#include "dynid/sim/hydraulic_arm.h"
#include "dynid/sim/joint_module.h"

namespace dynid::sim {
namespace {

struct Outcome {
  data::Dataset dataset;
  // null, not by json's noexcept default constructor (see ElasticBaxterResult::truth).
  nlohmann::json truth = nlohmann::json(nlohmann::json::value_t::null);
  double simulated_seconds = 0.0;
  OutputOptions output;
};

// Binds the keys of one robot's options and runs it: the same code documents the keys (config
// null) and reads them.
using Runner = std::function<Outcome(Keys* keys, bool quick, bool run, const ProgressCallback&)>;

template <typename Options, typename Simulate, typename Quick>
Runner MakeRunner(Simulate simulate, Quick apply_quick) {
  return
      [simulate, apply_quick](Keys* keys, bool quick, bool run, const ProgressCallback& progress) {
        Options options;
        if (quick) apply_quick(&options);
        options.Bind(keys);
        Outcome out;
        out.output = options.output;
        if (!run) return out;
        std::string error;
        if (!options.IsValid(&error)) throw Error(keys->source() + ": " + error);
        auto result = simulate(options, progress);
        out.dataset = std::move(result.dataset);
        out.truth = std::move(result.truth);
        out.simulated_seconds = result.simulated_seconds;
        return out;
      };
}

struct Robot {
  RobotInfo info;
  std::string h5_name;
  Runner runner;
};

const std::vector<Robot>& Registry() {
  static const std::vector<Robot> robots = {
      {{"joint_module",
        "joint module on a bench (motor, harmonic reducer, Stribeck friction, current loop, "
        "encoder, powder brake 1-6 V, torque sensor), Fourier excitation at 1 kHz"},
       "joint_module.h5",
       MakeRunner<JointModuleOptions>(
           [](const JointModuleOptions& o, const ProgressCallback& p) {
             return SimulateJointModule(o, p);
           },
           [](JointModuleOptions* o) {
             o->duration = 10.0;
             o->brake_voltages = {2.0, 4.0};
           })},
      {{"hydraulic_arm",
        "heavy-duty hydraulic 7-DoF arm (dynid's URDF): start-stop steps in joint space at 50 "
        "Hz, Newton-Euler torques + actuator friction + sensor noise; 500 series by default"},
       "hydraulic_arm.h5",
       MakeRunner<HydraulicArmOptions>(
           [](const HydraulicArmOptions& o, const ProgressCallback& p) {
             return SimulateHydraulicArm(o, p);
           },
           [](HydraulicArmOptions* o) { o->series = 120; })},
      {{"hexapod_leg",
        "SCARAB hexapod leg (Table 1), AX-12A servos by eq. (2) with Table 2, P control at 1 "
        "kHz, MuJoCo; presets: the nine datasets of Table 3 (preset = vanilla, halved_t, "
        "weight_t, weight_f, loosen_t, rubber_t, rubber_f, rubber_ft, collision)"},
       "hexapod_leg.h5",
       MakeRunner<HexapodLegOptions>(
           [](const HexapodLegOptions& o, const ProgressCallback& p) {
             return SimulateHexapodLeg(o, p);
           },
           [](HexapodLegOptions* o) { o->samples = 3000; })},
      {{"elastic_baxter",
        "Baxter left arm (shared URDF) with series elastic actuators, friction and s1's passive "
        "spring under PID + gravity compensation at 500 Hz; Table 1's helices and spirals, "
        "circles, square, random point-to-point, or recorded joint paths; 100 Hz like the "
        "released files"},
       "elastic_baxter.h5",
       MakeRunner<ElasticBaxterOptions>(
           [](const ElasticBaxterOptions& o, const ProgressCallback& p) {
             return SimulateElasticBaxter(o, p);
           },
           [](ElasticBaxterOptions* o) {
             o->paths = PathSet::kHelix;
             o->duration = 20.0;
           })},
  };
  return robots;
}

const Robot& Find(const std::string& name) {
  for (const Robot& r : Registry()) {
    if (r.info.name == name) return r;
  }
  std::string list;
  for (const Robot& r : Registry()) list += (list.empty() ? "" : ", ") + r.info.name;
  throw Error(fmt::format("unknown robot '{}' (robots: {})", name, list));
}

}  // namespace

const std::vector<RobotInfo>& Robots() {
  static const std::vector<RobotInfo> infos = [] {
    std::vector<RobotInfo> v;
    for (const Robot& r : Registry()) v.push_back(r.info);
    return v;
  }();
  return infos;
}

std::vector<KeyDoc> RobotKeys(const std::string& robot) {
  std::vector<KeyDoc> docs;
  Keys keys(nullptr, &docs);
  Find(robot).runner(&keys, false, false, {});
  return docs;
}

SimulateSummary RunSimulate(const SimulateRequest& request, const ProgressCallback& progress) {
  const Robot& robot = Find(request.robot);
  io::Config config =
      request.config.empty()
          ? io::Config::FromString("", "<defaults>", std::filesystem::current_path(),
                                   request.overrides)
          : io::Config::FromFile(request.config, request.overrides);
  Keys keys(&config, nullptr);
  // Read (and check) every key before the run starts, so a misspelt key fails at once.
  robot.runner(&keys, request.quick, false, {});
  config.CheckAllUsed();
  if (request.out.empty()) throw Error("simulate: --out is required");
  const std::clock_t start = std::clock();
  Outcome out = robot.runner(&keys, request.quick, true, progress);
  const double cpu = static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  out.truth["dynid_simulate"] = {{"robot", request.robot},
                                 {"quick", request.quick},
                                 {"config", request.config},
                                 {"overrides", request.overrides},
                                 {"configuration_toml", config.ToToml()}};
  SimulateSummary summary;
  summary.files = WriteRecordings(out.dataset, request.out, robot.h5_name, out.output, out.truth);
  summary.recordings = static_cast<int>(out.dataset.trajectories.size());
  for (const data::Trajectory& t : out.dataset.trajectories) summary.rows += t.rows();
  summary.simulated_seconds = out.simulated_seconds;
  summary.wall_seconds = cpu;
  summary.report = fmt::format(
      "{}: {} recording(s), {} samples, {:.1f} simulated s in {:.2f} s CPU ({:.0f}x real time)\n"
      "wrote {} file(s) to {} (truth.json beside the data)\n",
      request.robot, summary.recordings, summary.rows, summary.simulated_seconds, cpu,
      cpu > 0.0 ? summary.simulated_seconds / cpu : 0.0, summary.files.size(), request.out);
  return summary;
}

}  // namespace dynid::sim
