#include "dynid/sim/elastic_baxter.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <numbers>

#include "dynid/core/error.h"
#include "dynid/data/columns.h"
#include "dynid/data/filters.h"
#include "dynid/data/reader.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/parameter_file.h"
#include "dynid/rbd/regressor.h"
#include "dynid/rbd/urdf.h"
#include "dynid/runtime/json.h"
#include "dynid/runtime/models.h"

namespace dynid::sim {

const std::vector<std::pair<std::string, FeedforwardKind>>& FeedforwardKindNames() {
  static const std::vector<std::pair<std::string, FeedforwardKind>> names = {
      {"none", FeedforwardKind::kNone},
      {"rbd", FeedforwardKind::kRbd},
      {"model", FeedforwardKind::kModel}};
  return names;
}

const std::vector<std::pair<std::string, PathSet>>& PathSetNames() {
  static const std::vector<std::pair<std::string, PathSet>> names = {
      {"table1", PathSet::kTable1},         {"test", PathSet::kTest},
      {"recordings", PathSet::kRecordings}, {"helix", PathSet::kHelix},
      {"spiral", PathSet::kSpiral},         {"circle_xy", PathSet::kCircleXy},
      {"circle_xz", PathSet::kCircleXz},    {"square", PathSet::kSquare},
      {"random", PathSet::kRandom}};
  return names;
}

namespace {

template <typename Enum>
std::string NameOf(const std::vector<std::pair<std::string, Enum>>& names, Enum value) {
  for (const auto& [name, e] : names) {
    if (e == value) return name;
  }
  throw Error(fmt::format("elastic Baxter: no name for enum value {}", static_cast<int>(value)));
}

}  // namespace

std::string ToString(FeedforwardKind kind) { return NameOf(FeedforwardKindNames(), kind); }
std::string ToString(PathSet set) { return NameOf(PathSetNames(), set); }

namespace {

constexpr int kJoints = 7;
const char* const kShortNames[kJoints] = {"s0", "s1", "e0", "e1", "w0", "w1", "w2"};

// ξ and the joint armature of the simulated arm, identified from the 12 real training recordings
// with the URDF's inertias fixed (least squares per joint of the commanded torque minus the
// URDF's RNEA torque on q̈ (armature), tanh(q̇/0.02), q̇, 1 and, on s1, q; armature, f_c, f_v ≥ 0):
// experiments/baxter_sim/tune_from_real.py, whose output docs/simulate.md shows. Unbounded, the
// fit wants −0.32 and −0.18 kg m² about s0 and s1 (the URDF's inertia there exceeds what the
// commanded torques show), which makes M(q) + diag(a) indefinite in some postures. No motor
// inertia appears in the commanded torques (Baxter's SEA torque loop hides it), hence the inner
// spring-torque loop of ElasticArm.
const std::vector<double> kArmature = {0, 0, 0.02216, 0, 0.0009589, 0, 0.003756};
const std::vector<double> kCoulomb = {0.1522, 0.6338, 0.2677, 0.01064, 0.07934, 0.01456, 0.06675};
const std::vector<double> kViscous = {0, 0.1461, 0, 0, 0.0004678, 0.007891, 0.002978};
const std::vector<double> kSpring = {0, 24.05, 0, 0, 0, 0, 0};
const std::vector<double> kOffset = {-0.4817, 37.15, -0.6641, 0.5091, 0.06191, 0.3104, -0.1767};

// The posture the inverse kinematics leans towards in the arm's null space: the mean joint
// positions of the 12 real training recordings (so the simulated arm holds its elbow and wrist as
// the real one did on these paths).
const double kRest[kJoints] = {-0.774, -0.804, -0.051, 1.854, 0.055, 0.536, -0.091};

std::string DefaultUrdf() {
  // getenv: read while the options are built, before any worker thread starts; nothing in
  // dynid sets the environment.
  // NOLINTNEXTLINE(concurrency-mt-unsafe)
  const char* shared = std::getenv("DYNID_SHARED_DIR");
  return (std::filesystem::path(shared != nullptr ? shared : "../shared") / "robots" / "baxter" /
          "baxter.urdf")
      .string();
}

using Vec = Eigen::VectorXd;

// Cartesian position of the hand at time t for one named path.
struct CartesianPath {
  std::string name;
  double duration = 60.0;
  std::function<Eigen::Vector3d(double)> x;
};

Eigen::Vector3d Helix(double t, double T, double r, double Tz) {
  return {r * std::sin(2 * std::numbers::pi * t / T) + 0.56,
          r * std::cos(2 * std::numbers::pi * t / T) + 0.06,
          -0.22 * std::cos(2 * std::numbers::pi * t / Tz) + 0.18};
}

std::string Num(double v) {
  std::string s = fmt::format("{:g}", v);
  std::replace(s.begin(), s.end(), '.', '_');
  return s;
}

// The released files' names: sin_XYZ_<Tz>s_T<T>_Tz_<Tz/T>T_r<r cm>_ang_vel_torq.
std::string HelixName(double T, double r, double Tz) {
  return fmt::format("sin_XYZ_{}s_T{}_Tz_{}T_r{}_ang_vel_torq", Num(Tz), Num(T), Num(Tz / T),
                     Num(std::round(r * 100)));
}

// Random point-to-point: minimum-jerk moves between targets in a box in front of the arm.
CartesianPath RandomPath(double duration, std::uint64_t seed) {
  auto targets = std::make_shared<std::vector<std::array<double, 4>>>();  // t_end, x, y, z
  Random rng(seed);
  double t = 0.0;
  Eigen::Vector3d at(0.56, 0.2, 0.18);
  targets->push_back({0.0, at.x(), at.y(), at.z()});
  while (t < duration) {
    const double move = rng.Uniform(1.0, 2.5), dwell = rng.Uniform(0.0, 0.5);
    at = Eigen::Vector3d(rng.Uniform(0.45, 0.78), rng.Uniform(-0.08, 0.32),
                         rng.Uniform(-0.02, 0.35));
    t += move;
    targets->push_back({t, at.x(), at.y(), at.z()});
    t += dwell;
    targets->push_back({t, at.x(), at.y(), at.z()});
  }
  CartesianPath p{"Random_ang_vel_torq", duration, nullptr};
  p.x = [targets](double time) {
    const auto& v = *targets;
    size_t k = 1;
    while (k + 1 < v.size() && v[k][0] < time) ++k;
    const auto& a = v[k - 1];
    const auto& b = v[k];
    const double span = b[0] - a[0];
    const double u = span > 0 ? std::clamp((time - a[0]) / span, 0.0, 1.0) : 1.0;
    const double s = u * u * u * (10 + u * (-15 + 6 * u));
    return Eigen::Vector3d(a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]),
                           a[3] + s * (b[3] - a[3]));
  };
  return p;
}

