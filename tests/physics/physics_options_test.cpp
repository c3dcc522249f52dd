#include "dynid/physics/physics_options.h"

#include <gtest/gtest.h>

#include <cmath>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::physics {
namespace {

std::string OptionsTestUrdf() {
  const char* env = std::getenv("DYNID_SHARED_DIR");
  return (env != nullptr ? std::string(env) : std::string(DYNID_SHARED_DIR)) +
         "/robots/baxter/baxter.urdf";
}

PhysicsOptions LoadedBaxterOptions() {
  PhysicsOptions o;
  o.urdf = OptionsTestUrdf();
  return LoadPhysicsFiles(o);
}

std::string WhyInvalid(const PhysicsOptions& o) {
  std::string error;
  return o.IsValid(&error) ? "valid" : error;
}

TEST(PhysicsOptionsTest, DefaultsOnALoadedUrdfAreValid) {
  const PhysicsOptions o = LoadedBaxterOptions();
  EXPECT_FALSE(o.urdf_text.empty());
  EXPECT_EQ(WhyInvalid(o), "valid");
  EXPECT_TRUE(o.IsValid(nullptr));
}

TEST(PhysicsOptionsTest, IsValidSaysWhatIsWrong) {
  EXPECT_EQ(WhyInvalid(PhysicsOptions()), "physics: no URDF (urdf)");
  // One change to the loaded defaults each, and the message it gives.
  const std::vector<std::pair<std::function<void(PhysicsOptions*)>, std::string>> cases = {
      {[](PhysicsOptions* o) { o->tip = ""; }, "physics: base and tip links must be named"},
      {[](PhysicsOptions* o) { o->parameters = "p.json"; },
       "physics: parameter file 'p.json' not loaded"},
      {[](PhysicsOptions* o) { o->tau = "torque"; },
       "column pattern 'torque' has no {joint} (physics tau)"},
      {[](PhysicsOptions* o) { o->column = "rbd"; },
       "column pattern 'rbd' has no {joint} (physics column)"},
      {[](PhysicsOptions* o) { o->qdd = "acc"; },
       "column pattern 'acc' has no {joint} (physics qdd)"},
      {[](PhysicsOptions* o) { o->filter_hz = -1.0; }, "physics: filter_hz = -1 < 0"},
      {[](PhysicsOptions* o) { o->dt = -0.5; }, "physics: dt = -0.5 must be finite and >= 0"},
      {[](PhysicsOptions* o) {
         o->qdd = "acc_{joint}";
         o->filter_hz = 5.0;
       },
       "physics: filter_hz applies to estimated q̈; with qdd columns leave it 0"},
      {[](PhysicsOptions* o) { o->kinematics_delay = std::nan(""); },
       "physics: kinematics_delay = nan must be finite"},
      {[](PhysicsOptions* o) { o->qdd = "acc_{joint}"; }, "valid"},
  };
  for (const auto& [change, message] : cases) {
    PhysicsOptions o = LoadedBaxterOptions();
    change(&o);
    EXPECT_EQ(WhyInvalid(o), message);
  }
}

TEST(PhysicsOptionsTest, OptionsRoundTripThroughJson) {
  PhysicsOptions o = LoadedBaxterOptions();
  o.parameters = "p.json";
  o.filter_hz = 7.5;
  o.column = "rbd_{joint}";
  o.kinematics_delay = -0.015;
  const PhysicsOptions back = PhysicsOptions::FromJson(o.ToJson(), "m.h5");
  EXPECT_EQ(back.ToJson(), o.ToJson());
  EXPECT_EQ(back.filter_hz, 7.5);
  EXPECT_EQ(back.column, "rbd_{joint}");
  EXPECT_TRUE(back.urdf_text.empty());  // the texts travel apart (model documents)
  nlohmann::json broken = o.ToJson();
  broken.erase("tip");
  EXPECT_THROW(PhysicsOptions::FromJson(broken, "m.h5"), Error);
  // Older documents have no "tau": the default pattern.
  nlohmann::json old = o.ToJson();
  old.erase("tau");
  EXPECT_EQ(PhysicsOptions::FromJson(old, "m.h5").tau, "torq_{joint}");
  EXPECT_EQ(back.kinematics_delay, -0.015);
  old.erase("kinematics_delay");  // models before it: aligned
  EXPECT_EQ(PhysicsOptions::FromJson(old, "m.h5").kinematics_delay, 0.0);
}

TEST(PhysicsOptionsTest, LoadPhysicsFilesReadsTheTextsAndNamesMissingOnes) {
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_physics_options");
  PhysicsOptions o;
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadPhysicsFiles(o); }),
            "physics: no URDF (urdf)");
  o.urdf = (dir / "empty.urdf").string();
  std::ofstream(o.urdf) << "";
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadPhysicsFiles(o); }),
            o.urdf + ": the URDF file is empty");
  std::ofstream(o.urdf) << "<robot/>";
  o.parameters = (dir / "p.json").string();
  std::ofstream(o.parameters) << "";
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)LoadPhysicsFiles(o); }),
            o.parameters + ": the parameter file is empty");
  std::ofstream(o.parameters) << "{\"parameters\": {}}";
  const PhysicsOptions loaded = LoadPhysicsFiles(o);
  EXPECT_EQ(loaded.urdf_text, "<robot/>");
  EXPECT_EQ(loaded.parameters_text, "{\"parameters\": {}}");
}

}  // namespace
}  // namespace dynid::physics
