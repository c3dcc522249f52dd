// Simulated hexapod leg (the SCARAB study): coxa, femur and tibia with Table 1's lengths,
// masses and centres of mass (rigid rods), each joint a Dynamixel AX-12A servo by the study's
// eq. (2) with Table 2's parameters, under its internal P position controller at 1 kHz on the
// quantised position (300°/1024), simulated in MuJoCo (contact engine for the collision set).
//
// Servo, output side (q = R q_M, R = 1/254): with the motor current i = (V − K q̇_M)/R_a,
//   (J/R²) q̈ + (B/R² + K²/(R_a R²)) q̇ + (F/R) sgn(q̇) + τ_load = (K/(R_a R)) V,
//   V = sat_{±V_max}(k_P (θ_des − θ_quantised)),
// i.e. MuJoCo armature J/R², damping, frictionloss F/R (dry friction) and a motor torque.
// Paths: random foot targets in the leg's workspace joined by straight lines in steps of at
// most 0.4 mm, each step through inverse kinematics, commanded at `command_rate`; logged at
// 100 Hz: t, theta_des_<joint>, theta_real_<joint>, and target_theta_<joint> (a copy of
// theta_real for `dynid train`, which keeps inputs and outputs apart); joints coxa, femur, tibia.
// Presets: the nine datasets of Table 3 (vanilla, halved_t, weight_t, weight_f, loosen_t,
// rubber_t, rubber_f, rubber_ft, collision).
#ifndef DYNID_SIM_HEXAPOD_LEG_H_
#define DYNID_SIM_HEXAPOD_LEG_H_

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "dynid/data/trajectory.h"
#include "dynid/rbd/model.h"
#include "dynid/sim/common.h"
#include "dynid/sim/mujoco_model.h"

namespace dynid::sim {

// Table 1 (lengths, centres of mass along each link [m], masses [kg]).
struct HexapodLegGeometry {
  std::array<double, 3> length = {0.052, 0.066, 0.132};
  std::array<double, 3> com = {0.025, 0.020, 0.050};
  std::array<double, 3> mass = {0.020, 0.115, 0.062};
  double rod_radius = 0.01;  // [m], for I_xx = m r²/2 of the rigid rods
};

// Table 2 and the servo's electrical constants.
struct AX12Servo {
  double rotor_inertia = 1.032e-7;    // J [kg m²]
  double rotor_damping = 3.121e-6;    // B [N m s]
  double static_friction = 2.369e-4;  // F [N m], rotor side
  double gear_ratio = 3.937e-3;       // R = 1/254
  double torque_constant = 3.912e-3;  // K [N m/A], also the back-EMF constant [V s/rad]
  double resistance = 6.5;            // R_a [Ω]
  double max_voltage = 12.0;          // [V]
  double kp = 73.0;                   // P gain [V/rad]: 12 V at 32 units (compliance slope)
  double resolution = 5.113269e-3;    // 300°/1024 [rad]