CartesianPath Square(double side_period, double duration) {
  // Side 0.3 m in XY at z = 0.18, centred at (0.56, 0.06), one side per `side_period`.
  CartesianPath p{"square", duration, nullptr};
  p.x = [side_period](double t) {
    const double h = 0.15;
    const double u = std::fmod(t / side_period, 4.0);
    const int side = static_cast<int>(u);
    const double f = u - side;
    const double c[5][2] = {{h, h}, {h, -h}, {-h, -h}, {-h, h}, {h, h}};
    return Eigen::Vector3d(0.56 + c[side][0] + f * (c[side + 1][0] - c[side][0]),
                           0.06 + c[side][1] + f * (c[side + 1][1] - c[side][1]), 0.18);
  };
  return p;
}

std::vector<CartesianPath> CartesianPaths(const ElasticBaxterOptions& o) {
  std::vector<CartesianPath> out;
  auto helix = [&](double T, double r, double Tz, double duration) {
    CartesianPath p{HelixName(T, r, Tz), duration, nullptr};
    p.x = [T, r, Tz](double t) { return Helix(t, T, r, Tz); };
    return p;
  };
  auto spiral = [&](double T, double r, double Tz) {
    CartesianPath p{fmt::format("spiral_XYZ_{}s_T{}_r{}_ang_vel_torq", Num(Tz), Num(T),
                                Num(std::round(r * 100))),
                    8 * Tz, nullptr};
    p.x = [T, r, Tz](double t) {
      const double rt = r - 0.01 / Tz * t;
      return Eigen::Vector3d(rt * std::sin(2 * std::numbers::pi * t / T) + 0.56,
                             rt * std::cos(2 * std::numbers::pi * t / T) + 0.06,
                             -0.22 * std::cos(2 * std::numbers::pi * t / Tz) + 0.18);
    };
    return p;
  };
  auto circle = [&](bool xz, double T, double r, double duration) {
    CartesianPath p{xz ? "circle_xz" : "circle_xy", duration, nullptr};
    p.x = [xz, T, r](double t) {
      const double a = 2 * std::numbers::pi * t / T;
      return xz ? Eigen::Vector3d(r * std::sin(a) + 0.56, 0.06 + 0.1, r * std::cos(a) + 0.18)
                : Eigen::Vector3d(r * std::sin(a) + 0.56, r * std::cos(a) + 0.06, 0.18);
    };
    return p;
  };
  if (o.paths == PathSet::kTable1) {
    // The released helices (Table 1's helical rows, as the 11 files of the public repository
    // name them), the three spirals of Table 1 and the random point-to-point set.
    const double helices[][3] = {{2.5, 0.15, 10}, {2.5, 0.18, 10},   {2.0, 0.10, 10},
                                 {2.0, 0.05, 10}, {2.5, 0.15, 12.5}, {2.0, 0.10, 12},
                                 {2.0, 0.05, 12}, {2.5, 0.15, 15},   {2.5, 0.18, 15},
                                 {2.0, 0.10, 8},  {2.0, 0.05, 8}};
    for (const auto& h : helices) out.push_back(helix(h[0], h[1], h[2], o.duration));
    for (double Tz : {10.0, 12.5, 15.0}) out.push_back(spiral(2.5, 0.18, Tz));
    out.push_back(RandomPath(o.random_duration, o.seed));
  } else if (o.paths == PathSet::kTest) {
    out.push_back(circle(false, o.period, 0.15, o.duration));
    out.push_back(circle(true, o.period, 0.15, o.duration));
    out.push_back(helix(2.0, 0.12, 9.0, o.duration));
    out.back().name = "helix";
    out.push_back(Square(o.period, o.duration));
  } else if (o.paths == PathSet::kHelix) {
    out.push_back(helix(o.period, o.radius, o.period_z, o.duration));
  } else if (o.paths == PathSet::kSpiral) {
    out.push_back(spiral(o.period, o.radius, o.period_z));
  } else if (o.paths == PathSet::kCircleXy || o.paths == PathSet::kCircleXz) {
    out.push_back(circle(o.paths == PathSet::kCircleXz, o.period, o.radius, o.duration));
  } else if (o.paths == PathSet::kSquare) {
    out.push_back(Square(o.period, o.duration));
  } else if (o.paths == PathSet::kRandom) {
    out.push_back(RandomPath(o.duration, o.seed));
  }
  return out;
}

// Damped least-squares inverse kinematics of the hand position, leaning towards kRest in the
// null space; starts from q.
bool SolveIk(const rbd::Model& model, rbd::Data& data, const Eigen::Vector3d& target, Vec* q,
             int iterations, bool settle_posture = false) {
  const Vec lower = model.LowerLimits(), upper = model.UpperLimits();
  Eigen::Matrix<double, 3, Eigen::Dynamic> J(3, model.nq());
  for (int it = 0; it < iterations; ++it) {
    const rbd::PoseTpl<double>& tip = rbd::ForwardKinematics(model, data, *q);
    const Eigen::Vector3d e = target - tip.p;
    for (int i = 0; i < model.nq(); ++i) {
      const rbd::PoseTpl<double>& pose = data.oMi[static_cast<size_t>(i)];  // body i in the base
      J.col(i) = (pose.R * model.body(i).axis).cross(tip.p - pose.p);
    }
    const Eigen::Matrix3d JJt = J * J.transpose() + 1e-9 * Eigen::Matrix3d::Identity();
    const Eigen::MatrixXd Jp = J.transpose() * JJt.inverse();
    Vec rest(model.nq());
    for (int i = 0; i < model.nq(); ++i) rest(i) = kRest[i] - (*q)(i);
    Vec dq = Jp * e + 0.1 * (Eigen::MatrixXd::Identity(model.nq(), model.nq()) - Jp * J) * rest;
    const double n = dq.norm();
    if (n > 0.2) dq *= 0.2 / n;
    *q = (*q + dq).cwiseMax(lower).cwiseMin(upper);
    if (e.norm() < 1e-6 && !settle_posture) return true;
  }
  return (target - rbd::ForwardKinematics(model, data, *q).p).norm() < 1e-4;
}

JointPath FromCartesian(const rbd::Model& model, const CartesianPath& c, double dt) {
  rbd::Data data(model);
  const auto rows = static_cast<Eigen::Index>(std::floor(c.duration / dt)) + 1;
  JointPath p;
  p.name = c.name;
  p.dt = dt;
  p.q.resize(rows, model.nq());
  Vec q(model.nq());
  for (int i = 0; i < model.nq(); ++i) q(i) = kRest[i];
  for (Eigen::Index k = 0; k < rows; ++k) {
    const double t = static_cast<double>(k) * dt;
    // The first point converges in the null space too (no jump of the posture at the start).
    if (!SolveIk(model, data, c.x(t), &q, k == 0 ? 3000 : 50, k == 0)) {
      const Eigen::Vector3d x = c.x(t);
      throw Error(
          fmt::format("path '{}': the hand position ({:.3f}, {:.3f}, {:.3f}) at t = {:.3f} s "
                      "is out of reach",
                      c.name, x.x(), x.y(), x.z(), t));
    }
    p.q.row(k) = q.transpose();
  }
  p.qd.resize(rows, model.nq());
  for (Eigen::Index k = 0; k < rows; ++k) {
    const Eigen::Index a = std::max<Eigen::Index>(k - 1, 0),
                       b = std::min<Eigen::Index>(k + 1, rows - 1);
    p.qd.row(k) = (p.q.row(b) - p.q.row(a)) / (static_cast<double>(b - a) * dt);
  }
  return p;
}

