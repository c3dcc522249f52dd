#include "dynid/sim/hexapod_leg.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "dynid/core/error.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/regressor.h"

namespace dynid::sim {
namespace {

constexpr const char* kLegJoints[3] = {"coxa", "femur", "tibia"};

struct PresetInfo {
  const char* name;
  HexapodLegPreset preset;
  int size;  // Table 3
};
// In Table 3's order (the order of HexapodLegPresets() and of the error listing them).
constexpr PresetInfo kPresets[] = {{"vanilla", HexapodLegPreset::kVanilla, 55333},
                                   {"halved_t", HexapodLegPreset::kHalvedTibia, 27859},
                                   {"weight_t", HexapodLegPreset::kWeightTibia, 27033},
                                   {"weight_f", HexapodLegPreset::kWeightFemur, 27603},
                                   {"loosen_t", HexapodLegPreset::kLoosenTibia, 26994},
                                   {"rubber_t", HexapodLegPreset::kRubberTibia, 27277},
                                   {"rubber_f", HexapodLegPreset::kRubberFemur, 27273},
                                   {"rubber_ft", HexapodLegPreset::kRubberFemurTibia, 27493},
                                   {"collision", HexapodLegPreset::kCollision, 100}};

const PresetInfo& InfoOf(HexapodLegPreset preset) {
  for (const PresetInfo& p : kPresets) {
    if (p.preset == preset) return p;
  }
  throw Error(fmt::format("hexapod preset {} out of range", static_cast<int>(preset)));
}

// A rigid rod of mass m along +x with its centre of mass at c, about the link origin.
rbd::SpatialInertiaTpl<double> Rod(double m, double c, double length, double radius) {
  Eigen::Matrix3d Ic = Eigen::Matrix3d::Zero();
  Ic(0, 0) = m * radius * radius / 2.0;
  Ic(1, 1) = Ic(2, 2) = m * length * length / 12.0;
  return rbd::SpatialInertiaTpl<double>::FromCom(m, Eigen::Vector3d(c, 0, 0), Ic);
}

rbd::SpatialInertiaTpl<double> Plus(const rbd::SpatialInertiaTpl<double>& a,
                                    const rbd::SpatialInertiaTpl<double>& b) {
  return {a.m + b.m, a.h + b.h, a.I + b.I};
}

std::string Capsule(double length, double radius, const char* name) {
  return fmt::format(
      "<geom name=\"{}\" type=\"capsule\" fromto=\"0 0 0 {:.17g} 0 0\" size=\"{:.17g}\" "
      "contype=\"1\" conaffinity=\"0\" mass=\"0\"/>",
      name, length, radius);
}

// Obstacles of the collision trials (leg base frame = world): trial 1 none; 2–4 a small block
// just outside the foot's circle (its inner face 3 mm outside, so the 8 mm foot sphere, not the
// tibia inside the circle, strikes it) where the foot descends at the front, passes the lowest
// point and rises at the back; 5–6 a thin bar across the tibia's sweep (at 70% of the tibia from
// the knee, where the tibia is at 35% and 75% of the period; the foot passes beside it). Geoms:
// contype 0, conaffinity 1 (only the leg's geoms touch them).
std::string Obstacles(const HexapodLegOptions& o, int trial) {
  const double cx = o.circle_centre[0], cy = o.circle_centre[1], cz = o.circle_centre[2];
  const double r = o.circle_diameter / 2.0;
  const double pi = std::numbers::pi;
  if (trial >= 2 && trial <= 4) {
    const double a = trial == 2 ? -0.35 : trial == 3 ? -pi / 2 - 0.3 : -pi / 2 - 0.9;
    return fmt::format(
        "    <geom name=\"obstacle\" type=\"box\" pos=\"{:.17g} {:.17g} {:.17g}\" size=\"0.005 "
        "0.02 "
        "0.005\" contype=\"0\" conaffinity=\"1\"/>\n",
        cx + (r + 0.008) * std::cos(a), cy, cz + (r + 0.008) * std::sin(a));
  }
  if (trial == 5 || trial == 6) {
    const double phase = trial == 5 ? 0.35 : 0.75;
    const double a = pi / 2 - 2 * pi * phase;
    const Eigen::Vector3d foot(cx + r * std::cos(a), cy, cz + r * std::sin(a));
    Eigen::Vector3d q;
    if (!HexapodLegIk(o, foot, &q)) throw Error("hexapod: the circle leaves the workspace");
    const double c1 = std::cos(q(0)), s1 = std::sin(q(0));
    const double along = 0.7 * o.geometry.length[2];
    const double rk = o.geometry.length[0] + o.geometry.length[1] * std::cos(q(1)) +
                      along * std::cos(q(1) + q(2));
    const double zk = -o.geometry.length[1] * std::sin(q(1)) - along * std::sin(q(1) + q(2));
    return fmt::format(
        "    <geom name=\"obstacle\" type=\"capsule\" fromto=\"{:.17g} {:.17g} {:.17g} {:.17g} "
        "{:.17g} {:.17g}\" size=\"0.003\" contype=\"0\" conaffinity=\"1\"/>\n",
        rk * c1 + 0.03 * s1, rk * s1 - 0.03 * c1, zk, rk * c1 - 0.03 * s1, rk * s1 + 0.03 * c1, zk);
  }
  return "";
}

double Wrap(double x) { return std::remainder(x, 2.0 * std::numbers::pi); }

}  // namespace

const std::vector<std::string>& HexapodLegPresets() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const PresetInfo& p : kPresets) v.emplace_back(p.name);
    return v;
  }();
  return names;
}

