#include "dynid/rbd/urdf.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/error_message.h"
#include "dynid/core/error.h"
#include "dynid/rbd/algorithms.h"
#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using test_support::ErrorMessage;
using testing::BaxterLeftArm;
using testing::BaxterUrdfPath;
using ::testing::HasSubstr;
using testing::RandomStates;

// A two-joint robot whose middle link `hand` is welded to `arm` by a fixed joint.
const char* const kWeldedUrdf = R"(<robot name="weld">
  <link name="world"/>
  <link name="arm">
    <inertial><origin xyz="0.1 0.02 -0.03" rpy="0.2 -0.1 0.4"/><mass value="2.0"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial>
  </link>
  <link name="hand">
    <inertial><origin xyz="0.01 -0.02 0.05" rpy="-0.3 0.25 0.1"/><mass value="0.7"/>
      <inertia ixx="0.004" ixy="-0.0002" ixz="0.0003" iyy="0.005" iyz="0.0001" izz="0.003"/></inertial>
  </link>
  <link name="finger">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="world"/><child link="arm"/>
    <origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="2" effort="10"/></joint>
  <joint name="weld" type="fixed"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.4 0.05 -0.02" rpy="0.5 -0.4 1.2"/></joint>
  <joint name="j2" type="continuous"><parent link="hand"/><child link="finger"/>
    <origin xyz="0.05 0 0.1" rpy="0 0.3 0"/><limit effort="5" velocity="3"/></joint>
</robot>)";

// The same robot with `hand` merged into `arm` by hand. Mass, COM, inertia about the COM and
// the composed origin of j2 computed with numpy 1.24.2 (/usr/bin/python3): rpy → Rz Ry Rx,
// I_arm = Σ R_k I_k R_kᵀ + m_k (|d_k|² 1 − d_k d_kᵀ), d_k = c_k − c, and for j2
// R = R_weld R_j2, p = R_weld p_j2 + p_weld, converted back to rpy.
const char* const kMergedByHandUrdf = R"(<robot name="merged">
  <link name="world"/>
  <link name="arm">
    <inertial><origin xyz="0.18742217596942565 0.022875861089300946 -0.018209424648391686"
      rpy="0 0 0"/><mass value="2.7000000000000002"/>
      <inertia ixx="0.027078730099410999" ixy="-0.0041953447400201946"
        ixz="-0.011242051921556768" iyy="0.092497773000187772" iyz="0.0016152504228344475"
        izz="0.087610912657324458"/></inertial>
  </link>
  <link name="finger">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="world"/><child link="arm"/>
    <origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="2" effort="10"/></joint>
  <joint name="j2" type="continuous"><parent link="arm"/><child link="finger"/>
    <origin xyz="0.44898855538935317 0.043698753664674989 0.080301623792867011"
      rpy="0.46178587202415056 -0.13355112747044773 1.3434443064224879"/>
    <axis xyz="1 0 0"/><limit effort="5" velocity="3"/></joint>
</robot>)";

TEST(UrdfTest, FixedJointMergedEqualsInertiaMergedByHand) {
  const Model welded = ParseUrdfChain(kWeldedUrdf, "world", "finger");
  const Model merged = ParseUrdfChain(kMergedByHandUrdf, "world", "finger");
  ASSERT_EQ(welded.nq(), 2);
  EXPECT_EQ(welded.body(0).merged_links, std::vector<std::string>{"hand"});
  EXPECT_EQ(welded.body(1).type, JointType::kContinuous);
  EXPECT_TRUE(welded.InertialParameters().isApprox(merged.InertialParameters(), 1e-13));
  EXPECT_TRUE(welded.body(1).placement.R.isApprox(merged.body(1).placement.R, 1e-14));
  EXPECT_TRUE(welded.body(1).placement.p.isApprox(merged.body(1).placement.p, 1e-14));
  // The default axis of j2 is (1, 0, 0).
  EXPECT_EQ(welded.body(1).axis, Eigen::Vector3d::UnitX());
  Data a(welded), b(merged);
  RandomStates random(7);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd q = random.Uniform(2, 1.0), qd = random.Uniform(2, 2.0),
                          qdd = random.Uniform(2, 2.0);
    const Eigen::VectorXd tau_welded = Rnea(welded, a, q, qd, qdd);
    EXPECT_TRUE(tau_welded.isApprox(Rnea(merged, b, q, qd, qdd), 1e-12));
  }
}