// Desired joint paths from recordings (ang_*, vel_* at their rate), Hermite-interpolated onto
// the controller's rate.
std::vector<JointPath> FromRecordings(const ElasticBaxterOptions& o, const rbd::Model& model,
                                      double dt) {
  data::ReadOptions ro;
  ro.on_bad_row = data::OnBadRow::kSkip;
  ro.threads = 1;
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(o.recordings_dir)) {
    for (const std::string& g : o.recordings_files) {
      if (data::GlobMatch(g, entry.path().filename().string())) {
        files.push_back(entry.path().string());
        break;
      }
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    throw Error(
        fmt::format("paths.recordings_dir '{}' holds no file matching paths.recordings_files",
                    o.recordings_dir));
  }
  const data::Dataset d = data::ReadDataset(files, ro, nullptr);
  std::vector<JointPath> out;
  const std::vector<std::string> joints = model.JointNames();
  for (const data::Trajectory& t : d.trajectories) {
    const double src_dt = t.dt > 0 ? t.dt : 0.01;
    const Eigen::Index n = t.rows();
    const double duration = static_cast<double>(n - 1) * src_dt;
    JointPath p;
    p.name = std::filesystem::path(t.name).stem().string();
    p.dt = dt;
    const auto rows = static_cast<Eigen::Index>(std::floor(duration / dt)) + 1;
    p.q.resize(rows, model.nq());
    p.qd.resize(rows, model.nq());
    // The recorded velocities disagree with the positions' differences (RMS 0.05 rad/s on s0,
    // about half of e0's motion), so the path comes from the positions alone: low-passed
    // (zero-phase 2nd-order Butterworth at recordings_filter_hz), tangents by central
    // differences, cubic Hermite interpolation, q̇_d its derivative.
    Eigen::MatrixXd q(n, model.nq());
    for (int j = 0; j < model.nq(); ++j)
      q.col(j) = t.Column("ang_" + joints[static_cast<size_t>(j)]);
    if (o.recordings_filter_hz > 0.0) {
      q = data::FiltFilt(data::ButterworthLowPass2(o.recordings_filter_hz, 1.0 / src_dt), q);
    }
    const Eigen::MatrixXd v = data::CentralDifference(q, src_dt);
    for (int j = 0; j < model.nq(); ++j) {
      for (Eigen::Index k = 0; k < rows; ++k) {
        const double x = static_cast<double>(k) * dt / src_dt;
        const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(x), n - 2);
        const double s = x - static_cast<double>(i), h = src_dt;
        const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
        const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
        p.q(k, j) = h00 * q(i, j) + h10 * h * v(i, j) + h01 * q(i + 1, j) + h11 * h * v(i + 1, j);
        const double d00 = (6 * s * s - 6 * s) / h, d10 = 3 * s * s - 4 * s + 1;
        const double d01 = (-6 * s * s + 6 * s) / h, d11 = 3 * s * s - 2 * s;
        p.qd(k, j) = d00 * q(i, j) + d10 * v(i, j) + d01 * q(i + 1, j) + d11 * v(i + 1, j);
      }
    }
    out.push_back(std::move(p));
  }
  return out;
}

// The elastic arm's integrator state and one step of it.
struct ArmState {
  Vec q, qd, theta, thetad;
};

class ElasticArm {
 public:
  ElasticArm(const ElasticBaxterOptions& o, const rbd::Model& model)
      : o_(o), model_(model), data_(model), n_(model.nq()) {
    const ElasticBaxterActuators& a = o.actuators;
    K_ = Eigen::Map<const Vec>(a.stiffness.data(), n_);
    D_ = Eigen::Map<const Vec>(a.spring_damping.data(), n_);
    B_ = Eigen::Map<const Vec>(a.motor_inertia.data(), n_);
    fc_ = Eigen::Map<const Vec>(a.coulomb.data(), n_);
    fv_ = Eigen::Map<const Vec>(a.viscous.data(), n_);
    k_ = Eigen::Map<const Vec>(a.spring.data(), n_);
    c_ = Eigen::Map<const Vec>(a.offset.data(), n_);
    arm_ = Eigen::Map<const Vec>(a.armature.data(), n_);
    // Inner loop: with the link held, B/K τ̈_s + D_f/K τ̇_s + (1 + K_f) τ_s = (1 + K_f) τ_c, so
    // ω² = K (1 + K_f)/B and 2ζω = D_f/B.
    const double w = 2.0 * std::numbers::pi * a.torque_bandwidth;
    Kf_.resize(n_);
    Df_.resize(n_);
    for (int j = 0; j < n_; ++j) {
      Kf_(j) = a.torque_loop ? std::max(0.0, B_(j) * w * w / K_(j) - 1.0) : 0.0;
      Df_(j) = a.torque_loop ? 2.0 * a.torque_damping_ratio * w * B_(j) : 0.0;
    }
  }

  // Symplectic Euler step of length h with commanded motor torques tau_c; `locked` joints are
  // held (q̇ = q̈ = 0). Friction and spring damping act implicitly on the link velocity. The
  // 7 × 7 system is solved with fixed-size matrices (no allocation per step).
  void Step(ArmState* x, const Vec& tau_c, double h, const std::vector<bool>& locked) {
    using Mat7 = Eigen::Matrix<double, kJoints, kJoints>;
    using Vec7 = Eigen::Matrix<double, kJoints, 1>;
    Mat7 A = rbd::MassMatrix(model_, data_, x->q);
    const Vec& nle = rbd::NonLinearEffects(model_, data_, x->q, x->qd);
    const double eps = o_.actuators.sign_epsilon;
    Vec7 rhs, tau_s;
    for (int j = 0; j < kJoints; ++j) {
      tau_s(j) = K_(j) * (x->theta(j) - x->q(j)) + D_(j) * (x->thetad(j) - x->qd(j));
      const double th = std::tanh(x->qd(j) / eps);
      const double xi = fc_(j) * th + fv_(j) * x->qd(j) + k_(j) * x->q(j) + c_(j);
      const double slope = fc_(j) * (1 - th * th) / eps + fv_(j) + D_(j);
      rhs(j) = tau_s(j) - nle(j) - xi;
      A(j, j) += arm_(j) + h * slope;
    }
    const bool any_locked = !locked.empty();
    if (any_locked) {
      for (int j = 0; j < kJoints; ++j) {
        if (locked[static_cast<size_t>(j)]) {
          A.row(j).setZero();
          A.col(j).setZero();
          A(j, j) = 1.0;
          rhs(j) = 0.0;
        }
      }
    }
    llt_.compute(A);
    if (llt_.info() != Eigen::Success) {
      throw Error("elastic Baxter: M(q) + diag(joints.armature) is not positive definite");
    }
    const Vec7 qdd = llt_.solve(rhs);
    for (int j = 0; j < kJoints; ++j) {
      x->qd(j) += h * qdd(j);
      if (any_locked && locked[static_cast<size_t>(j)]) x->qd(j) = 0.0;
      const double tau_m =
          tau_c(j) + Kf_(j) * (tau_c(j) - tau_s(j)) - Df_(j) * (x->thetad(j) - x->qd(j));
      x->thetad(j) += h * (tau_m - tau_s(j)) / B_(j);
      x->q(j) += h * x->qd(j);
      x->theta(j) += h * x->thetad(j);
    }
  }