const char* HexapodLegPresetToString(HexapodLegPreset preset) { return InfoOf(preset).name; }

HexapodLegPreset StringToHexapodLegPreset(std::string_view name) {
  for (const PresetInfo& p : kPresets) {
    if (name == p.name) return p.preset;
  }
  throw Error(fmt::format("unknown hexapod preset '{}', expected one of: {}", name,
                          fmt::join(HexapodLegPresets(), ", ")));
}

int HexapodLegPresetSize(HexapodLegPreset preset) { return InfoOf(preset).size; }

void HexapodLegOptions::ApplyPreset() {
  HexapodLegModification& m = modification;
  m = HexapodLegModification();
  // Table 3: halved(t) −12 g on the tibia (the distal part removed: taken at 3/4 of the tibia),
  // weight(t)/(f) +31 g (at the middle of the link), loosen(t) a free tibia link, rubber bands
  // on the tibia and/or femur joints (stiffness chosen: 0.25 Nm/rad, about 15% of the servo's
  // stall torque over the workspace).
  switch (preset) {
    case HexapodLegPreset::kHalvedTibia:
      m.tibia_added_mass = -0.012;
      m.tibia_mass_lever = 0.75 * geometry.length[2];
      break;
    case HexapodLegPreset::kWeightTibia:
      m.tibia_added_mass = 0.031;
      m.tibia_mass_lever = 0.5 * geometry.length[2];
      break;
    case HexapodLegPreset::kWeightFemur:
      m.femur_added_mass = 0.031;
      m.femur_mass_lever = 0.5 * geometry.length[1];
      break;
    case HexapodLegPreset::kLoosenTibia:
      m.loosen_tibia = true;
      break;
    case HexapodLegPreset::kRubberTibia:
      m.rubber_stiffness[2] = 0.25;
      break;
    case HexapodLegPreset::kRubberFemur:
      m.rubber_stiffness[1] = 0.25;
      break;
    case HexapodLegPreset::kRubberFemurTibia:
      m.rubber_stiffness[2] = 0.25;
      m.rubber_stiffness[1] = 0.25;
      break;
    case HexapodLegPreset::kVanilla:
    case HexapodLegPreset::kCollision:
      break;
  }
}