  double Armature() const { return rotor_inertia / (gear_ratio * gear_ratio); }
  double Damping() const {
    return (rotor_damping + torque_constant * torque_constant / resistance) /
           (gear_ratio * gear_ratio);
  }
  double FrictionLoss() const { return static_friction / gear_ratio; }
  double TorquePerVolt() const { return torque_constant / (resistance * gear_ratio); }
};

// What a preset changes. Masses are point masses at `lever` along the link from its joint.
struct HexapodLegModification {
  double tibia_added_mass = 0.0, tibia_mass_lever = 0.066;  // weight(t): +0.031; halved: −0.012
  double femur_added_mass = 0.0, femur_mass_lever = 0.033;  // weight(f): +0.031
  bool loosen_tibia = false;    // tibia link free; the tibia servo runs unloaded
  double loose_damping = 2e-4;  // [Nm s/rad] of the loose tibia joint
  std::array<double, 3> rubber_stiffness = {0, 0, 0};    // [Nm/rad] rubber bands
  std::array<double, 3> rubber_rest = {0.0, -1.5, 0.0};  // [rad] where each band is slack
};

// Table 3's datasets. The configuration's spellings (key `preset`) are in the comments.
enum class HexapodLegPreset {
  kVanilla,           // vanilla
  kHalvedTibia,       // halved_t
  kWeightTibia,       // weight_t
  kWeightFemur,       // weight_f
  kLoosenTibia,       // loosen_t
  kRubberTibia,       // rubber_t
  kRubberFemur,       // rubber_f
  kRubberFemurTibia,  // rubber_ft
  kCollision,         // collision
};
const char* HexapodLegPresetToString(HexapodLegPreset preset);
// A spelling above; anything else is an Error that lists them.
HexapodLegPreset StringToHexapodLegPreset(std::string_view name);

struct HexapodLegOptions {
  HexapodLegPreset preset = HexapodLegPreset::kVanilla;
  HexapodLegGeometry geometry;
  AX12Servo servo;
  HexapodLegModification modification;
  // Random targets: joint angles uniform in these ranges, mapped to the foot by kinematics.
  std::array<double, 3> target_min = {-0.6, -0.5, 0.8};  // foot in front of the coxa axis
  std::array<double, 3> target_max = {0.6, 0.5, 1.8};
  std::array<double, 3> joint_min = {-1.4, -1.4, 0.2};  // reachable limits for the IK
  std::array<double, 3> joint_max = {1.4, 1.4, 2.6};
  double step = 4e-4;            // largest Cartesian step of the path [m]
  double command_rate = 500.0;   // path steps per second [Hz]
  int samples = 0;               // rows of the recording (0: the preset's Table 3 size)
  double log_rate = 100.0;       // [Hz]
  double control_rate = 1000.0;  // servo controller and MuJoCo step [Hz]
  // Collision set: a vertical circle of the foot, 100 points per period.
  double circle_diameter = 0.10, circle_period = 1.0;
  std::array<double, 3> circle_centre = {0.15, 0.0, -0.10};
  int trials = 6;
  std::uint64_t seed = 1;
  OutputOptions output;

  // Applies the preset's modifications and size (Table 3); call before Bind so that keys
  // override it.
  void ApplyPreset();
  void Bind(Keys* keys);
  bool IsValid(std::string* error) const;
};

struct HexapodLegResult {
  data::Dataset dataset;  // one recording (trials for the collision set)
  // null, by json's value_t constructor: json's noexcept default constructor calls that
  // (possibly throwing) one, so bugprone-exception-escape would fault this struct's implicit
  // noexcept default constructor; this one is not noexcept.
  nlohmann::json truth = nlohmann::json(nlohmann::json::value_t::null);
  double simulated_seconds = 0.0;
};

// The preset names, in Table 3's order.
const std::vector<std::string>& HexapodLegPresets();
// Table 3's dataset size of a preset.
int HexapodLegPresetSize(HexapodLegPreset preset);

// The leg as an rbd chain (the modifications' masses merged into the links; the loose tibia is
// still its link). Gravity −z; at q = 0 the leg is straight along +x.
rbd::Model HexapodLegModel(const HexapodLegOptions& options);
// The MJCF of the leg with servos, geoms and (collision set) the obstacles of `trial` (0: none).
std::string HexapodLegMjcf(const HexapodLegOptions& options, int trial);
// Analytic inverse kinematics of the foot (leg base frame); false outside the joint ranges.
bool HexapodLegIk(const HexapodLegOptions& options, const Eigen::Vector3d& foot,
                  Eigen::Vector3d* q);
Eigen::Vector3d HexapodLegFoot(const HexapodLegOptions& options, const Eigen::Vector3d& q);

HexapodLegResult SimulateHexapodLeg(const HexapodLegOptions& options,
                                    const ProgressCallback& progress = {});

}  // namespace dynid::sim

#endif  // DYNID_SIM_HEXAPOD_LEG_H_