  // The motor positions that hold the arm at rest at q under gravity (springs deflected by
  // g + ξ).
  Vec RestingMotor(const Vec& q) {
    const Vec& g = rbd::GravityTorque(model_, data_, q);
    Vec theta = q;
    for (int j = 0; j < n_; ++j) theta(j) += (g(j) + k_(j) * q(j) + c_(j)) / K_(j);
    return theta;
  }

  const Vec& Gravity(const Vec& q) { return rbd::GravityTorque(model_, data_, q); }
  rbd::Data& data() { return data_; }

 private:
  const ElasticBaxterOptions& o_;
  const rbd::Model& model_;
  rbd::Data data_;
  int n_;
  Vec K_, D_, B_, fc_, fv_, k_, c_, arm_, Kf_, Df_;
  Eigen::LLT<Eigen::Matrix<double, kJoints, kJoints>> llt_;
};

void CheckPerJoint(const std::vector<double>& v, const char* key) {
  if (v.size() != static_cast<size_t>(kJoints)) {
    throw Error(
        fmt::format("key '{}' needs 7 entries (s0 s1 e0 e1 w0 w1 w2), got {}", key, v.size()));
  }
}

// The controller's feedforward (ElasticBaxterController::feedforward; the study's Section 3.5):
// τ_ff at control sample k of a desired path.
class Feedforward {
 public:
  Feedforward(const ElasticBaxterOptions& o, const rbd::Model& model)
      : kind_(o.controller.feedforward), model_(model), data_(model) {
    if (kind_ != FeedforwardKind::kModel) return;
    md_ = runtime::ReadModelJson(o.controller.model);
    if (md_.configuration != runtime::Configuration::kNid) {
      throw Error(
          fmt::format("controller.model {}: a {} model needs τ_RBD inputs; the "
                      "feedforward runs NID models (q, q̇ inputs only)",
                      o.controller.model, runtime::NameOf(md_.configuration)));
    }
    const std::vector<std::string> joints = model.JointNames();
    for (const std::string& c : md_.input_columns) {
      int found = -1, which = -1;
      for (size_t j = 0; j < joints.size(); ++j) {
        if (c == "ang_" + joints[j]) found = static_cast<int>(j), which = 0;
        if (c == "vel_" + joints[j]) found = static_cast<int>(j), which = 1;
      }
      if (found < 0) {
        throw Error(
            fmt::format("controller.model {}: input '{}' is not an ang_/vel_ column of "
                        "the arm's joints",
                        o.controller.model, c));
      }
      inputs_.emplace_back(which, found);
    }
    for (const std::string& c : md_.output_columns) {
      int found = -1;
      for (size_t j = 0; j < joints.size(); ++j) {
        if (c == "torq_" + joints[j]) found = static_cast<int>(j);
      }
      if (found < 0) {
        throw Error(
            fmt::format("controller.model {}: output '{}' is not a torq_ column of the "
                        "arm's joints",
                        o.controller.model, c));
      }
      outputs_.push_back(found);
    }
    stride_ = static_cast<int>(std::lround(o.controller.model_dt * o.controller.rate));
    if (stride_ < 1 || std::abs(stride_ - o.controller.model_dt * o.controller.rate) > 1e-6) {
      throw Error(
          fmt::format("controller.model_dt = {} s must be a multiple of the control "
                      "period 1/{} s",
                      o.controller.model_dt, o.controller.rate));
    }
    net_ = std::make_unique<runtime::AnyModel>(md_);
    window_.assign(static_cast<size_t>(md_.window()) * static_cast<size_t>(md_.num_inputs), 0.0f);
    out_.assign(static_cast<size_t>(md_.num_outputs), 0.0f);
  }
  bool active() const { return kind_ != FeedforwardKind::kNone; }

  // τ_ff at sample k of `p`; samples beyond the path's ends repeat its first / last.
  void Compute(const JointPath& p, Eigen::Index k, Vec* tau) {
    const Eigen::Index last = p.q.rows() - 1;
    if (kind_ == FeedforwardKind::kRbd) {
      const Eigen::Index a = std::max<Eigen::Index>(k - 1, 0), b = std::min(k + 1, last);
      const Vec qdd = b > a ? Vec((p.qd.row(b) - p.qd.row(a)).transpose() / ((b - a) * p.dt))
                            : Vec::Zero(p.qd.cols());
      *tau = rbd::Rnea(model_, data_, p.q.row(k).transpose(), p.qd.row(k).transpose(), qdd);
      return;
    }
    const int n_in = md_.num_inputs;
    for (int i = 0; i < md_.window(); ++i) {
      const Eigen::Index r = std::clamp<Eigen::Index>(
          k + static_cast<Eigen::Index>(i - md_.target_index()) * stride_, 0, last);
      for (int c = 0; c < n_in; ++c) {
        const auto [which, joint] = inputs_[static_cast<size_t>(c)];
        window_[static_cast<size_t>(i) * static_cast<size_t>(n_in) + static_cast<size_t>(c)] =
            static_cast<float>(which == 0 ? p.q(r, joint) : p.qd(r, joint));
      }
    }
    net_->PredictWindow(window_.data(), out_.data());
    tau->setZero(p.q.cols());
    for (size_t o = 0; o < outputs_.size(); ++o) (*tau)(outputs_[o]) = out_[o];
  }

 private:
  FeedforwardKind kind_;
  const rbd::Model& model_;
  rbd::Data data_;
  runtime::ModelData md_;
  std::unique_ptr<runtime::AnyModel> net_;
  std::vector<std::pair<int, int>> inputs_;  // per model input: (0 = q, 1 = q̇), joint
  std::vector<int> outputs_;                 // per model output: joint
  int stride_ = 1;
  std::vector<float> window_, out_;
};

}  // namespace