void HexapodLegOptions::Bind(Keys* keys) {
  std::vector<std::pair<std::string, HexapodLegPreset>> names;
  for (const PresetInfo& p : kPresets) names.emplace_back(p.name, p.preset);
  keys->Choice("preset", &preset, names,
               "Table 3's dataset; sets the modification keys below, which may then be changed");
  if (keys->reading()) ApplyPreset();
  for (int i = 0; i < 3; ++i) {
    const std::string j = kLegJoints[i];
    keys->Positive("leg." + j + "_length", &geometry.length[static_cast<size_t>(i)],
                   "link length [m] (Table 1)");
    keys->Double("leg." + j + "_com", &geometry.com[static_cast<size_t>(i)],
                 "centre of mass along the link [m] (Table 1)");
    keys->Positive("leg." + j + "_mass", &geometry.mass[static_cast<size_t>(i)],
                   "link mass [kg] (Table 1)");
  }
  keys->Positive("leg.rod_radius", &geometry.rod_radius, "rod radius for I_xx [m]");
  keys->Positive("servo.rotor_inertia", &servo.rotor_inertia, "J [kg m²] (Table 2)");
  keys->Double("servo.rotor_damping", &servo.rotor_damping, "B [N m s] (Table 2)", 0.0);
  keys->Double("servo.static_friction", &servo.static_friction,
               "F [N m] rotor side (Table 2; = (k/R_a) v_min, v_min = 0.5 V)", 0.0);
  keys->Positive("servo.gear_ratio", &servo.gear_ratio, "R (Table 2, 1/254)");
  keys->Positive("servo.torque_constant", &servo.torque_constant,
                 "K [N m/A] and back-EMF [V s/rad] (Table 2)");
  keys->Positive("servo.resistance", &servo.resistance, "R_a [Ω] (datasheet)");
  keys->Positive("servo.max_voltage", &servo.max_voltage, "supply voltage [V]");
  keys->Positive("servo.kp", &servo.kp, "P gain k_P [V/rad]");
  keys->Double("servo.resolution", &servo.resolution, "position resolution [rad] (300°/1024)", 0.0);
  HexapodLegModification& m = modification;
  keys->Double("modification.tibia_added_mass", &m.tibia_added_mass,
               "point mass added to the tibia [kg] (weight_t +0.031, halved_t −0.012)", -0.05, 1.0);
  keys->Double("modification.tibia_mass_lever", &m.tibia_mass_lever,
               "its distance from the tibia joint [m]", 0.0, 1.0);
  keys->Double("modification.femur_added_mass", &m.femur_added_mass,
               "point mass added to the femur [kg] (weight_f +0.031)", -0.1, 1.0);
  keys->Double("modification.femur_mass_lever", &m.femur_mass_lever,
               "its distance from the femur joint [m]", 0.0, 1.0);
  keys->Bool("modification.loosen_tibia", &m.loosen_tibia,
             "tibia link free, its servo unloaded (loosen_t)");
  keys->Double("modification.loose_damping", &m.loose_damping,
               "damping of the loose tibia joint [Nm s/rad]", 0.0);
  for (int i = 1; i < 3; ++i) {
    const std::string j = kLegJoints[i];
    keys->Double("modification." + j + "_rubber", &m.rubber_stiffness[static_cast<size_t>(i)],
                 "rubber band stiffness [Nm/rad] (rubber_*: 0.25)", 0.0);
    keys->Double("modification." + j + "_rubber_rest", &m.rubber_rest[static_cast<size_t>(i)],
                 "angle where the band is slack [rad] (outside the workspace: it always pulls)");
  }
  keys->Positive("path.step", &step, "largest Cartesian step of the foot path [m] (0.4 mm)");
  keys->Positive("path.command_rate", &command_rate, "path steps commanded per second [Hz]");
  keys->Int("recordings.samples", &samples,
            "rows of the recording; 0: Table 3's size of the preset (collision: per trial)", 0,
            100000000);
  keys->Positive("recordings.log_rate", &log_rate, "logging rate [Hz] (100)");
  keys->Positive("recordings.control_rate", &control_rate,
                 "servo controller and MuJoCo step rate [Hz] (1000)");
  keys->Int("collision.trials", &trials, "trials T1..Tn (T1 free, T2-T4 foot, T5-T6 tibia)", 1, 6);
  keys->Positive("collision.diameter", &circle_diameter, "foot circle diameter [m] (0.10)");
  keys->Positive("collision.period", &circle_period, "circle period [s] (1, 100 points)");
  keys->Seed("recordings.seed", &seed, "seed of the random targets");
  output.Bind(keys);
}

