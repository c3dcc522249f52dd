// The [model] kind = "chain" loader that identify and excite share
// (src/ident/chain_model_section_internal.h), through an in-memory configuration.
#include "ident/chain_model_section_internal.h"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>
#include <vector>

#include "dynid/core/error.h"

namespace dynid::ident::internal {
namespace {

const std::string kUrdf = std::string(DYNID_SHARED_DIR) + "/robots/baxter/baxter.urdf";

// Keys as strings ("true"/"false" for booleans, comma-separated lists); records what was read.
class MapKeys : public ModelKeys {
 public:
  explicit MapKeys(std::map<std::string, std::string> values) : values_(std::move(values)) {}
  const std::string& source() const override { return source_; }
  bool Has(const std::string& key) const override { return values_.contains(key); }
  std::string String(const std::string& key) override { return Use(key); }
  bool Bool(const std::string& key, bool fallback) override {
    return Has(key) ? Use(key) == "true" : (used_.insert(key), fallback);
  }
  std::vector<std::string> Strings(const std::string& key) override {
    std::vector<std::string> out;
    if (!Has(key)) return out;
    const std::string text = Use(key);
    for (size_t at = 0; at <= text.size();) {
      const size_t comma = std::min(text.find(',', at), text.size());
      out.push_back(text.substr(at, comma - at));
      at = comma + 1;
    }
    return out;
  }
  std::filesystem::path Path(const std::string& key) override { return Use(key); }
  const std::set<std::string>& used() const { return used_; }

 private:
  std::string Use(const std::string& key) {
    used_.insert(key);
    return values_.at(key);
  }
  std::string source_ = "model.toml";
  std::map<std::string, std::string> values_;
  std::set<std::string> used_;
};

std::map<std::string, std::string> BaxterLeftArm() {
  return {{"model.urdf", kUrdf},
          {"model.base", "left_arm_mount"},
          {"model.tip", "left_hand"},
          {"model.spring_joints", "left_s1"}};
}

// docs/identification.md: Baxter's left arm with all friction terms and the s1 spring has 65
// base parameters of 92 (7 bodies x 10 inertial + 7 x (Coulomb, viscous, offset) + 1 spring).
TEST(ChainModelSectionTest, OffsetDefaultIsTheCommandsOwn) {
  MapKeys with_offset(BaxterLeftArm());
  const ChainModelSection on = LoadChainModelSection(&with_offset, /*default_offset=*/true);
  EXPECT_EQ(on.urdf, kUrdf);
  EXPECT_EQ(on.chain->nq(), 7);
  EXPECT_EQ(on.chain->layout.num_parameters(), 92);
  EXPECT_EQ(on.chain->num_base(), 65);
  EXPECT_TRUE(on.chain->layout.options().offset);
  EXPECT_EQ(with_offset.used(),
            (std::set<std::string>{"model.urdf", "model.base", "model.tip", "model.coulomb",
                                   "model.viscous", "model.offset", "model.spring_joints"}));

  // Without the 7 offset columns (each its own base parameter): 85 columns, 58 base.
  MapKeys without(BaxterLeftArm());
  const ChainModelSection off = LoadChainModelSection(&without, /*default_offset=*/false);
  EXPECT_EQ(off.chain->layout.num_parameters(), 85);
  EXPECT_EQ(off.chain->num_base(), 58);
  EXPECT_FALSE(off.chain->layout.options().offset);

  // A given key wins over either default.
  std::map<std::string, std::string> given = BaxterLeftArm();
  given["model.offset"] = "true";
  MapKeys explicit_on(given);
  EXPECT_EQ(LoadChainModelSection(&explicit_on, false).chain->layout.num_parameters(), 92);
}

TEST(ChainModelSectionTest, ErrorsNameTheFileAndKey) {
  for (const char* missing : {"model.urdf", "model.base", "model.tip"}) {
    std::map<std::string, std::string> values = BaxterLeftArm();
    values.erase(missing);
    MapKeys keys(values);
    try {
      LoadChainModelSection(&keys, true);
      FAIL() << missing;
    } catch (const Error& e) {
      EXPECT_EQ(
          std::string(e.what()),
          std::string("model.toml: [model] kind = \"chain\" needs the key '") + missing + "'");
    }
  }
  std::map<std::string, std::string> values = BaxterLeftArm();
  values["model.spring_joints"] = "left_s1,s9";
  MapKeys keys(values);
  try {
    LoadChainModelSection(&keys, true);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "model.toml: key 'model.spring_joints': no joint 's9' in the chain (left_s0, "
              "left_s1, left_e0, left_e1, left_w0, left_w1, left_w2)");
  }
}

}  // namespace
}  // namespace dynid::ident::internal
