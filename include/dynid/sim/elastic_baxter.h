// Simulated Baxter left arm with series elastic actuators (the BRNN study): the shared Baxter
// URDF's rigid links, a motor inertia and a spring with damping between each motor and its link,
// joint friction and the passive spring of s1, under the study's PID + gravity-compensation
// loop (its Fig. 3) at 500 Hz, integrated at 2 kHz:
//   (M(q) + diag(a)) q̈ + C(q, q̇) q̇ + g(q) + ξ(q, q̇) = τ_s,   τ_s = K (θ − q) + D (θ̇ − q̇)
//   B θ̈ = τ_m − τ_s,  τ_m = τ_c + K_f (τ_c − τ_s) − D_f (θ̇ − q̇)   (the SEA's torque loop)
//   ξ_j = f_c,j tanh(q̇_j/ε) + f_v,j q̇_j + k_j q_j + c_j   (k ≠ 0 on s1 only: the passive spring)
//   τ_c = K_p e + K_i ∫e + K_d ė + g_URDF(q),  e = q_d − q   (commanded torque, logged)
// Desired Cartesian paths of the hand (Table 1's helices (13) and spirals (14), circles in XY
// and XZ, a square, random point-to-point) through damped least-squares inverse kinematics, or
// desired joint paths from recordings (the realism check). Logged at 500 Hz and decimated to
// 100 Hz like the released files: ang_left_*, vel_left_*, torq_left_*. Integration: symplectic
// Euler with friction and spring damping implicit on the link (stable at the springs' stiffness).
#ifndef DYNID_SIM_ELASTIC_BAXTER_H_
#define DYNID_SIM_ELASTIC_BAXTER_H_

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "dynid/data/trajectory.h"
#include "dynid/rbd/model.h"
#include "dynid/sim/common.h"

namespace dynid::sim {

struct ElasticBaxterActuators {
  // Per joint s0 s1 e0 e1 w0 w1 w2.
  std::vector<double> stiffness = {843, 843, 843, 843, 250, 250, 250};         // K [Nm/rad]
  std::vector<double> spring_damping = {2, 2, 2, 2, 0.5, 0.5, 0.5};            // D [Nm s/rad]
  std::vector<double> motor_inertia = {0.1, 0.1, 0.1, 0.1, 0.05, 0.05, 0.05};  // B [kg m²]
  // The SEA's inner loop makes the spring torque follow the command: τ_m = τ_c + K_f (τ_c − τ_s)
  // − D_f (θ̇ − q̇), with K_f, D_f such that τ_s/τ_c is 2nd order at this bandwidth and damping
  // (the commanded torque then carries no motor inertia, as the real recordings show).
  double torque_bandwidth = 20.0;  // [Hz]
  double torque_damping_ratio = 0.7;
  bool torque_loop = true;  // false: τ_m = τ_c (the bare two-mass SEA)
  // ξ: identified from the real recordings (docs/simulate.md, experiments/baxter_sim/).
  std::vector<double> armature, coulomb, viscous, spring, offset;
  double sign_epsilon = 0.02;  // ε [rad/s]
};

// controller.feedforward: "none", "rbd", "model" (ElasticBaxterController::feedforward).
enum class FeedforwardKind { kNone, kRbd, kModel };
// paths.set: "table1", "test", "recordings", "helix", "spiral", "circle_xy", "circle_xz",
// "square", "random" (ElasticBaxterOptions::paths).
enum class PathSet {
  kTable1,
  kTest,
  kRecordings,
  kHelix,
  kSpiral,
  kCircleXy,
  kCircleXz,
  kSquare,
  kRandom
};
// Each value with its configuration spelling, in the order --help lists them.
const std::vector<std::pair<std::string, FeedforwardKind>>& FeedforwardKindNames();
const std::vector<std::pair<std::string, PathSet>>& PathSetNames();
std::string ToString(FeedforwardKind kind);
std::string ToString(PathSet set);

struct ElasticBaxterController {
  std::vector<double> kp = {150, 150, 100, 100, 30, 30, 5};
  std::vector<double> ki = {40, 40, 20, 20, 6, 6, 2};
  std::vector<double> kd = {40, 20, 25, 12, 3, 2, 0.5};
  double rate = 500.0;               // [Hz]
  bool gravity_compensation = true;  // + g_URDF(q)
  bool spring_compensation = true;   // + k q + c of ξ (s1's passive spring and the offsets)
  // The study's Section 3.5 (Table 4, Figs. 8–9): a feedforward torque beside the feedback.
  //   "none":  τ_c = PID + g_URDF(q) (the gravity compensation above);
  //   "rbd":   τ_c = PID + RNEA_URDF(q_d, q̇_d, q̈_d) (q̈_d by central differences of q̇_d);
  //   "model": τ_c = PID + an exported learned model (`dynid export --format json`) on windows
  //            of the desired path's q_d, q̇_d (its ang_/vel_ input columns) every model_dt.
  // With a feedforward the gravity compensation is left out (the feedforward carries it), and
  // with "model" the spring compensation too: the model learned commands that held it.
  FeedforwardKind feedforward = FeedforwardKind::kNone;
  std::string model;       // the JSON export, for feedforward = "model"
  double model_dt = 0.01;  // the model's sampling period [s] (the released files' 100 Hz)
  // Fig. 9E: the feedback (PID) switched off for pd_off_duration seconds from pd_off_start.
  double pd_off_start = 0.0, pd_off_duration = 0.0;
};

struct ElasticBaxterOptions {
  std::string urdf;  // default ${DYNID_SHARED_DIR}/robots/baxter/baxter.urdf
  // The plant as identified (a `dynid identify` parameter file, [output] params, e.g. from
  // solver.method = "consistent"): its inertial parameters replace the URDF's in the arm's
  // dynamics, and its <joint>.fc, .fv, .k, .offset become ξ (armature 0). The controller's
  // gravity compensation and the inverse kinematics keep the URDF, as on the real robot.
  // Empty: the plant is the URDF with the joints.* values.
  std::string plant_parameters;
  std::string base = "base", tip = "left_hand";
  ElasticBaxterActuators actuators;
  ElasticBaxterController controller;
  // Paths: "table1" (Table 1's 10 helices and 3 spirals + random point-to-point), "test"
  // (circle XY, circle XZ, helix, square), "recordings" (each file of recordings_dir as a desired
  // joint path), or one of "helix", "spiral", "circle_xy", "circle_xz", "square", "random".
  PathSet paths = PathSet::kTable1;
  double period = 2.5, radius = 0.18, period_z = 15.0, duration = 60.0;  // single paths
  std::string recordings_dir;                                            // for paths = "recordings"
  double recordings_filter_hz = 10.0;  // low-pass of the recorded positions [Hz]
  std::vector<std::string> recordings_files = {"*_ang_vel_torq.csv"};
  double random_duration = 60.0;  // the random point-to-point path [s]
  // Joint lock (Fig. 9): joint name or "all"; "" none.
  std::string lock_joint;
  double lock_start = 0.0, lock_duration = 0.25;
  double internal_rate = 2000.0;  // integration [Hz]
  double log_rate = 100.0;        // 500 (the controller's) or 100 (the released files)
  std::uint64_t seed = 1;
  OutputOptions output;