bool HexapodLegOptions::IsValid(std::string* error) const {
  if (control_rate < log_rate || std::fmod(control_rate, log_rate) != 0.0) {
    *error = "recordings.control_rate must be a multiple of recordings.log_rate";
    return false;
  }
  for (size_t i = 0; i < 3; ++i) {
    if (!(target_min[i] <= target_max[i])) {
      *error = "the target ranges are empty";
      return false;
    }
  }
  return true;
}

rbd::Model HexapodLegModel(const HexapodLegOptions& o) {
  const HexapodLegGeometry& g = o.geometry;
  std::vector<rbd::Body> bodies(3);
  const Eigen::Vector3d axes[3] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                   Eigen::Vector3d::UnitY()};
  for (int i = 0; i < 3; ++i) {
    rbd::Body& b = bodies[static_cast<size_t>(i)];
    const auto k = static_cast<size_t>(i);
    b.joint_name = kLegJoints[i];
    b.link_name = std::string(kLegJoints[i]) + "_link";
    b.type = rbd::JointType::kRevolute;
    b.axis = axes[i];
    b.placement.p = Eigen::Vector3d(i == 0 ? 0.0 : g.length[k - 1], 0, 0);
    b.inertia = Rod(g.mass[k], g.com[k], g.length[k], g.rod_radius);
    b.limits = {o.joint_min[k], o.joint_max[k], 6.2, 1.5};
  }
  const HexapodLegModification& m = o.modification;
  auto point = [](double mass, double lever) {
    return rbd::SpatialInertiaTpl<double>::FromCom(mass, Eigen::Vector3d(lever, 0, 0),
                                                   Eigen::Matrix3d::Zero());
  };
  bodies[1].inertia = Plus(bodies[1].inertia, point(m.femur_added_mass, m.femur_mass_lever));
  bodies[2].inertia = Plus(bodies[2].inertia, point(m.tibia_added_mass, m.tibia_mass_lever));
  rbd::PoseTpl<double> tip;
  tip.p = Eigen::Vector3d(g.length[2], 0, 0);
  return {std::move(bodies),      Eigen::Vector3d(0, 0, -9.81), tip, "leg_base", "foot",
          "hexapod leg (Table 1)"};
}

std::string HexapodLegMjcf(const HexapodLegOptions& o, int trial) {
  const rbd::Model model = HexapodLegModel(o);
  const AX12Servo& s = o.servo;
  const HexapodLegModification& m = o.modification;
  MjcfOptions mj;
  mj.model_name = "hexapod_leg";
  mj.timestep = 1.0 / o.control_rate;
  mj.armature.assign(3, s.Armature());
  mj.damping.assign(3, s.Damping());
  mj.frictionloss.assign(3, s.FrictionLoss());
  mj.stiffness = {0.0, m.rubber_stiffness[1], m.rubber_stiffness[2]};
  mj.springref = {0.0, m.rubber_rest[1], m.rubber_rest[2]};
  mj.motors = true;
  const double radius = 0.008;
  mj.body_geoms = {Capsule(o.geometry.length[0], radius, "coxa_geom"),
                   Capsule(o.geometry.length[1], radius, "femur_geom"),
                   Capsule(o.geometry.length[2], 0.006, "tibia_geom") +
                       fmt::format("<geom name=\"foot\" type=\"sphere\" pos=\"{:.17g} 0 0\" "
                                   "size=\"0.008\" contype=\"1\" conaffinity=\"0\" mass=\"0\"/>",
                                   o.geometry.length[2])};
  if (m.loosen_tibia) {
    // The tibia link turns freely; its servo's output (horn) is a separate, nearly massless body
    // on the femur with the servo's rotor inertia, damping and friction.
    mj.armature[2] = 0.0;
    mj.damping[2] = m.loose_damping;
    mj.frictionloss[2] = 0.0;
    mj.motor_joints = {true, true, false};
    mj.body_geoms[1] += fmt::format(
        "<body name=\"tibia_servo_horn\" pos=\"{:.17g} 0 0\"><inertial pos=\"0 0 0\" "
        "mass=\"1e-4\" diaginertia=\"1e-9 1e-9 1e-9\"/><joint name=\"tibia_servo\" "
        "type=\"hinge\" axis=\"0 1 0\" armature=\"{:.17g}\" damping=\"{:.17g}\" "
        "frictionloss=\"{:.17g}\" limited=\"false\"/></body>",
        o.geometry.length[1], s.Armature(), s.Damping(), s.FrictionLoss());
    mj.actuator_extra =
        "    <motor name=\"tibia_servo_motor\" joint=\"tibia_servo\" gear=\"1\"/>\n";
  }
  mj.worldbody_extra = Obstacles(o, trial);
  return MjcfFromModel(model, mj);
}