TEST(UrdfTest, OriginRpyIsFixedAxisZYX) {
  const Model model = ParseUrdfChain(kWeldedUrdf, "world", "arm");
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  EXPECT_TRUE(model.body(0).placement.R.isApprox(expected, 1e-15));
  EXPECT_TRUE(RotationFromRpy(0.1, 0.2, 0.3).isApprox(expected, 1e-15));
  EXPECT_EQ(model.body(0).placement.p, Eigen::Vector3d(0, 0, 0.3));
  EXPECT_EQ(model.tip_placement().p, Eigen::Vector3d::Zero());
}

TEST(UrdfTest, BaxterLeftArmFromTheRealUrdf) {
  const Model& model = BaxterLeftArm();
  ASSERT_EQ(model.nq(), 7);
  EXPECT_EQ(model.JointNames(),
            (std::vector<std::string>{"left_s0", "left_s1", "left_e0", "left_e1", "left_w0",
                                      "left_w1", "left_w2"}));
  // Limits as written in baxter.urdf (joints left_s0 … left_w2, lines 1019–1090).
  const double lower[7] = {-1.70167993878, -2.147,         -3.05417993878, -0.05,
                           -3.059,         -1.57079632679, -3.059};
  const double upper[7] = {1.70167993878, 1.047, 3.05417993878, 2.618, 3.059, 2.094, 3.059};
  const double velocity[7] = {1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0};
  const double effort[7] = {50, 100, 50, 50, 15, 15, 15};
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(model.body(j).type, JointType::kRevolute);
    EXPECT_EQ(model.body(j).limits.lower, lower[j]) << j;
    EXPECT_EQ(model.body(j).limits.upper, upper[j]) << j;
    EXPECT_EQ(model.body(j).limits.velocity, velocity[j]) << j;
    EXPECT_EQ(model.body(j).limits.effort, effort[j]) << j;
  }
  // Link masses of baxter.urdf: the seven moving links, the hand, and nine 1e-4 kg
  // helper links welded to them (upper_elbow_visual, upper_forearm_visual, arm_itb, hand_camera,
  // hand_camera_axis, hand_range, hand_accelerometer, gripper_base, gripper).
  const double links = 5.70044 + 3.22698 + 4.31272 + 2.07206 + 2.24665 + 1.60979 + 0.35093;
  const double hand = 0.19125;
  EXPECT_NEAR(model.TotalMass(), links + hand + 9 * 0.0001, 1e-12);
  EXPECT_EQ(model.body(6).merged_links.size(), 7u);  // hand + 6 helper links
  EXPECT_NEAR(model.body(6).inertia.m, 0.35093 + 0.19125 + 6 * 0.0001, 1e-14);
  EXPECT_EQ(model.gravity(), Eigen::Vector3d(0, 0, -9.81));
  // left_hand sits 0.11355 m along the wrist's z axis.
  EXPECT_TRUE(model.tip_placement().p.isApprox(Eigen::Vector3d(0, 0, 0.11355), 1e-15));
}

TEST(UrdfTest, WristTipKeepsHandUnlessOnlyThePathIsMerged) {
  const Model wrist = LoadUrdfChain(BaxterUrdfPath(), "left_arm_mount", "left_wrist");
  EXPECT_NEAR(wrist.TotalMass(), BaxterLeftArm().TotalMass(), 1e-14);
  UrdfOptions path_only;
  path_only.merge_fixed_descendants = false;
  const Model bare = LoadUrdfChain(BaxterUrdfPath(), "left_arm_mount", "left_wrist", path_only);
  EXPECT_NEAR(bare.TotalMass(), 5.70044 + 3.22698 + 4.31272 + 2.07206 + 2.24665 + 1.60979 + 0.35093,
              1e-12);
}