ElasticBaxterOptions::ElasticBaxterOptions() {
  actuators.armature = kArmature;
  actuators.coulomb = kCoulomb;
  actuators.viscous = kViscous;
  actuators.spring = kSpring;
  actuators.offset = kOffset;
}

namespace {

// [robot]: the model and the plant parameters.
void BindRobot(Keys* keys, ElasticBaxterOptions* o) {
  keys->Path("robot.urdf", &o->urdf,
             "Baxter URDF; \"\": ${DYNID_SHARED_DIR}/robots/baxter/baxter.urdf");
  keys->Path("robot.plant_parameters", &o->plant_parameters,
             "the plant as identified: a `dynid identify` [output] params file whose inertials "
             "replace the URDF's in the arm (not in the controller) and whose fc, fv, k, offset "
             "are ξ (joints.* then unset); \"\": none");
  keys->String("robot.base", &o->base, "base link (the paths' frame)");
  keys->String("robot.tip", &o->tip, "hand link the paths move");
}

// [actuators] (the SEAs) and [joints] (ξ, unless the plant parameters hold it).
void BindActuatorsAndJoints(Keys* keys, ElasticBaxterOptions* o) {
  ElasticBaxterActuators& a = o->actuators;
  keys->Doubles("actuators.stiffness", &a.stiffness, "SEA spring K per joint [Nm/rad]", 1e-3);
  keys->Doubles("actuators.spring_damping", &a.spring_damping, "SEA damping D [Nm s/rad]", 0.0);
  keys->Doubles("actuators.motor_inertia", &a.motor_inertia, "motor inertia B, link side [kg m²]",
                1e-9);
  keys->Positive("actuators.torque_bandwidth", &a.torque_bandwidth,
                 "bandwidth of the SEA's inner spring-torque loop [Hz]");
  keys->Positive("actuators.torque_damping_ratio", &a.torque_damping_ratio,
                 "damping ratio of that loop");
  keys->Bool("actuators.torque_loop", &a.torque_loop,
             "close the inner spring-torque loop (false: the motor gets τ_c itself)");
  keys->Doubles(
      "joints.armature", &a.armature,
      "inertia added about each joint axis [kg m²] (identified; negative: the URDF's is larger)");
  keys->Doubles("joints.coulomb", &a.coulomb, "f_c [Nm] of ξ (identified from the real recordings)",
                0.0);
  keys->Doubles("joints.viscous", &a.viscous, "f_v [Nm s/rad] of ξ (identified)");
  keys->Doubles("joints.spring", &a.spring, "k [Nm/rad] of ξ: s1's passive spring (identified)");
  keys->Doubles("joints.offset", &a.offset, "c [Nm] of ξ (identified)");
  keys->Positive("joints.sign_epsilon", &a.sign_epsilon, "ε [rad/s] of tanh(q̇/ε)");
  if (keys->reading() && !o->plant_parameters.empty()) {
    for (const char* key : {"joints.armature", "joints.coulomb", "joints.viscous", "joints.spring",
                            "joints.offset"}) {
      if (keys->Has(key)) {
        keys->Fail(key, "cannot be set with robot.plant_parameters (the file holds ξ)");
      }
    }
  }
}

// [controller]: PID, gravity compensation and feedforward.
void BindController(Keys* keys, ElasticBaxterOptions* o) {
  ElasticBaxterController& c = o->controller;
  keys->Doubles("controller.kp", &c.kp, "K_p [Nm/rad]", 0.0);
  keys->Doubles("controller.ki", &c.ki, "K_i [Nm/(rad s)]", 0.0);
  keys->Doubles("controller.kd", &c.kd, "K_d [Nm s/rad]", 0.0);
  keys->Positive("controller.rate", &c.rate, "PID rate [Hz] (the study's 500)");
  keys->Bool("controller.gravity_compensation", &c.gravity_compensation, "+ g_URDF(q)");
  keys->Choice("controller.feedforward", &c.feedforward, FeedforwardKindNames(),
               "feedforward torque: none (PID + gravity compensation), rbd (RNEA of the URDF on "
               "the desired path) or model (controller.model on windows of the desired path)");
  keys->Path("controller.model", &c.model,
             "`dynid export --format json` file of a learned inverse dynamics model (ang_/vel_ "
             "inputs), for controller.feedforward = \"model\"");
  keys->Positive("controller.model_dt", &c.model_dt,
                 "sampling period the model was trained at [s] (its window's spacing)");
  keys->Double("controller.pd_off_start", &c.pd_off_start,
               "the feedback off from this time [s] (Fig. 9E)", 0.0);
  keys->Double("controller.pd_off_duration", &c.pd_off_duration,
               "for this long [s] (Fig. 9E: 0.5; 0: never off)", 0.0);
  keys->Bool("controller.spring_compensation", &c.spring_compensation,
             "+ k q + c of the joints' ξ (s1's passive spring and the offsets)");
}

// [paths]: the desired paths.
void BindPaths(Keys* keys, ElasticBaxterOptions* o) {
  keys->Choice("paths.set", &o->paths, PathSetNames(), "desired paths");
  keys->Positive("paths.period", &o->period,
                 "T: xy period of a helix/spiral/circle, side time of the square [s]");
  keys->Positive("paths.radius", &o->radius, "r [m]");
  keys->Positive("paths.period_z", &o->period_z, "T_z [s]");
  keys->Positive("paths.duration", &o->duration, "length of each helix/circle/square path [s]");
  keys->Positive("paths.random_duration", &o->random_duration, "random point-to-point path [s]");
  keys->Double("paths.recordings_filter_hz", &o->recordings_filter_hz,
               "low-pass of the recorded positions before they become the path [Hz] (0: none)",
               0.0);
  keys->Path(
      "paths.recordings_dir", &o->recordings_dir,
      "paths.set = \"recordings\": folder of recordings whose ang_*/vel_* are the desired paths");
  if (keys->reading()) {
    std::vector<std::string>* files = &o->recordings_files;
    std::string joined;
    for (const std::string& f : *files) joined += (joined.empty() ? "" : ",") + f;
    keys->String("paths.recordings_files", &joined, "comma-separated globs in recordings_dir");
    files->clear();
    size_t at = 0;
    while (at <= joined.size()) {
      const size_t comma = joined.find(',', at);
      const std::string part =
          joined.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
      if (!part.empty()) files->push_back(part);
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
  } else {
    std::string joined = "*_ang_vel_torq.csv";
    keys->String("paths.recordings_files", &joined, "comma-separated globs in recordings_dir");
  }
}

// [lock] and [recordings].
void BindLockAndRecordings(Keys* keys, ElasticBaxterOptions* o) {
  keys->String("lock.joint", &o->lock_joint,
               R"(lock this joint (or "all") during the lock (Fig. 9); "": none)");
  keys->Double("lock.start", &o->lock_start, "lock start [s]", 0.0);
  keys->Double("lock.duration", &o->lock_duration, "lock length [s] (Fig. 9: 0.25)", 0.0);
  keys->Positive("recordings.internal_rate", &o->internal_rate, "integration rate [Hz]");
  keys->Positive("recordings.log_rate", &o->log_rate,
                 "logged rate [Hz]: 500 (the controller's) or 100 (decimated, as released)");
  keys->Seed("recordings.seed", &o->seed, "seed of the random point-to-point path");
}

}  // namespace

void ElasticBaxterOptions::Bind(Keys* keys) {
  BindRobot(keys, this);
  BindActuatorsAndJoints(keys, this);
  BindController(keys, this);
  BindPaths(keys, this);
  BindLockAndRecordings(keys, this);
  output.Bind(keys);
}

bool ElasticBaxterOptions::IsValid(std::string* error) const {
  const double per_control = internal_rate / controller.rate, per_log = controller.rate / log_rate;
  if (std::abs(per_control - std::round(per_control)) > 1e-9 || per_control < 1 ||
      std::abs(per_log - std::round(per_log)) > 1e-9 || per_log < 1) {
    *error =
        "recordings.internal_rate must be a multiple of controller.rate, and controller.rate "
        "of recordings.log_rate";
    return false;
  }
  if (controller.feedforward == FeedforwardKind::kModel && controller.model.empty()) {
    *error = "controller.feedforward = \"model\" needs controller.model (a dynid export JSON)";
    return false;
  }
  if (paths == PathSet::kRecordings && recordings_dir.empty()) {
    *error = "paths.set = \"recordings\" needs paths.recordings_dir";
    return false;
  }
  return true;
}

rbd::Model LoadElasticBaxter(const ElasticBaxterOptions& o) {
  return rbd::LoadUrdfChain(o.urdf.empty() ? DefaultUrdf() : o.urdf, o.base, o.tip);
}

std::vector<JointPath> ElasticBaxterPaths(const ElasticBaxterOptions& o, const rbd::Model& model) {
  const double dt = 1.0 / o.controller.rate;
  if (o.paths == PathSet::kRecordings) return FromRecordings(o, model, dt);
  std::vector<JointPath> out;
  for (const CartesianPath& c : CartesianPaths(o)) out.push_back(FromCartesian(model, c, dt));
  return out;
}

rbd::Model LoadPlantParameters(const ElasticBaxterOptions& o, const rbd::Model& model,
                               ElasticBaxterOptions* resolved) {
  *resolved = o;
  const std::string& path = o.plant_parameters;
  if (!std::filesystem::is_regular_file(path)) {
    throw Error("key 'robot.plant_parameters': cannot read " + path);
  }
  const rbd::ParameterFile file = rbd::ReadParameterFile(path);
  const std::vector<std::string> joints = model.JointNames();
  std::map<std::string, double> values;
  for (const auto& [name, v] : file.values) {
    const size_t dot = name.rfind('.');
    const std::string joint = dot == std::string::npos ? "" : name.substr(0, dot);
    if (std::find(joints.begin(), joints.end(), joint) == joints.end()) {
      throw Error(fmt::format("{}: parameter '{}' is not of the chain's joints ({} … {})", path,
                              name, joints.front(), joints.back()));
    }
    const std::string suffix = name.substr(dot + 1);
    if (suffix == "fs") {
      throw Error(
          fmt::format("{}: parameter '{}': Stribeck friction is not simulated", path, name));
    }
    const bool inertial = std::find(std::begin(rbd::kInertialParameterSuffixes),
                                    std::end(rbd::kInertialParameterSuffixes),
                                    suffix) != std::end(rbd::kInertialParameterSuffixes);
    if (!inertial && suffix != "fc" && suffix != "fv" && suffix != "k" && suffix != "offset") {
      throw Error(fmt::format("{}: unknown parameter '{}'", path, name));
    }
    values[name] = v;
  }
  Eigen::VectorXd pi = model.InertialParameters();
  ElasticBaxterActuators& a = resolved->actuators;
  a.armature.assign(joints.size(), 0.0);
  std::vector<double>* xi[4] = {&a.coulomb, &a.viscous, &a.spring, &a.offset};
  const char* xi_suffix[4] = {"fc", "fv", "k", "offset"};
  for (std::vector<double>* v : xi) v->assign(joints.size(), 0.0);
  for (size_t j = 0; j < joints.size(); ++j) {
    for (int i = 0; i < 10; ++i) {
      const std::string name = joints[j] + "." + rbd::kInertialParameterSuffixes[i];
      const auto it = values.find(name);
      if (it == values.end()) throw Error(fmt::format("{}: no parameter '{}'", path, name));
      pi(static_cast<Eigen::Index>(10 * j) + i) = it->second;
    }
    for (int k = 0; k < 4; ++k) {
      const auto it = values.find(joints[j] + "." + xi_suffix[k]);
      if (it != values.end()) (*xi[k])[j] = it->second;
    }
  }
  return model.WithInertialParameters(pi);
}

ElasticBaxterResult SimulateElasticBaxter(const ElasticBaxterOptions& o,
                                          const ProgressCallback& progress) {
  std::string error;
  if (!o.IsValid(&error)) throw Error(error);
  const rbd::Model model = LoadElasticBaxter(o);
  if (o.plant_parameters.empty()) {
    return SimulateElasticBaxterPaths(o, model, ElasticBaxterPaths(o, model), progress);
  }
  ElasticBaxterOptions resolved;
  const rbd::Model plant = LoadPlantParameters(o, model, &resolved);
  return SimulateElasticBaxterPaths(resolved, model, ElasticBaxterPaths(resolved, model), progress,
                                    &plant);
}

namespace {

// The joints lock.joint names ("all", a URDF name or s0..w2).
std::vector<bool> LockMask(const ElasticBaxterOptions& o, const std::vector<std::string>& joints) {
  const int n = kJoints;
  std::vector<bool> lock_mask(static_cast<size_t>(n), false);
  if (!o.lock_joint.empty()) {
    for (int j = 0; j < n; ++j) {
      if (o.lock_joint == "all" || joints[static_cast<size_t>(j)] == o.lock_joint ||
          o.lock_joint == kShortNames[j]) {
        lock_mask[static_cast<size_t>(j)] = true;
      }
    }
    if (std::none_of(lock_mask.begin(), lock_mask.end(), [](bool b) { return b; })) {
      throw Error(fmt::format("key 'lock.joint': no joint '{}' (s0..w2, left_s0..left_w2, all)",
                              o.lock_joint));
    }
  }
  return lock_mask;
}

// What Table 4 and Fig. 9C report of one path, summed after its first second (the start from
// rest at a moving reference): the hand's tracking error (URDF kinematics of q against q_d), how
// much of the command the feedback carries, and the joints' errors.
struct PathTracking {
  double hand_error_sum = 0.0, hand_error_max = 0.0, feedback_ss = 0.0, command_ss = 0.0;
  std::int64_t tracked = 0;
  Vec joint_error_sum = Vec::Zero(kJoints);
  std::vector<double> worst = std::vector<double>(kJoints, 0.0);  // max |e| outside the lock
};

// One run over the paths: the elastic arm, the controller (on the URDF's model) and the
// feedforward.
class ElasticBaxterRun {
 public:
  ElasticBaxterRun(const ElasticBaxterOptions& o, const rbd::Model& model, const rbd::Model* plant)
      : o_(o),
        model_(model),
        kp_(Eigen::Map<const Vec>(o.controller.kp.data(), kJoints)),
        ki_(Eigen::Map<const Vec>(o.controller.ki.data(), kJoints)),
        kd_(Eigen::Map<const Vec>(o.controller.kd.data(), kJoints)),
        substeps_(static_cast<int>(std::lround(o.internal_rate / o.controller.rate))),
        per_log_(static_cast<int>(std::lround(o.controller.rate / o.log_rate))),
        h_(1.0 / o.internal_rate),
        lock_mask_(LockMask(o, model.JointNames())),
        arm_(o, plant != nullptr ? *plant : model),
        controller_data_(model),
        feedforward_(o, model) {}