Eigen::Vector3d HexapodLegFoot(const HexapodLegOptions& o, const Eigen::Vector3d& q) {
  const auto& L = o.geometry.length;
  const double r = L[0] + L[1] * std::cos(q(1)) + L[2] * std::cos(q(1) + q(2));
  const double z = -L[1] * std::sin(q(1)) - L[2] * std::sin(q(1) + q(2));
  return {r * std::cos(q(0)), r * std::sin(q(0)), z};
}

bool HexapodLegIk(const HexapodLegOptions& o, const Eigen::Vector3d& foot, Eigen::Vector3d* q) {
  const auto& L = o.geometry.length;
  const double q1 = std::atan2(foot.y(), foot.x());
  const double r = std::hypot(foot.x(), foot.y()) - L[0];
  const double zd = -foot.z();
  const double c3 = (r * r + zd * zd - L[1] * L[1] - L[2] * L[2]) / (2.0 * L[1] * L[2]);
  if (c3 < -1.0 || c3 > 1.0) return false;
  const double q3 = std::acos(c3);  // knee folded downwards
  const double q2 = std::atan2(zd, r) - std::atan2(L[2] * std::sin(q3), L[1] + L[2] * std::cos(q3));
  *q = Eigen::Vector3d(q1, Wrap(q2), q3);
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<size_t>(i);
    if ((*q)(i) < o.joint_min[k] || (*q)(i) > o.joint_max[k]) return false;
  }
  return true;
}

