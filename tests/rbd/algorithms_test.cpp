#include "dynid/rbd/algorithms.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>

#include "dynid/core/error.h"
#include "dynid/rbd/regressor.h"
#include "rbd_test_util.h"

// GCC 12 sees std::free() on memory from the replaced operator new and warns; they match.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// Counts heap allocations while g_count_allocations is set (Eigen's habit: a test that counts
// heap temporaries). Replaces the global operator new of this test program.
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (g_count_allocations.load()) ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace dynid::rbd {
namespace {

using testing::BaxterLeftArm;
using testing::RandomStates;
using Jet7 = ceres::Jet<double, 7>;

// The planar 2R arm of Spong, Hutchinson & Vidyasagar, Robot Modeling and Control (2006),
// §7.3.1: links of length l_i, COM at l_ci on the link's x axis, inertia I_i about the COM's z
// axis, joints about z, gravity −g along y. Ixx, Iyy are set too: they must not matter.
struct TwoLink {
  double m1 = 1.3, m2 = 0.8, l1 = 0.6, lc1 = 0.25, lc2 = 0.3, I1 = 0.05, I2 = 0.02, g = 9.81;

  Model Build() const {
    std::vector<Body> bodies(2);
    for (int i = 0; i < 2; ++i) {
      bodies[i].joint_name = std::string("j").append(std::to_string(i + 1));
      bodies[i].axis = Eigen::Vector3d::UnitZ();
    }
    bodies[1].placement.p = Eigen::Vector3d(l1, 0, 0);
    bodies[0].inertia = SpatialInertiaTpl<double>::FromCom(
        m1, Eigen::Vector3d(lc1, 0, 0), Eigen::Vector3d(0.11, 0.07, I1).asDiagonal());
    bodies[1].inertia = SpatialInertiaTpl<double>::FromCom(
        m2, Eigen::Vector3d(lc2, 0, 0), Eigen::Vector3d(0.03, 0.09, I2).asDiagonal());
    PoseTpl<double> tip;
    tip.p = Eigen::Vector3d(0.5, 0, 0);
    return Model(bodies, Eigen::Vector3d(0, -g, 0), tip, "base", "tip", "two-link");
  }
  Eigen::Matrix2d M(const Eigen::Vector2d& q) const {
    const double c2 = std::cos(q[1]);
    Eigen::Matrix2d out;
    out(0, 0) = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + I1 + I2;
    out(0, 1) = out(1, 0) = m2 * (lc2 * lc2 + l1 * lc2 * c2) + I2;
    out(1, 1) = m2 * lc2 * lc2 + I2;
    return out;
  }
  // The Christoffel-symbol C of the textbook: h = −m2 l1 lc2 sin q2.
  Eigen::Matrix2d C(const Eigen::Vector2d& q, const Eigen::Vector2d& qd) const {
    const double h = -m2 * l1 * lc2 * std::sin(q[1]);
    Eigen::Matrix2d out;
    out << h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0;
    return out;
  }
  Eigen::Vector2d G(const Eigen::Vector2d& q) const {
    const double c1 = std::cos(q[0]), c12 = std::cos(q[0] + q[1]);
    return {(m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12, m2 * lc2 * g * c12};
  }
};

TEST(AlgorithmsTest, TwoLinkArmMatchesClosedForm) {
  const TwoLink arm;
  const Model model = arm.Build();
  Data data(model);
  RandomStates random(3);
  for (int k = 0; k < 10; ++k) {
    const Eigen::Vector2d q = random.Uniform(2, M_PI), qd = random.Uniform(2, 2.0),
                          qdd = random.Uniform(2, 2.0);
    EXPECT_TRUE(MassMatrix(model, data, q).isApprox(arm.M(q), 1e-13));
    EXPECT_TRUE(CoriolisMatrix(model, data, q, qd).isApprox(arm.C(q, qd), 1e-12));
    EXPECT_TRUE(GravityTorque(model, data, q).isApprox(arm.G(q), 1e-13));
    const Eigen::Vector2d tau = arm.M(q) * qdd + arm.C(q, qd) * qd + arm.G(q);
    EXPECT_TRUE(Rnea(model, data, q, qd, qdd).isApprox(tau, 1e-13));
    // Tip 0.5 m along link 2.
    const Eigen::Vector3d tip(arm.l1 * std::cos(q[0]) + 0.5 * std::cos(q[0] + q[1]),
                              arm.l1 * std::sin(q[0]) + 0.5 * std::sin(q[0] + q[1]), 0.0);
    const PoseTpl<double>& pose = ForwardKinematics(model, data, q);
    EXPECT_TRUE(pose.p.isApprox(tip, 1e-14));
    EXPECT_TRUE(pose.R.isApprox(
        Eigen::AngleAxisd(q[0] + q[1], Eigen::Vector3d::UnitZ()).toRotationMatrix(), 1e-14));
  }
}

TEST(AlgorithmsTest, BaxterMassMatrixIsSymmetricPositiveDefiniteAndEqualsUnitRnea) {
  const Model& model = BaxterLeftArm();
  const Model no_gravity = model.WithGravity(Eigen::Vector3d::Zero());
  Data data(model), unit(no_gravity);
  RandomStates random(17);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(7);
  for (int k = 0; k < 25; ++k) {
    const Eigen::VectorXd q = random.Position(model);
    const Eigen::MatrixXd M = MassMatrix(model, data, q);
    EXPECT_EQ((M - M.transpose()).norm(), 0.0);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    for (int j = 0; j < 7; ++j) {
      const Eigen::VectorXd e = Eigen::VectorXd::Unit(7, j);
      EXPECT_LT((Rnea(no_gravity, unit, q, zero, e) - M.col(j)).norm(), 1e-14);
    }
  }
}

TEST(AlgorithmsTest, BaxterGravityIsTheGradientOfPotentialEnergy) {
  const Model& model = BaxterLeftArm();
  const ModelTpl<Jet7> jet_model = model.cast<Jet7>();
  Data data(model);
  DataTpl<Jet7> jet_data(jet_model);
  RandomStates random(19);
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd q = random.Position(model);
    const Eigen::VectorXd g = GravityTorque(model, data, q);
    // Exact gradient by forward-mode differentiation of U(q) = Σ m_i 9.81 z_com,i.
    VectorXT<Jet7> q_jet(7);
    for (int j = 0; j < 7; ++j) q_jet[j] = Jet7(q[j], j);
    const Jet7 u = PotentialEnergy(jet_model, jet_data, q_jet);
    EXPECT_LT((u.v - g).norm(), 1e-12 * g.norm());
    // And by central differences of U computed from the COM heights.
    Eigen::VectorXd fd(7);
    const double h = 1e-6;
    for (int j = 0; j < 7; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      auto height_energy = [&](const Eigen::VectorXd& x) {
        ForwardKinematics(model, data, x);
        double e = 0.0;
        for (int i = 0; i < 7; ++i) {
          const auto& I = model.body(i).inertia;
          e += 9.81 * I.m * (data.oMi[i].R * I.Com() + data.oMi[i].p).z();
        }
        return e;
      };
      fd[j] = (height_energy(qp) - height_energy(qm)) / (2 * h);
    }
    EXPECT_LT((fd - g).norm(), 1e-7 * g.norm());
  }
}

TEST(AlgorithmsTest, JetDerivativesOfRneaEqualCentralDifferences) {
  const Model& model = BaxterLeftArm();
  const ModelTpl<Jet7> jet_model = model.cast<Jet7>();
  Data data(model);
  DataTpl<Jet7> jet_data(jet_model);
  RandomStates random(23);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(7, 1.5),
                          qdd = random.Uniform(7, 2.0);
    VectorXT<Jet7> q_jet(7), qd_jet(7), qdd_jet(7);
    for (int j = 0; j < 7; ++j) {
      q_jet[j] = Jet7(q[j], j);
      qd_jet[j] = Jet7(qd[j]);
      qdd_jet[j] = Jet7(qdd[j]);
    }
    const VectorXT<Jet7> tau = Rnea(jet_model, jet_data, q_jet, qd_jet, qdd_jet);
    const Eigen::VectorXd tau0 = Rnea(model, data, q, qd, qdd);
    for (int i = 0; i < 7; ++i) EXPECT_NEAR(tau[i].a, tau0[i], 1e-13 * (1 + std::abs(tau0[i])));
    const double h = 1e-6;
    for (int j = 0; j < 7; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      const Eigen::VectorXd tp = Rnea(model, data, qp, qd, qdd);
      const Eigen::VectorXd tm = Rnea(model, data, qm, qd, qdd);
      const Eigen::VectorXd fd = (tp - tm) / (2 * h);
      for (int i = 0; i < 7; ++i) EXPECT_NEAR(tau[i].v[j], fd[i], 1e-7 * (1 + std::abs(fd[i])));
    }
  }
}

TEST(AlgorithmsTest, CoriolisMatrixIsChristoffelConsistent) {
  const Model& model = BaxterLeftArm();
  const ModelTpl<Jet7> jet_model = model.cast<Jet7>();
  Data data(model);
  DataTpl<Jet7> jet_data(jet_model);
  RandomStates random(29);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(7, 1.5);
    // ∂M/∂q_k exactly, by Jets.
    VectorXT<Jet7> q_jet(7);
    for (int j = 0; j < 7; ++j) q_jet[j] = Jet7(q[j], j);
    const MatrixXT<Jet7> M = MassMatrix(jet_model, jet_data, q_jet);
    Eigen::MatrixXd C_ref = Eigen::MatrixXd::Zero(7, 7), Mdot = Eigen::MatrixXd::Zero(7, 7);
    for (int i = 0; i < 7; ++i) {
      for (int j = 0; j < 7; ++j) {
        for (int l = 0; l < 7; ++l) {
          const double gamma = 0.5 * (M(i, j).v[l] + M(i, l).v[j] - M(j, l).v[i]);
          C_ref(i, j) += gamma * qd[l];
          Mdot(i, j) += M(i, j).v[l] * qd[l];
        }
      }
    }
    const Eigen::MatrixXd C = CoriolisMatrix(model, data, q, qd);
    EXPECT_LT((C - C_ref).norm(), 1e-12 * (1 + C_ref.norm()));
    // Ṁ − 2C is skew-symmetric.
    const Eigen::MatrixXd N = Mdot - 2 * C;
    EXPECT_LT((N + N.transpose()).norm(), 1e-12 * (1 + Mdot.norm()));
    // C q̇ + g = RNEA(q, q̇, 0).
    const Eigen::VectorXd g = GravityTorque(model, data, q);
    EXPECT_LT((C * qd + g - NonLinearEffects(model, data, q, qd)).norm(), 1e-12 * (1 + g.norm()));
  }
}