  // Simulates path p from rest on it: the log (ang_, vel_, torq_ every per_log control steps)
  // and the tracking sums. `done` counts the control steps of every path for the progress.
  Eigen::MatrixXd SimulatePath(const JointPath& p, PathTracking* tracking, double* done,
                               double total, const ProgressCallback& progress) {
    const int n = kJoints;
    const ElasticBaxterController& ctl = o_.controller;
    ArmState x{p.q.row(0).transpose(), Vec::Zero(n), Vec::Zero(n), Vec::Zero(n)};
    x.theta = arm_.RestingMotor(x.q);
    Vec integral = Vec::Zero(n);
    const Eigen::Index rows = (p.q.rows() - 1) / per_log_ + 1;
    Eigen::MatrixXd log(rows, 3 * n);
    const std::vector<bool> none;
    Vec tau_ff = Vec::Zero(n);
    for (Eigen::Index k = 0; k < p.q.rows(); ++k) {
      const double t = static_cast<double>(k) * p.dt;
      const Vec e = p.q.row(k).transpose() - x.q;
      const Vec ed = p.qd.row(k).transpose() - x.qd;
      const bool feedback_off = ctl.pd_off_duration > 0.0 && t >= ctl.pd_off_start &&
                                t < ctl.pd_off_start + ctl.pd_off_duration;
      double feedback_sq = 0.0;
      const Vec tau_c =
          ControlTorque(p, k, x, e, ed, feedback_off, &integral, &tau_ff, &feedback_sq);
      if (k % per_log_ == 0) {
        const Eigen::Index r = k / per_log_;
        log.row(r).segment(0, n) = x.q.transpose();
        log.row(r).segment(n, n) = x.qd.transpose();
        log.row(r).segment(2 * Eigen::Index{n}, n) = tau_c.transpose();
      }
      const bool locked =
          !o_.lock_joint.empty() && t >= o_.lock_start && t < o_.lock_start + o_.lock_duration;
      if (!locked && t >= 1.0) {
        for (int j = 0; j < n; ++j) {
          tracking->worst[static_cast<size_t>(j)] =
              std::max(tracking->worst[static_cast<size_t>(j)], std::abs(e(j)));
        }
      }
      if (t >= 1.0) Track(p, k, x, e, tau_c, feedback_sq, tracking);
      for (int s = 0; s < substeps_; ++s) arm_.Step(&x, tau_c, h_, locked ? lock_mask_ : none);
      if (!x.q.allFinite()) {
        throw Error(
            fmt::format("path '{}': the simulation diverged at t = {:.3f} s (stiffer springs or "
                        "higher gains need a higher recordings.internal_rate)",
                        p.name, t));
      }
      *done += 1.0;
      if (progress && k % 5000 == 0) progress(*done / total, p.name);
    }
    return log;
  }