namespace {

// Runs one recording in MuJoCo: `command(t, &theta_des)` gives the servo commands; logs `rows`
// samples after a settling time at the first command.
struct LegRun {
  Eigen::MatrixXd log;
  double simulated = 0.0;
  int contacts = 0;               // control steps with a leg–obstacle contact
  int first_contact_row = -1;     // log row of the first contact
  double link_minus_servo = 0.0;  // RMS of the tibia link's angle minus its servo's (loosen_t)
  std::string first_contact_geom;
};

// The qpos/dof addresses of the servos' joints (the horn for a loose tibia) and of the link
// joints, and the servos' actuators.
struct LegIndices {
  int servo_qpos[3], servo_dof[3], link_qpos[3], actuator[3];
};

LegIndices FindLegIndices(const mjModel* m, bool loosen_tibia) {
  LegIndices ix;
  for (int i = 0; i < 3; ++i) {
    const int id = mj_name2id(m, mjOBJ_JOINT, kLegJoints[i]);
    ix.link_qpos[i] = ix.servo_qpos[i] = m->jnt_qposadr[id];
    ix.servo_dof[i] = m->jnt_dofadr[id];
  }
  ix.actuator[0] = mj_name2id(m, mjOBJ_ACTUATOR, "coxa_motor");
  ix.actuator[1] = mj_name2id(m, mjOBJ_ACTUATOR, "femur_motor");
  ix.actuator[2] = mj_name2id(m, mjOBJ_ACTUATOR, "tibia_motor");
  if (loosen_tibia) {
    const int id = mj_name2id(m, mjOBJ_JOINT, "tibia_servo");
    ix.servo_qpos[2] = m->jnt_qposadr[id];
    ix.servo_dof[2] = m->jnt_dofadr[id];
    ix.actuator[2] = mj_name2id(m, mjOBJ_ACTUATOR, "tibia_servo_motor");
  }
  return ix;
}

// The leg's geom in the current contacts (foot before tibia before the others).
std::string FirstContactGeom(const mjModel* m, const mjData* d) {
  std::string best;
  for (int c = 0; c < d->ncon; ++c) {
    for (int g : {d->contact[c].geom1, d->contact[c].geom2}) {
      const char* name = mj_id2name(m, mjOBJ_GEOM, g);
      const std::string n = name != nullptr ? name : "";
      if (n == "obstacle") continue;
      const std::string short_name = n == "foot" ? "foot" : n.substr(0, n.find('_'));
      if (best.empty() || short_name == "foot" || (short_name == "tibia" && best != "foot")) {
        best = short_name;
      }
    }
  }
  return best;
}

template <typename Command>
LegRun RunLeg(const HexapodLegOptions& o, int trial, int rows, double settle, Command command,
              const ProgressCallback& progress, const std::string& label, double done0,
              double share) {
  MujocoSim sim(HexapodLegMjcf(o, trial));
  mjModel* m = sim.model();
  mjData* d = sim.data();
  const AX12Servo& s = o.servo;
  const LegIndices ix = FindLegIndices(m, o.modification.loosen_tibia);
  const int* servo_qpos = ix.servo_qpos;
  const int* servo_dof = ix.servo_dof;
  const int* link_qpos = ix.link_qpos;
  const int* actuator = ix.actuator;
  Eigen::Vector3d des;
  command(0.0, &des);
  for (int i = 0; i < 3; ++i) {
    d->qpos[servo_qpos[i]] = des(i);
    d->qpos[link_qpos[i]] = des(i);
    d->qvel[servo_dof[i]] = 0.0;
  }
  mj_forward(m, d);
  const int per_log = static_cast<int>(std::lround(o.control_rate / o.log_rate));
  const int settle_steps = static_cast<int>(std::lround(settle * o.control_rate));
  const double dt = 1.0 / o.control_rate;
  LegRun run;
  run.log.resize(rows, 10);
  const std::int64_t total = settle_steps + static_cast<std::int64_t>(rows) * per_log;
  for (std::int64_t step = 0; step < total; ++step) {
    const std::int64_t logged = step - settle_steps;
    const double t = logged >= 0 ? static_cast<double>(logged) * dt : 0.0;
    command(t, &des);
    Eigen::Vector3d measured;
    for (int i = 0; i < 3; ++i) measured(i) = Quantize(d->qpos[servo_qpos[i]], s.resolution);
    if (logged >= 0 && logged % per_log == 0) {
      const auto row = static_cast<Eigen::Index>(logged / per_log);
      // target_theta_* repeats θ_real: `dynid train` keeps inputs and outputs apart, and the
      // study predicts θ_real from past θ_real (and θ_des).
      const double slack = d->qpos[link_qpos[2]] - d->qpos[servo_qpos[2]];
      run.link_minus_servo += slack * slack;
      run.log.row(row) << t, des(0), des(1), des(2), measured(0), measured(1), measured(2),
          measured(0), measured(1), measured(2);
    }
    for (int i = 0; i < 3; ++i) {
      const double v = std::clamp(s.kp * (des(i) - measured(i)), -s.max_voltage, s.max_voltage);
      d->ctrl[actuator[i]] = s.TorquePerVolt() * v;
    }
    if (o.modification.loosen_tibia) d->ctrl[mj_name2id(m, mjOBJ_ACTUATOR, "tibia_motor")] = 0.0;
    mj_step(m, d);
    if (d->warning[mjWARN_BADQACC].number > 0) {
      throw Error(fmt::format("MuJoCo: unstable simulation at t = {} s ({})", t, label));
    }
    if (logged >= 0 && d->ncon > 0) {
      ++run.contacts;
      if (run.first_contact_row < 0) {
        run.first_contact_row = static_cast<int>(logged / per_log);
        run.first_contact_geom = FirstContactGeom(m, d);
      }
    }
    if (progress && step % 20000 == 0) {
      progress(done0 + share * static_cast<double>(step) / static_cast<double>(total), label);
    }
  }
  run.simulated = static_cast<double>(total) * dt;
  run.link_minus_servo = std::sqrt(run.link_minus_servo / rows);
  return run;
}

const std::vector<std::string>& HexapodLegColumns() {
  static const std::vector<std::string> columns = {"t",
                                                   "theta_des_coxa",
                                                   "theta_des_femur",
                                                   "theta_des_tibia",
                                                   "theta_real_coxa",
                                                   "theta_real_femur",
                                                   "theta_real_tibia",
                                                   "target_theta_coxa",
                                                   "target_theta_femur",
                                                   "target_theta_tibia"};
  return columns;
}

// Preset "collision": the foot commanded around a circle, one trial per obstacle setting.
void RunCollisionTrials(const HexapodLegOptions& o, int rows, const ProgressCallback& progress,
                        HexapodLegResult* result, nlohmann::json* runs) {
  const std::vector<std::string>& columns = HexapodLegColumns();
  const double log_dt = 1.0 / o.log_rate;
  const double radius = o.circle_diameter / 2.0;
  for (int trial = 1; trial <= o.trials; ++trial) {
    // 100 points per period, each commanded for period/100.
    auto command = [&](double t, Eigen::Vector3d* des) {
      const double k = std::floor(t / o.circle_period * 100.0 + 1e-9);
      const double a = std::numbers::pi / 2 - 2 * std::numbers::pi * k / 100.0;
      const Eigen::Vector3d foot(o.circle_centre[0] + radius * std::cos(a), o.circle_centre[1],
                                 o.circle_centre[2] + radius * std::sin(a));
      if (!HexapodLegIk(o, foot, des)) throw Error("hexapod: the circle leaves the workspace");
    };
    const LegRun run =
        RunLeg(o, trial, rows, 0.5, command, progress, fmt::format("collision T{}", trial),
               static_cast<double>(trial - 1) / o.trials, 1.0 / o.trials);
    result->dataset.trajectories.push_back(
        MakeTrajectory(fmt::format("collision_T{}", trial), log_dt, columns, run.log));
    result->simulated_seconds += run.simulated;
    runs->push_back({{"name", fmt::format("collision_T{}", trial)},
                     {"obstacle", trial == 1   ? "none"
                                  : trial <= 4 ? "block (foot)"
                                               : "bar (tibia)"},
                     {"contact_steps", run.contacts},
                     {"first_contact_row", run.first_contact_row},
                     {"first_contact_geom", run.first_contact_geom}});
  }
}

// The other presets: random targets joined by straight foot paths in steps ≤ `step`, one step
// per command period.
void RunRandomTargets(const HexapodLegOptions& o, int rows, const ProgressCallback& progress,
                      HexapodLegResult* result, nlohmann::json* runs) {
  const std::vector<std::string>& columns = HexapodLegColumns();
  const double log_dt = 1.0 / o.log_rate;
  Random rng(o.seed);
  std::vector<Eigen::Vector3d> path;  // joint commands, generated ahead as needed
  Eigen::Vector3d foot_now;
  int targets = 0, rejected = 0;
  auto draw_target = [&]() {
    Eigen::Vector3d qt;
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<size_t>(i);
      qt(i) = rng.Uniform(o.target_min[k], o.target_max[k]);
    }
    return HexapodLegFoot(o, qt);
  };
  foot_now = draw_target();
  Eigen::Vector3d q0;
  HexapodLegIk(o, foot_now, &q0);
  path.push_back(q0);
  auto extend = [&]() {
    while (true) {
      const Eigen::Vector3d target = draw_target();
      const double distance = (target - foot_now).norm();
      const int n = std::max(1, static_cast<int>(std::ceil(distance / o.step)));
      std::vector<Eigen::Vector3d> segment;
      bool ok = true;
      for (int k = 1; k <= n && ok; ++k) {
        Eigen::Vector3d q;
        ok = HexapodLegIk(o, foot_now + (target - foot_now) * (static_cast<double>(k) / n), &q);
        segment.push_back(q);
      }
      if (!ok) {
        ++rejected;
        continue;
      }
      path.insert(path.end(), segment.begin(), segment.end());
      foot_now = target;
      ++targets;
      return;
    }
  };
  auto command = [&](double t, Eigen::Vector3d* des) {
    // (+1e-9: t is a multiple of the control step, and k·dt·rate may round just below k·…)
    const auto k = static_cast<size_t>(std::floor(t * o.command_rate + 1e-9));
    while (k >= path.size()) extend();
    *des = path[k];
  };
  const std::string name = HexapodLegPresetToString(o.preset);
  const LegRun run = RunLeg(o, 0, rows, 0.5, command, progress, name, 0.0, 1.0);
  result->dataset.trajectories.push_back(MakeTrajectory(name, log_dt, columns, run.log));
  result->simulated_seconds += run.simulated;
  runs->push_back({{"name", name},
                   {"targets", targets},
                   {"rejected_targets", rejected},
                   {"tibia_link_minus_servo_rms", run.link_minus_servo},
                   {"path_steps", path.size()}});
}