TEST(AlgorithmsTest, ForwardDynamicsInvertsInverseDynamics) {
  const Model& model = BaxterLeftArm();
  Data data(model);
  RandomStates random(31);
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(7, 1.5),
                          qdd = random.Uniform(7, 3.0);
    const Eigen::VectorXd tau = Rnea(model, data, q, qd, qdd);
    EXPECT_LT((ForwardDynamics(model, data, q, qd, tau) - qdd).norm(), 1e-9 * qdd.norm());
  }
}

TEST(AlgorithmsTest, KineticEnergyMatchesBodyVelocities) {
  const Model& model = BaxterLeftArm();
  Data data(model);
  RandomStates random(37);
  const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(7, 1.5);
  const double t = KineticEnergy(model, data, q, qd);
  NonLinearEffects(model, data, q, qd);  // fills data.v
  double sum = 0.0;
  for (int i = 0; i < 7; ++i) sum += 0.5 * data.v[i].dot(model.body(i).inertia * data.v[i]);
  EXPECT_NEAR(t, sum, 1e-13 * sum);
}

TEST(AlgorithmsTest, RepeatedCallsAllocateNothing) {
  const Model& model = BaxterLeftArm();
  Data data(model);
  const RegressorLayout layout(model,
                               RegressorOptions{true, true, true, true, 0.01, 2.0, {"left_s1"}});
  Eigen::MatrixXd Y(7, layout.num_parameters());
  RandomStates random(41);
  const Eigen::VectorXd q = random.Position(model), qd = random.Uniform(7, 1.5),
                        qdd = random.Uniform(7, 3.0);
  auto run = [&] {
    Rnea(model, data, q, qd, qdd);
    MassMatrix(model, data, q);
    GravityTorque(model, data, q);
    NonLinearEffects(model, data, q, qd);
    CoriolisMatrix(model, data, q, qd);
    ForwardKinematics(model, data, q);
    ForwardDynamics(model, data, q, qd, data.tau);
    PotentialEnergy(model, data, q);
    KineticEnergy(model, data, q, qd);
    InertialRegressor(model, data, q, qd, qdd);
    Regressor(model, data, layout, q, qd, qdd, Y);
  };
  run();
  g_allocations = 0;
  g_count_allocations = true;
  run();
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
}

TEST(AlgorithmsTest, WrongSizesNameTheDimension) {
  const Model& model = BaxterLeftArm();
  Data data(model);
  const Eigen::VectorXd six = Eigen::VectorXd::Zero(6), seven = Eigen::VectorXd::Zero(7);
  try {
    Rnea(model, data, six, seven, seven);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "q has 6 entries, the model has 7 joints");
  }
  try {
    CoriolisMatrix(model, data, seven, six);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "qd has 6 entries, the model has 7 joints");
  }
  try {
    ForwardDynamics(model, data, seven, seven, six);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "tau has 6 entries, the model has 7 joints");
  }
  try {
    Rnea(model, data, seven, seven, six);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "qdd has 6 entries, the model has 7 joints");
  }
}

}  // namespace
}  // namespace dynid::rbd
