#include "dynid/sim/hydraulic_arm.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"

namespace dynid::sim {
namespace {

using test_support::FreshTestDir;
using test_support::RunDynid;

TEST(HydraulicArmSimTest, BuiltInUrdfIsTheShippedFile) {
  std::ifstream in(std::string(DYNID_SOURCE_DIR) + "/datasets/robots/hydraulic_arm.urdf",
                   std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), HydraulicArmUrdf());
  const rbd::Model model = LoadHydraulicArm(HydraulicArmOptions());
  EXPECT_EQ(model.nq(), 7);
  EXPECT_NEAR(model.TotalMass(), 975.0, 1e-9);
}

TEST(HydraulicArmSimTest, DefaultsHaveTheStudysScale) {
  // 500 series at 50 Hz, about 173,233 samples (the study's count).
  HydraulicArmOptions o;
  const HydraulicArmResult r = SimulateHydraulicArm(o);
  ASSERT_EQ(r.dataset.trajectories.size(), 500u);
  Eigen::Index rows = 0;
  for (const data::Trajectory& t : r.dataset.trajectories) {
    rows += t.rows();
    EXPECT_GE(t.rows(), 300);
    EXPECT_LE(t.rows(), 393);
    EXPECT_DOUBLE_EQ(t.dt, 0.02);
  }
  EXPECT_NEAR(static_cast<double>(rows), 173233.0, 0.01 * 173233.0);
}

TEST(HydraulicArmSimTest, StepsRespectLimitsAndTorquesAreNewtonEulerPlusFriction) {
  HydraulicArmOptions o;
  o.series = 6;
  const HydraulicArmResult r = SimulateHydraulicArm(o);
  const rbd::Model model = LoadHydraulicArm(o);
  rbd::Data data(model);
  const int n = 7;
  std::vector<double> sum2(n, 0.0);
  Eigen::Index count = 0, dwelling = 0;
  for (const data::Trajectory& t : r.dataset.trajectories) {
    for (Eigen::Index k = 0; k < t.rows(); ++k) {
      const Eigen::VectorXd q = t.values.row(k).segment(1, n).transpose();
      const Eigen::VectorXd qd = t.values.row(k).segment(1 + n, n).transpose();
      const Eigen::VectorXd qdd = t.values.row(k).segment(1 + 2 * n, n).transpose();
      const Eigen::VectorXd& tau = rbd::Rnea(model, data, q, qd, qdd);
      for (int j = 0; j < n; ++j) {
        const auto& lim = model.body(j).limits;
        EXPECT_GE(q(j), lim.lower);
        EXPECT_LE(q(j), lim.upper);
        EXPECT_LE(std::abs(qd(j)), lim.velocity * (1 + 1e-12));
        EXPECT_LE(std::abs(qdd(j)), o.acceleration_limit * lim.velocity * (1 + 1e-9));
        const double sgn = qd(j) > 0 ? 1.0 : (qd(j) < 0 ? -1.0 : 0.0);
        const double e = t.values(k, 1 + 3 * n + j) - tau(j) -
                         o.coulomb[static_cast<size_t>(j)] * sgn -
                         o.viscous[static_cast<size_t>(j)] * qd(j);
        sum2[static_cast<size_t>(j)] += e * e;
        if (qd(j) == 0.0) ++dwelling;
      }
      ++count;
    }
  }
  // What remains is the sensor noise: its RMS is σ_j (to 3 standard errors of an RMS estimate).
  for (int j = 0; j < n; ++j) {
    const double sigma = o.torque_noise[static_cast<size_t>(j)];
    EXPECT_NEAR(std::sqrt(sum2[static_cast<size_t>(j)] / count), sigma,
                3.0 * sigma / std::sqrt(2.0 * count))
        << j;
  }
  // Start-stop: a good share of the joint samples are at rest.
  EXPECT_GT(static_cast<double>(dwelling) / (n * count), 0.2);
}

// `dynid simulate hydraulic_arm` then `dynid identify` (chain, WLS: the sensors differ in noise):
// every base parameter within 3 reported standard errors of the truth written beside the data.
TEST(HydraulicArmSimTest, IdentifyRecoversTheBaseParametersWithinThreeSigma) {
  const std::filesystem::path dir = FreshTestDir("sim_arm_ident");
  const std::string out = (dir / "run").string();
  const auto sim =
      RunDynid("simulate hydraulic_arm --quiet --out '" + out + "' --set recordings.series=30");
  ASSERT_EQ(sim.exit_code, 0) << sim.out;
  std::ifstream truth_in(dir / "run" / "truth.json");
  const nlohmann::json truth = nlohmann::json::parse(truth_in);
  const std::string urdf = (dir / "arm.urdf").string();
  std::ofstream(urdf) << HydraulicArmUrdf();
  std::ofstream(dir / "identify.toml")
      << "[model]\nkind = \"chain\"\nurdf = \"arm.urdf\"\nbase = \"base_link\"\n"
         "tip = \"tool_tip\"\ncoulomb = true\nviscous = true\noffset = false\n"
         "[data]\ndir = \"run\"\nq = \"q_{joint}\"\nqd = \"qd_{joint}\"\n"
         "qdd = \"qdd_{joint}\"\ntau = \"tau_{joint}\"\n[solver]\nmethod = \"wls\"\n";
  const auto id = RunDynid("identify --json --config '" + (dir / "identify.toml").string() + "'");
  ASSERT_EQ(id.exit_code, 0) << id.out.substr(0, 2000);
  const nlohmann::json result = nlohmann::json::parse(id.out);
  const nlohmann::json& base = truth["base_parameters"];
  ASSERT_EQ(result["parameters"].size(), base.size());
  double worst = 0.0;
  for (const auto& [name, p] : base.items()) {
    const double value = result["parameters"][name]["value"];
    const double se = result["parameters"][name]["std_error"];
    const double z = (value - p["value"].get<double>()) / se;
    worst = std::max(worst, std::abs(z));
    EXPECT_LT(std::abs(z), 3.0) << name << " (" << p["description"] << ") = " << value << " ± "
                                << se << ", truth " << p["value"];
  }
  std::printf("hydraulic arm: %zu base parameters, largest |z| = %.3f\n", base.size(), worst);
}

}  // namespace
}  // namespace dynid::sim