 private:
  // τ_c = K_p e + K_i ∫e + K_d ė (unless the feedback is off), plus the feedforward or the
  // gravity compensation, plus the spring compensation; ‖feedback‖² into *feedback_sq.
  Vec ControlTorque(const JointPath& p, Eigen::Index k, const ArmState& x, const Vec& e,
                    const Vec& ed, bool feedback_off, Vec* integral, Vec* tau_ff,
                    double* feedback_sq) {
    const int n = kJoints;
    Vec tau_c = Vec::Zero(n);
    if (!feedback_off) {
      *integral += p.dt * e;
      tau_c = kp_.cwiseProduct(e) + ki_.cwiseProduct(*integral) + kd_.cwiseProduct(ed);
    }
    *feedback_sq = tau_c.squaredNorm();
    if (feedforward_.active()) {
      feedforward_.Compute(p, k, tau_ff);
      tau_c += *tau_ff;
    } else if (o_.controller.gravity_compensation) {
      tau_c += rbd::GravityTorque(model_, controller_data_, x.q);
    }
    // A learned model was trained on commands that held this compensation already.
    if (o_.controller.spring_compensation && o_.controller.feedforward != FeedforwardKind::kModel) {
      for (int j = 0; j < n; ++j) {
        const auto i = static_cast<size_t>(j);
        tau_c(j) += o_.actuators.spring[i] * x.q(j) + o_.actuators.offset[i];
      }
    }
    return tau_c;
  }

  void Track(const JointPath& p, Eigen::Index k, const ArmState& x, const Vec& e, const Vec& tau_c,
             double feedback_sq, PathTracking* tracking) {
    const Eigen::Vector3d hand = rbd::ForwardKinematics(model_, controller_data_, x.q).p;
    const Eigen::Vector3d wanted =
        rbd::ForwardKinematics(model_, controller_data_, p.q.row(k).transpose()).p;
    const double err = (hand - wanted).norm();
    tracking->hand_error_sum += err;
    tracking->hand_error_max = std::max(tracking->hand_error_max, err);
    tracking->feedback_ss += feedback_sq;
    tracking->command_ss += tau_c.squaredNorm();
    tracking->joint_error_sum += e.cwiseAbs();
    ++tracking->tracked;
  }

