#include "dynid/io/config.h"
#include "common/error_message.h"

#include <gtest/gtest.h>

#include <functional>

#include "dynid/core/error.h"

namespace dynid::io {
namespace {

using test_support::ErrorMessage;

constexpr const char* kText = R"(
[model]
kind = "brnn"
units = 64
layers = [64, 32]
dropout = 0.2
[data]
dir = "../data"
inputs = ["ang_left_*", "vel_left_*"]
outputs = "torq_left_*"
)";

TEST(ConfigTest, TypedGettersAndDefaults) {
  Config c = Config::FromString(kText, "nid.toml", "/cfg");
  EXPECT_EQ(c.GetString("model.kind", "mlp"), "brnn");
  EXPECT_EQ(c.GetInt("model.units", 1), 64);
  EXPECT_EQ(c.GetInts("model.layers", {}), (std::vector<std::int64_t>{64, 32}));
  EXPECT_DOUBLE_EQ(c.GetDouble("model.dropout", 0.0), 0.2);
  EXPECT_DOUBLE_EQ(c.GetDouble("model.units", 0.0), 64.0);  // integers are numbers
  EXPECT_EQ(c.GetStrings("data.inputs", {}),
            (std::vector<std::string>{"ang_left_*", "vel_left_*"}));
  EXPECT_EQ(c.GetStrings("data.outputs", {}), (std::vector<std::string>{"torq_left_*"}));
  EXPECT_EQ(c.GetPath("data.dir", ""), std::filesystem::path("/data"));
  EXPECT_EQ(c.GetInt("training.epochs", 200), 200);
  EXPECT_TRUE(c.GetBool("training.shuffle", true));
  EXPECT_NO_THROW(c.CheckAllUsed());
}

TEST(ConfigTest, OverridesParseTomlValuesOrTakeText) {
  Config c = Config::FromString(kText, "nid.toml", "/cfg",
                                {"data.dir=../shared/datasets/baxter/train", "model.units=128",
                                 "optimizer.lr=1e-4", "model.layers=[8]", "training.quiet=true"});
  // Paths from the command line are relative to the working directory.
  EXPECT_EQ(
      c.GetPath("data.dir", ""),
      (std::filesystem::current_path() / "../shared/datasets/baxter/train").lexically_normal());
  EXPECT_EQ(c.GetInt("model.units", 1), 128);
  EXPECT_DOUBLE_EQ(c.GetDouble("optimizer.lr", 0), 1e-4);
  EXPECT_EQ(c.GetInts("model.layers", {}), (std::vector<std::int64_t>{8}));
  EXPECT_TRUE(c.GetBool("training.quiet", false));
}

// GetPaths: each element resolved as GetPath does (file-relative in the file, working-directory
// relative on the command line), and ToResolvedToml writes the absolute list.
TEST(ConfigTest, PathListsResolveLikePaths) {
  Config c = Config::FromString("[data]\ntest_files = [\"../held/a.csv\", \"/abs/b.csv\"]\n",
                                "t.toml", "/cfg", {"x.more=[\"rel/c.csv\"]"});
  EXPECT_EQ(c.GetPaths("data.test_files", {}),
            (std::vector<std::filesystem::path>{"/held/a.csv", "/abs/b.csv"}));
  EXPECT_EQ(c.GetPaths("x.more", {}),
            (std::vector<std::filesystem::path>{(std::filesystem::current_path() / "rel/c.csv")}));
  EXPECT_EQ(c.GetPaths("x.none", {"d"}), (std::vector<std::filesystem::path>{"d"}));
  Config back = Config::FromString(c.ToResolvedToml(), "back.toml", "/elsewhere");
  EXPECT_EQ(back.GetPaths("data.test_files", {}),
            (std::vector<std::filesystem::path>{"/held/a.csv", "/abs/b.csv"}));
}

TEST(ConfigTest, DoublesTakeANumberOrAnArrayOfNumbers) {
  Config c = Config::FromString("a = [1, 2.5, -3e-2]\nb = 4\nc = 0.5\nd = [1, \"x\"]\n", "d.toml",
                                "/", {"e=[7, 8.5]"});
  EXPECT_EQ(c.GetDoubles("a", {}), (std::vector<double>{1.0, 2.5, -0.03}));
  EXPECT_EQ(c.GetDoubles("b", {}), (std::vector<double>{4.0}));
  EXPECT_EQ(c.GetDoubles("c", {}), (std::vector<double>{0.5}));
  EXPECT_EQ(c.GetDoubles("e", {}), (std::vector<double>{7.0, 8.5}));
  EXPECT_EQ(c.GetDoubles("missing", {9.0}), (std::vector<double>{9.0}));
  EXPECT_EQ(ErrorMessage([&] { c.GetDoubles("d", {}); }),
            "d.toml:4:5: key 'd' must be a number or an array of numbers, found an array");
}

TEST(ConfigTest, ErrorsNameFileKeyAndPlace) {
  EXPECT_EQ(ErrorMessage([] { Config::FromString("[model]\nunits = = 3\n", "bad.toml", "/"); }),
            "bad.toml:2:9: Error while parsing value: could not determine value type");
  Config c = Config::FromString(kText, "nid.toml", "/cfg");
  EXPECT_EQ(ErrorMessage([&] { c.GetInt("model.kind", 0); }),
            "nid.toml:3:8: key 'model.kind' must be an integer, found a string");
  EXPECT_EQ(ErrorMessage([&] {
              c.GetChoice("model.kind", "", {"mlp", "gru"});
            }),
            "nid.toml:3:8: key 'model.kind' is 'brnn', expected one of: mlp, gru");
  EXPECT_EQ(ErrorMessage([&] { c.RequireString("data.format"); }),
            "nid.toml: missing key 'data.format'");
  EXPECT_EQ(ErrorMessage([] { Config::FromString("", "x.toml", "/", {"novalue"}); }),
            "--set 'novalue': expected key=value");
  EXPECT_EQ(ErrorMessage([] { Config::FromFile("/nonexistent/nid.toml"); }),
            "/nonexistent/nid.toml: no such file");
}

TEST(ConfigTest, UnknownKeysAreRejectedWithTheKnownOnes) {
  Config c = Config::FromString("[model]\nkind = \"gru\"\nunitz = 3\n", "nid.toml", "/");
  c.GetString("model.kind", "");
  c.GetInt("model.units", 64);
  EXPECT_EQ(ErrorMessage([&] { c.CheckAllUsed(); }),
            "nid.toml:3:9: unknown key 'model.unitz' (known in [model]: kind, units)");
}

// TomlWithout: two configurations that differ only in the removed key give the same text; the
// key's value comes back as TOML, "" when absent; unparsable text names its source.
TEST(ConfigTest, TomlWithoutDropsOneKey) {
  std::string value;
  const std::string a = TomlWithout("[training]\nepochs = 50\nbatch = 8\n[model]\nunits = [3]\n",
                                    "training.epochs", "a", &value);
  EXPECT_EQ(value, "50");
  const std::string b = TomlWithout("[model]\nunits = [3]\n[training]\nbatch = 8\nepochs = 200\n",
                                    "training.epochs", "b", &value);
  EXPECT_EQ(value, "200");
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.find("epochs"), std::string::npos);
  EXPECT_NE(TomlWithout("[training]\nepochs = 50\nbatch = 9\n", "training.epochs", "c", nullptr),
            TomlWithout("[training]\nepochs = 50\nbatch = 8\n", "training.epochs", "c", nullptr));
  TomlWithout("[training]\nbatch = 8\n", "training.epochs", "d", &value);
  EXPECT_EQ(value, "");
  try {
    TomlWithout("[training\n", "training.epochs", "e.toml", nullptr);
    ADD_FAILURE() << "parsed";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("e.toml:1:", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace dynid::io