nlohmann::json HexapodLegTruth(const HexapodLegOptions& o, const nlohmann::json& runs) {
  const rbd::Model model = HexapodLegModel(o);
  const AX12Servo& s = o.servo;
  const HexapodLegModification& m = o.modification;
  nlohmann::json inertial = nlohmann::json::object();
  const Eigen::VectorXd pi = model.InertialParameters();
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 10; ++k) {
      inertial[std::string(kLegJoints[i]) + "." + rbd::kInertialParameterSuffixes[k]] =
          pi(10 * i + k);
    }
  }
  return {{"robot", "hexapod_leg"},
          {"preset", HexapodLegPresetToString(o.preset)},
          {"engine",
           fmt::format("MuJoCo {} (mj_step, Euler, {:g} s)", mj_version(), 1.0 / o.control_rate)},
          {"geometry",
           {{"length", o.geometry.length},
            {"com", o.geometry.com},
            {"mass", o.geometry.mass},
            {"rod_radius", o.geometry.rod_radius}}},
          {"inertial_parameters", inertial},
          {"servo",
           {{"rotor_inertia", s.rotor_inertia},
            {"rotor_damping", s.rotor_damping},
            {"static_friction", s.static_friction},
            {"gear_ratio", s.gear_ratio},
            {"torque_constant", s.torque_constant},
            {"resistance", s.resistance},
            {"max_voltage", s.max_voltage},
            {"kp", s.kp},
            {"resolution", s.resolution},
            {"output_armature", s.Armature()},
            {"output_damping", s.Damping()},
            {"output_friction", s.FrictionLoss()},
            {"output_torque_per_volt", s.TorquePerVolt()}}},
          {"modification",
           {{"tibia_added_mass", m.tibia_added_mass},
            {"tibia_mass_lever", m.tibia_mass_lever},
            {"femur_added_mass", m.femur_added_mass},
            {"femur_mass_lever", m.femur_mass_lever},
            {"loosen_tibia", m.loosen_tibia},
            {"loose_damping", m.loose_damping},
            {"rubber_stiffness", m.rubber_stiffness},
            {"rubber_rest", m.rubber_rest}}},
          {"path", {{"step", o.step}, {"command_rate", o.command_rate}}},
          {"recordings", runs},
          {"log_rate", o.log_rate},
          {"control_rate", o.control_rate},
          {"seed", o.seed}};
}

}  // namespace

HexapodLegResult SimulateHexapodLeg(const HexapodLegOptions& options,
                                    const ProgressCallback& progress) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const HexapodLegOptions& o = options;
  const int rows = o.samples > 0 ? o.samples : HexapodLegPresetSize(o.preset);
  HexapodLegResult result;
  nlohmann::json runs = nlohmann::json::array();
  if (o.preset == HexapodLegPreset::kCollision) {
    RunCollisionTrials(o, rows, progress, &result, &runs);
  } else {
    RunRandomTargets(o, rows, progress, &result, &runs);
  }
  if (progress) progress(1.0, HexapodLegPresetToString(o.preset));
  result.truth = HexapodLegTruth(o, runs);
  return result;
}

}  // namespace dynid::sim