  const ElasticBaxterOptions& o_;
  const rbd::Model& model_;
  const Vec kp_, ki_, kd_;
  const int substeps_, per_log_;
  const double h_;
  const std::vector<bool> lock_mask_;
  ElasticArm arm_;
  // The controller's model (g_URDF of the gravity compensation): the URDF, also when the plant
  // is an identified one.
  rbd::Data controller_data_;
  Feedforward feedforward_;
};

nlohmann::json PathRecord(const JointPath& p, Eigen::Index rows, const PathTracking& tracking) {
  const int n = kJoints;
  const double m = static_cast<double>(std::max(tracking.tracked, 1L));
  const Vec joint_mae = tracking.joint_error_sum / m;
  return {{"name", p.name},
          {"samples", rows},
          {"max_tracking_error", tracking.worst},
          {"joint_error_mean", std::vector<double>(joint_mae.data(), joint_mae.data() + n)},
          {"hand_error_mean", tracking.hand_error_sum / m},
          {"hand_error_max", tracking.hand_error_max},
          {"feedback_rms", std::sqrt(tracking.feedback_ss / m)},
          {"command_rms", std::sqrt(tracking.command_ss / m)}};
}

nlohmann::json ElasticBaxterTruth(const ElasticBaxterOptions& o,
                                  const std::vector<std::string>& joints,
                                  const nlohmann::json& recs) {
  const ElasticBaxterActuators& a = o.actuators;
  return {
      {"robot", "elastic_baxter"},
      {"model",
       "(M + diag(a)) q̈ + C q̇ + g + ξ = τ_s = K(θ − q) + D(θ̇ − q̇), B θ̈ = τ_m − τ_s, τ_m = τ_c + "
       "K_f (τ_c − τ_s) − D_f (θ̇ − q̇), "
       "ξ = f_c tanh(q̇/ε) + f_v q̇ + k q + c; τ_c = K_p e + K_i ∫e + K_d ė + g_URDF(q)"},
      {"urdf", o.urdf.empty() ? DefaultUrdf() : o.urdf},
      {"plant_parameters", o.plant_parameters},
      {"base", o.base},
      {"tip", o.tip},
      {"joints", joints},
      {"stiffness", a.stiffness},
      {"spring_damping", a.spring_damping},
      {"motor_inertia", a.motor_inertia},
      {"torque_bandwidth", a.torque_bandwidth},
      {"torque_damping_ratio", a.torque_damping_ratio},
      {"armature", a.armature},
      {"coulomb", a.coulomb},
      {"viscous", a.viscous},
      {"spring", a.spring},
      {"offset", a.offset},
      {"sign_epsilon", a.sign_epsilon},
      {"controller",
       {{"kp", o.controller.kp},
        {"ki", o.controller.ki},
        {"kd", o.controller.kd},
        {"rate", o.controller.rate},
        {"gravity_compensation", o.controller.gravity_compensation},
        {"spring_compensation", o.controller.spring_compensation}}},
      {"paths", ToString(o.paths)},
      {"lock", {{"joint", o.lock_joint}, {"start", o.lock_start}, {"duration", o.lock_duration}}},
      {"internal_rate", o.internal_rate},
      {"log_rate", o.log_rate},
      {"recordings", recs},
      {"seed", o.seed}};
}

}  // namespace

ElasticBaxterResult SimulateElasticBaxterPaths(const ElasticBaxterOptions& o,
                                               const rbd::Model& model,
                                               const std::vector<JointPath>& paths,
                                               const ProgressCallback& progress,
                                               const rbd::Model* plant) {
  for (const std::vector<double>* v :
       {&o.actuators.stiffness, &o.actuators.spring_damping, &o.actuators.motor_inertia,
        &o.actuators.armature, &o.actuators.coulomb, &o.actuators.viscous, &o.actuators.spring,
        &o.actuators.offset, &o.controller.kp, &o.controller.ki, &o.controller.kd}) {
    CheckPerJoint(*v, "actuators/joints/controller");
  }
  if (model.nq() != kJoints)
    throw Error(fmt::format("{}: the chain has {} joints, expected 7", model.source(), model.nq()));
  const int n = kJoints;
  const std::vector<std::string> joints = model.JointNames();
  std::vector<std::string> columns;
  for (const char* prefix : {"ang_", "vel_", "torq_"}) {
    for (const std::string& j : joints) columns.push_back(prefix + j);
  }
  ElasticBaxterRun run(o, model, plant);
  ElasticBaxterResult result;
  result.max_tracking_error.assign(static_cast<size_t>(n), 0.0);
  double total = 0.0, done = 0.0;
  for (const JointPath& p : paths) total += static_cast<double>(p.q.rows());
  nlohmann::json recs = nlohmann::json::array();
  for (const JointPath& p : paths) {
    PathTracking tracking;
    const Eigen::MatrixXd log = run.SimulatePath(p, &tracking, &done, total, progress);
    result.dataset.trajectories.push_back(MakeTrajectory(p.name, 1.0 / o.log_rate, columns, log));
    result.simulated_seconds += static_cast<double>(p.q.rows() - 1) * p.dt;
    // Tracking after the first second (the start from rest at a moving reference).
    for (int j = 0; j < n; ++j) {
      result.max_tracking_error[static_cast<size_t>(j)] =
          std::max(result.max_tracking_error[static_cast<size_t>(j)],
                   tracking.worst[static_cast<size_t>(j)]);
    }
    recs.push_back(PathRecord(p, log.rows(), tracking));
  }
  if (progress) progress(1.0, "done");
  result.truth = ElasticBaxterTruth(o, joints, recs);
  return result;
}

double ElasticBaxterEnergy(const ElasticBaxterOptions& o, const rbd::Model& model, const Vec& q,
                           const Vec& qd, const Vec& theta, const Vec& thetad) {
  rbd::Data data(model);
  double e = rbd::KineticEnergy(model, data, q, qd) + rbd::PotentialEnergy(model, data, q);
  for (int j = 0; j < model.nq(); ++j) {
    e += 0.5 * o.actuators.armature[static_cast<size_t>(j)] * qd(j) * qd(j);
  }
  for (int j = 0; j < model.nq(); ++j) {
    const auto i = static_cast<size_t>(j);
    const double d = theta(j) - q(j);
    e += 0.5 * o.actuators.motor_inertia[i] * thetad(j) * thetad(j) +
         0.5 * o.actuators.stiffness[i] * d * d + 0.5 * o.actuators.spring[i] * q(j) * q(j) +
         o.actuators.offset[i] * q(j);
  }
  return e;
}

double ElasticBaxterFreeEnergyDrift(const ElasticBaxterOptions& o, const rbd::Model& model,
                                    const Vec& q0, const Vec& qd0, double seconds, double h) {
  ElasticBaxterOptions bare = o;  // unforced: no inner torque loop either
  bare.actuators.torque_loop = false;
  ElasticArm arm(bare, model);
  ArmState x{q0, qd0, q0, Vec::Zero(model.nq())};
  const double e0 = ElasticBaxterEnergy(o, model, x.q, x.qd, x.theta, x.thetad);
  double worst = 0.0;
  const Vec zero = Vec::Zero(model.nq());
  const auto steps = static_cast<std::int64_t>(std::lround(seconds / h));
  for (std::int64_t k = 0; k < steps; ++k) {
    arm.Step(&x, zero, h, {});
    worst =
        std::max(worst, std::abs(ElasticBaxterEnergy(o, model, x.q, x.qd, x.theta, x.thetad) - e0));
  }
  return worst;
}

}  // namespace dynid::sim
