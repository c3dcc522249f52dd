#include "dynid/rbd/parameter_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "rbd_test_util.h"

namespace dynid::rbd {
namespace {

using ::testing::HasSubstr;

std::string ParseError(const std::string& text) {
  return test_support::ErrorMessage([&] { (void)ParseParameterFile(text, "p.json"); });
}

TEST(ParameterFileTest, ParsesValuesInFileOrderAndTheStribeckShape) {
  const ParameterFile f = ParseParameterFile(
      R"({"parameters": {"left_s1.m": {"value": 5.5, "std": 0.1}, "left_s0.fc": {"value": -0.8}},
          "stribeck_velocity": 0.02, "stribeck_exponent": 1,
          "fit": {"rmse": 0.3}})",
      "p.json");
  EXPECT_EQ(f.source, "p.json");
  ASSERT_EQ(f.values.size(), 2u);
  EXPECT_EQ(f.values[0].first, "left_s1.m");  // file order, not sorted
  EXPECT_EQ(f.values[0].second, 5.5);
  EXPECT_EQ(f.values[1].first, "left_s0.fc");
  EXPECT_EQ(f.values[1].second, -0.8);
  ASSERT_TRUE(f.stribeck_velocity.has_value());
  EXPECT_EQ(*f.stribeck_velocity, 0.02);
  ASSERT_TRUE(f.stribeck_exponent.has_value());
  EXPECT_EQ(*f.stribeck_exponent, 1.0);

  const ParameterFile bare = ParseParameterFile(R"({"parameters": {}})", "q.json");
  EXPECT_TRUE(bare.values.empty());
  EXPECT_FALSE(bare.stribeck_velocity.has_value());
  EXPECT_FALSE(bare.stribeck_exponent.has_value());
}

TEST(ParameterFileTest, ErrorsNameTheSourceAndTheEntry) {
  EXPECT_THAT(ParseError("{parameters"), HasSubstr("p.json: not a parameter file ("));
  EXPECT_EQ(ParseError("[1, 2]"),
            "p.json: not a parameter file (no \"parameters\" object; docs/rbd.md)");
  EXPECT_EQ(ParseError(R"({"parameters": [1]})"),
            "p.json: not a parameter file (no \"parameters\" object; docs/rbd.md)");
  EXPECT_EQ(ParseError(R"({"parameters": {"a.m": 1.0}})"),
            "p.json: parameter 'a.m' has no numeric \"value\"");
  EXPECT_EQ(ParseError(R"({"parameters": {"a.m": {"value": "1"}}})"),
            "p.json: parameter 'a.m' has no numeric \"value\"");
  EXPECT_EQ(ParseError(R"({"parameters": {}, "stribeck_velocity": "fast"})"),
            "p.json: \"stribeck_velocity\" must be a number");
  EXPECT_EQ(ParseError(R"({"parameters": {}, "stribeck_exponent": null})"),
            "p.json: \"stribeck_exponent\" must be a number");
}

TEST(ParameterFileTest, ReadsAFileAndNamesAnUnreadableOne) {
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_parameter_file");
  std::ofstream(dir / "p.json") << R"({"parameters": {"left_e0.fv": {"value": 0.25}}})";
  const ParameterFile f = ReadParameterFile((dir / "p.json").string());
  EXPECT_EQ(f.source, (dir / "p.json").string());
  ASSERT_EQ(f.values.size(), 1u);
  EXPECT_EQ(f.values[0].second, 0.25);
  EXPECT_THROW((void)ReadParameterFile((dir / "absent.json").string()), Error);
}

TEST(ParameterFileTest, ParametersOnModelReplaceTheUrdfDefaults) {
  const Model& model = testing::BaxterLeftArm();
  const ParameterFile f = ParseParameterFile(
      R"({"parameters": {"left_s0.m": {"value": 6.25}, "left_w2.fs": {"value": 0.125},
                         "left_s1.k": {"value": 40.0}},
          "stribeck_velocity": 0.05})",
      "p.json");
  const ParameterSet set = ParametersOnModel(f, model);
  EXPECT_EQ(set.given, 3);
  const RegressorLayout& layout = set.layout;
  // Every friction column, and one spring for the joint the file names.
  EXPECT_TRUE(layout.options().coulomb && layout.options().viscous && layout.options().offset &&
              layout.options().stribeck);
  EXPECT_EQ(layout.options().stribeck_velocity, 0.05);
  EXPECT_EQ(layout.options().stribeck_exponent, 2.0);  // the default
  EXPECT_EQ(layout.friction_columns_per_joint(), 4);
  ASSERT_EQ(layout.spring_joints().size(), 1u);
  EXPECT_EQ(model.JointNames()[static_cast<size_t>(layout.spring_joints()[0])], "left_s1");
  EXPECT_EQ(layout.num_parameters(), 10 * 7 + 4 * 7 + 1);
  ASSERT_EQ(set.pi.size(), layout.num_parameters());
  EXPECT_EQ(set.pi(layout.Find("left_s0.m")), 6.25);
  EXPECT_EQ(set.pi(layout.Find("left_w2.fs")), 0.125);
  EXPECT_EQ(set.pi(layout.Find("left_s1.k")), 40.0);
  // The rest: the URDF's inertias, zero friction.
  EXPECT_EQ(set.pi(layout.Find("left_s1.m")), model.body(1).inertia.m);
  EXPECT_EQ(set.pi(layout.Find("left_e0.fv")), 0.0);
}

TEST(ParameterFileTest, ParametersOnModelRejectOtherChainsJoints) {
  const Model& model = testing::BaxterLeftArm();
  try {
    (void)ParametersOnModel(
        ParseParameterFile(R"({"parameters": {"right_s1.k": {"value": 1.0}}})", "p.json"), model);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "p.json: unknown parameter 'right_s1.k' (no joint 'right_s1')");
  }
  EXPECT_THROW(
      (void)ParametersOnModel(
          ParseParameterFile(R"({"parameters": {"right_s0.fv": {"value": 1.0}}})", "p.json"),
          model),
      Error);
}

}  // namespace
}  // namespace dynid::rbd
