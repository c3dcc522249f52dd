// Rigid-body algorithms on the Baxter left arm (7 joints), double. Baseline pair: RNEA versus
// the mass matrix by RNEA with unit accelerations (nq + 1 RNEA passes), which CRBA replaces.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/regressor.h"
#include "dynid/rbd/urdf.h"

namespace dynid::rbd {
namespace {

class BaxterFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    const char* env = std::getenv("DYNID_SHARED_DIR");
    const std::string shared = env != nullptr ? env : DYNID_SHARED_DIR;
    model_ = std::make_unique<Model>(
        LoadUrdfChain(shared + "/robots/baxter/baxter.urdf", "left_arm_mount", "left_hand"));
    data_ = std::make_unique<Data>(*model_);
    q_ = Eigen::VectorXd::LinSpaced(7, -0.5, 0.7);
    qd_ = Eigen::VectorXd::LinSpaced(7, 0.3, -0.4);
    qdd_ = Eigen::VectorXd::LinSpaced(7, -1.0, 1.2);
  }
  void TearDown(const benchmark::State&) override {
    data_.reset();
    model_.reset();
  }

 protected:
  std::unique_ptr<Model> model_;
  std::unique_ptr<Data> data_;
  Eigen::VectorXd q_, qd_, qdd_;
};

BENCHMARK_F(BaxterFixture, Rnea)(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(Rnea(*model_, *data_, q_, qd_, qdd_).data());
}

BENCHMARK_F(BaxterFixture, MassMatrixCrba)(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(MassMatrix(*model_, *data_, q_).data());
}

BENCHMARK_F(BaxterFixture, MassMatrixByUnitRnea)(benchmark::State& state) {
  const Model no_gravity = model_->WithGravity(Eigen::Vector3d::Zero());
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(7);
  Eigen::MatrixXd M(7, 7);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(7);
  for (auto _ : state) {
    for (int j = 0; j < 7; ++j) {
      e.setZero();
      e[j] = 1.0;
      M.col(j) = Rnea(no_gravity, *data_, q_, zero, e);
    }
    benchmark::DoNotOptimize(M.data());
  }
}

BENCHMARK_F(BaxterFixture, GravityTorque)(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(GravityTorque(*model_, *data_, q_).data());
}

BENCHMARK_F(BaxterFixture, CoriolisMatrix)(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(CoriolisMatrix(*model_, *data_, q_, qd_).data());
}

BENCHMARK_F(BaxterFixture, ForwardDynamics)(benchmark::State& state) {
  const Eigen::VectorXd tau = Eigen::VectorXd::LinSpaced(7, -2.0, 3.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(ForwardDynamics(*model_, *data_, q_, qd_, tau).data());
  }
}

BENCHMARK_F(BaxterFixture, InertialRegressor)(benchmark::State& state) {
  for (auto _ : state) {
    benchmark::DoNotOptimize(InertialRegressor(*model_, *data_, q_, qd_, qdd_).data());
  }
}

BENCHMARK_F(BaxterFixture, RegressorWithFriction)(benchmark::State& state) {
  RegressorOptions options;
  options.coulomb = options.viscous = options.offset = true;
  options.spring_joints = {"left_s1"};
  const RegressorLayout layout(*model_, options);
  Eigen::MatrixXd Y(7, layout.num_parameters());
  for (auto _ : state) {
    Regressor(*model_, *data_, layout, q_, qd_, qdd_, Y);
    benchmark::DoNotOptimize(Y.data());
  }
}

}  // namespace
}  // namespace dynid::rbd

BENCHMARK_MAIN();