  ElasticBaxterOptions();
  void Bind(Keys* keys);
  bool IsValid(std::string* error) const;
};

struct ElasticBaxterResult {
  data::Dataset dataset;
  // null, by json's value_t constructor: json's noexcept default constructor calls that
  // (possibly throwing) one, so bugprone-exception-escape would fault this struct's implicit
  // noexcept default constructor; this one is not noexcept.
  nlohmann::json truth = nlohmann::json(nlohmann::json::value_t::null);
  double simulated_seconds = 0.0;
  std::vector<double> max_tracking_error;  // per joint over all recordings [rad]
};

// A desired joint path sampled at the controller rate: q_d and q̇_d (rows = samples).
struct JointPath {
  std::string name;
  Eigen::MatrixXd q, qd;
  double dt = 0.002;
};

rbd::Model LoadElasticBaxter(const ElasticBaxterOptions& options);

// The desired joint paths of options.paths (inverse kinematics for Cartesian ones).
std::vector<JointPath> ElasticBaxterPaths(const ElasticBaxterOptions& options,
                                          const rbd::Model& model);

// Runs the closed loop along each path. `model` is the arm; the truth uses options.
ElasticBaxterResult SimulateElasticBaxter(const ElasticBaxterOptions& options,
                                          const ProgressCallback& progress = {});
// `plant` (null: `model`) is the arm's dynamics; `model` is the controller's (g_URDF).
ElasticBaxterResult SimulateElasticBaxterPaths(const ElasticBaxterOptions& options,
                                               const rbd::Model& model,
                                               const std::vector<JointPath>& paths,
                                               const ProgressCallback& progress = {},
                                               const rbd::Model* plant = nullptr);

// The plant of options.plant_parameters: `model` with the file's inertial parameters, and
// `options` with ξ from the file (*resolved). Throws dynid::Error naming the file for a missing
// inertial parameter, a name that is not the chain's, or a Stribeck term (not simulated).
rbd::Model LoadPlantParameters(const ElasticBaxterOptions& options, const rbd::Model& model,
                               ElasticBaxterOptions* resolved);

// Total energy of the elastic arm (links, motors, springs, gravity, the linear springs of ξ):
// for the energy-balance test.
double ElasticBaxterEnergy(const ElasticBaxterOptions& options, const rbd::Model& model,
                           const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                           const Eigen::VectorXd& theta, const Eigen::VectorXd& thetad);

// One free (unforced: τ_c = 0) integration of `seconds` from a state with the simulator's
// integrator at step h; returns the largest |E(t) − E(0)|.
double ElasticBaxterFreeEnergyDrift(const ElasticBaxterOptions& options, const rbd::Model& model,
                                    const Eigen::VectorXd& q0, const Eigen::VectorXd& qd0,
                                    double seconds, double h);

}  // namespace dynid::sim

#endif  // DYNID_SIM_ELASTIC_BAXTER_H_