TEST(UrdfTest, GravityIsCarriedThroughFixedTransformsToTheBase) {
  // From `base`: the fixed joints torso_t0 and left_torso_arm_mount (yaw 0.7854 only) come
  // first, so gravity stays (0, 0, −9.81) and the torques equal those from the mount.
  const Model from_base = LoadUrdfChain(BaxterUrdfPath(), "base", "left_hand");
  EXPECT_TRUE(from_base.gravity().isApprox(Eigen::Vector3d(0, 0, -9.81), 1e-15));
  Data a(from_base), b(BaxterLeftArm());
  RandomStates random(11);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd q = random.Position(from_base), qd = random.Uniform(7, 1.0),
                          qdd = random.Uniform(7, 1.0);
    const Eigen::VectorXd tau = Rnea(from_base, a, q, qd, qdd);
    EXPECT_TRUE(tau.isApprox(Rnea(BaxterLeftArm(), b, q, qd, qdd), 1e-12));
  }
  // A mount tilted by 90° about x: seen from the mount, gravity points along −y.
  const std::string tilted = R"(<robot name="tilted">
    <link name="root"/><link name="mount"/>
    <link name="arm"><inertial><origin xyz="0.3 0 0" rpy="0 0 0"/><mass value="2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
    <joint name="tilt" type="fixed"><parent link="root"/><child link="mount"/>
      <origin xyz="0 0 1" rpy="1.5707963267948966 0 0"/></joint>
    <joint name="j" type="revolute"><parent link="mount"/><child link="arm"/>
      <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  </robot>)";
  const Model from_root = ParseUrdfChain(tilted, "root", "arm");
  const Model from_mount = ParseUrdfChain(tilted, "mount", "arm");
  // R_x(90°)ᵀ (0, 0, −9.81) = (0, −9.81, 0).
  EXPECT_TRUE(from_mount.gravity().isApprox(Eigen::Vector3d(0, -9.81, 0), 1e-15));
  Data c(from_root), d(from_mount);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(1, 0.4), zero = Eigen::VectorXd::Zero(1);
  // Point mass 2 kg at 0.3 m on a z axis that is horizontal in the root: τ = m g r cos q.
  EXPECT_NEAR(GravityTorque(from_mount, d, q)[0], 2 * 9.81 * 0.3 * std::cos(0.4), 1e-12);
  EXPECT_NEAR(GravityTorque(from_root, c, q)[0], 2 * 9.81 * 0.3 * std::cos(0.4), 1e-12);
  EXPECT_NEAR(Rnea(from_root, c, q, zero, zero)[0], Rnea(from_mount, d, q, zero, zero)[0], 1e-14);
}

TEST(UrdfTest, PrismaticJoint) {
  const std::string urdf = R"(<robot name="slider">
    <link name="root"/>
    <link name="cart"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
    <joint name="lift" type="prismatic"><parent link="root"/><child link="cart"/>
      <axis xyz="0 0 2"/><limit lower="0" upper="0.5" velocity="0.3" effort="200"/></joint>
  </robot>)";
  const Model model = ParseUrdfChain(urdf, "root", "cart");
  EXPECT_EQ(model.body(0).type, JointType::kPrismatic);
  EXPECT_EQ(model.body(0).axis, Eigen::Vector3d::UnitZ());  // normalised
  EXPECT_EQ(model.body(0).limits.upper, 0.5);
  Data data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(1, 0.2),
                        qd = Eigen::VectorXd::Constant(1, 0.1),
                        qdd = Eigen::VectorXd::Constant(1, 0.7);
  // Lifting 3 kg: τ = m (q̈ + g).
  EXPECT_NEAR(Rnea(model, data, q, qd, qdd)[0], 3 * (0.7 + 9.81), 1e-12);
  EXPECT_NEAR(ForwardKinematics(model, data, q).p.z(), 0.2, 1e-15);
}

TEST(UrdfTest, ErrorsNameTheFileAndTheLink) {
  const std::string path = BaxterUrdfPath();
  EXPECT_EQ(ErrorMessage([&] { LoadUrdfChain(path, "left_arm_mount", "left_pinky"); }),
            path + ": tip link 'left_pinky' is not in the URDF (robot 'baxter')");
  EXPECT_EQ(ErrorMessage([&] { LoadUrdfChain(path, "nowhere", "left_hand"); }),
            path + ": base link 'nowhere' is not in the URDF (robot 'baxter')");
  EXPECT_EQ(ErrorMessage([&] { LoadUrdfChain(path, "right_arm_mount", "left_hand"); }),
            path + ": tip link 'left_hand' is not below base link 'right_arm_mount'");
  EXPECT_EQ(ErrorMessage([&] { LoadUrdfChain(path, "left_hand", "left_gripper"); }),
            path + ": the chain from 'left_hand' to 'left_gripper' has no moving joint");
  EXPECT_EQ(ErrorMessage([&] { LoadUrdfChain("/nonexistent/robot.urdf", "a", "b"); }),
            "/nonexistent/robot.urdf: cannot open the URDF file");
  EXPECT_EQ(ErrorMessage([&] {
              ParseUrdfChain("<robot name='x'><link name='a'/>", "a", "a", UrdfOptions(),
                             "broken.urdf");
            }),
            "broken.urdf: cannot parse the URDF (urdfdom rejected it; its message is above)");
  const std::string floating = R"(<robot name="f"><link name="a"/><link name="b"/>
    <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>)";
  EXPECT_THAT(ErrorMessage([&] { ParseUrdfChain(floating, "a", "b", UrdfOptions(), "f.urdf"); }),
              HasSubstr("f.urdf: joint 'free' between 'a' and 'b' is floating; only revolute"));
}

}  // namespace
}  // namespace dynid::rbd
