#include "dynid/sim/common.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"
#include "dynid/data/hdf5_io.h"
#include "dynid/data/reader.h"
#include "dynid/data/text_io.h"
#include "dynid/io/config.h"

namespace dynid::sim {
namespace {

namespace fs = std::filesystem;

io::Config ConfigOf(const std::string& text) {
  return io::Config::FromString(text, "sim.toml", ".");
}

TEST(SimCommonTest, KeysDocumentDefaultsWithoutAConfiguration) {
  std::vector<KeyDoc> docs;
  Keys keys(nullptr, &docs);
  EXPECT_FALSE(keys.reading());
  EXPECT_EQ(keys.source(), "<defaults>");
  EXPECT_FALSE(keys.Has("a.x"));
  double x = 0.25;
  int n = 3;
  bool b = true;
  std::string name = "sine";
  std::vector<double> v = {1.5, -2.0};
  keys.Double("a.x", &x, "a number");
  keys.Int("a.n", &n, "a count", 1, 9);
  keys.Bool("a.b", &b, "a switch");
  keys.Choice("a.kind", &name, {"sine", "chirp"}, "a shape");
  keys.Doubles("a.v", &v, "numbers");
  ASSERT_EQ(docs.size(), 5u);
  EXPECT_EQ(docs[0].key, "a.x");
  EXPECT_EQ(docs[0].value, "0.25");
  EXPECT_EQ(docs[0].help, "a number");
  EXPECT_EQ(docs[1].value, "3");
  EXPECT_EQ(docs[2].value, "true");
  EXPECT_EQ(docs[3].value, "\"sine\"");
  EXPECT_EQ(docs[3].help, "a shape (sine | chirp)");
  EXPECT_EQ(docs[4].value, "[1.5, -2]");
  // Documenting leaves the defaults alone.
  EXPECT_EQ(x, 0.25);
  EXPECT_EQ(n, 3);
}

TEST(SimCommonTest, KeysReadAndCheckValues) {
  io::Config config = ConfigOf(
      "[a]\nx = 2\nn = 7\nseed = 12\nb = false\ns = \"text\"\nkind = \"chirp\"\n"
      "v = [0.5, 1.0]\np = 0.125\n");
  Keys keys(&config, nullptr);
  EXPECT_TRUE(keys.reading());
  EXPECT_EQ(keys.source(), "sim.toml");
  EXPECT_TRUE(keys.Has("a.x"));
  EXPECT_FALSE(keys.Has("a.absent"));
  double x = 0.0, p = 1.0, absent = 4.5;
  int n = 0;
  std::uint64_t seed = 0;
  bool b = true;
  std::string s, kind = "sine";
  std::vector<double> v;
  keys.Double("a.x", &x, "", 0.0, 10.0);
  keys.Positive("a.p", &p, "");
  keys.Double("a.absent", &absent, "");
  keys.Int("a.n", &n, "", 0, 10);
  keys.Seed("a.seed", &seed, "");
  keys.Bool("a.b", &b, "");
  keys.String("a.s", &s, "");
  keys.Choice("a.kind", &kind, {"sine", "chirp"}, "");
  keys.Doubles("a.v", &v, "", 0.0, 1.0);
  EXPECT_EQ(x, 2.0);
  EXPECT_EQ(p, 0.125);
  EXPECT_EQ(absent, 4.5);  // the default stays
  EXPECT_EQ(n, 7);
  EXPECT_EQ(seed, 12u);
  EXPECT_FALSE(b);
  EXPECT_EQ(s, "text");
  EXPECT_EQ(kind, "chirp");
  EXPECT_EQ(v, (std::vector<double>{0.5, 1.0}));
}

TEST(SimCommonTest, KeysNameTheFileLineAndKeyOfABadValue) {
  io::Config config = ConfigOf("[a]\nx = 20\nn = -1\np = 0\nseed = -3\nv = [0.5, 2.0]\n");
  Keys keys(&config, nullptr);
  double x = 0.0, p = 1.0;
  int n = 0;
  std::uint64_t seed = 0;
  std::vector<double> v;
  EXPECT_EQ(test_support::ErrorMessage([&] { keys.Double("a.x", &x, "", 0.0, 10.0); }),
            "sim.toml:2:5: key 'a.x' must be finite and in [0, 10], got 20");
  EXPECT_EQ(test_support::ErrorMessage([&] { keys.Int("a.n", &n, "", 0, 10); }),
            "sim.toml:3:5: key 'a.n' must be in [0, 10], got -1");
  EXPECT_EQ(test_support::ErrorMessage([&] { keys.Positive("a.p", &p, ""); }),
            "sim.toml:4:5: key 'a.p' must be positive, got 0");
  EXPECT_EQ(test_support::ErrorMessage([&] { keys.Seed("a.seed", &seed, ""); }),
            "sim.toml:5:8: key 'a.seed' must be non-negative, got -3");
  EXPECT_EQ(test_support::ErrorMessage([&] { keys.Doubles("a.v", &v, "", 0.0, 1.0); }),
            "sim.toml:6:5: key 'a.v' entries must be finite and in [0, 1], got 2");
  EXPECT_EQ(x, 0.0);  // unchanged after an error
}

TEST(SimCommonTest, OutputFormatBindsToTheEnum) {
  for (const auto& [text, format] :
       std::vector<std::pair<std::string, OutputFormat>>{{"csv", OutputFormat::kCsv},
                                                         {"h5", OutputFormat::kHdf5},
                                                         {"both", OutputFormat::kBoth}}) {
    io::Config config = ConfigOf("[output]\nformat = \"" + text + "\"\n");
    Keys keys(&config, nullptr);
    OutputOptions o;
    o.Bind(&keys);
    EXPECT_EQ(o.format, format) << text;
  }
  std::vector<KeyDoc> docs;
  Keys doc(nullptr, &docs);
  OutputOptions o;
  o.format = OutputFormat::kBoth;
  o.Bind(&doc);
  ASSERT_EQ(docs.size(), 1u);
  EXPECT_EQ(docs[0].value, "\"both\"");
  EXPECT_EQ(o.format, OutputFormat::kBoth);
}

TEST(SimCommonTest, MakeTrajectoryChecksTheColumnCount) {
  Eigen::MatrixXd values(2, 2);
  values << 1, 2, 3, 4;
  const data::Trajectory t = MakeTrajectory("run_1", 0.01, {"q", "qd"}, values);
  EXPECT_EQ(t.name, "run_1");
  EXPECT_EQ(t.source, "dynid simulate");
  EXPECT_EQ(t.columns, (std::vector<std::string>{"q", "qd"}));
  EXPECT_EQ(t.values, values);
  EXPECT_EQ(t.dt, 0.01);
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)MakeTrajectory("run_1", 0.01, {"q"}, values); }),
            "run_1: 1 column names for 2 columns");
}

TEST(SimCommonTest, WriteRecordingsWritesTheChosenFormatsAndTheTruth) {
  const fs::path dir = test_support::FreshTestDir("dynid_sim_common") / "out";
  Eigen::MatrixXd values(3, 2);
  values << 0.0, 1.5, 0.5, -2.25, 1.0, 3.0;
  data::Dataset dataset;
  dataset.trajectories.push_back(MakeTrajectory("a", 0.5, {"q", "tau"}, values));
  dataset.trajectories.push_back(MakeTrajectory("b", 0.5, {"q", "tau"}, 2.0 * values));
  OutputOptions options;
  options.format = OutputFormat::kBoth;
  const std::vector<std::string> files =
      WriteRecordings(dataset, dir.string(), "all.h5", options, {{"mass", 2.5}});
  EXPECT_EQ(files,
            (std::vector<std::string>{(dir / "a.csv").string(), (dir / "b.csv").string(),
                                      (dir / "all.h5").string(), (dir / "truth.json").string()}));
  data::ReadOptions read;
  const data::Trajectory b = data::ReadTextFile((dir / "b.csv").string(), read, nullptr);
  EXPECT_EQ(b.columns, (std::vector<std::string>{"q", "tau"}));
  EXPECT_EQ(b.values, 2.0 * values);
  const std::vector<data::Trajectory> h5 =
      data::ReadHdf5File((dir / "all.h5").string(), read, nullptr);
  ASSERT_EQ(h5.size(), 2u);
  EXPECT_EQ(h5[0].values, values);
  std::ifstream truth(dir / "truth.json");
  std::stringstream text;
  text << truth.rdbuf();
  EXPECT_EQ(text.str(), "{\n  \"mass\": 2.5\n}\n");

  options.format = OutputFormat::kHdf5;
  const fs::path only_h5 = dir.parent_path() / "h5";
  EXPECT_EQ(WriteRecordings(dataset, only_h5.string(), "x.h5", options, {}).size(), 2u);
  EXPECT_FALSE(fs::exists(only_h5 / "a.csv"));
}

TEST(SimCommonTest, WriteRecordingsNamesAnUncreatableFolder) {
  const fs::path dir = test_support::FreshTestDir("dynid_sim_common");
  std::ofstream(dir / "file") << "x";
  EXPECT_THAT(
      test_support::ErrorMessage(
          [&] { (void)WriteRecordings({}, (dir / "file" / "out").string(), "a.h5", {}, {}); }),
      ::testing::StartsWith((dir / "file" / "out").string() + ": cannot create the output folder"));
}

// Random: std::mt19937_64's output (fixed by the standard), its top 53 bits as the double; the
// same seed gives the same normals and forks.
TEST(SimCommonTest, RandomIsFixedByTheStandardGenerator) {
  Random r(5489);
  std::mt19937_64 reference(5489);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r.Uniform(), static_cast<double>(reference() >> 11) * 0x1.0p-53);
  }
  Random a(7), b(7);
  EXPECT_EQ(a.Normal(), b.Normal());
  EXPECT_EQ(a.Normal(2.0), 2.0 * b.Normal());
  EXPECT_EQ(a.Fork(), b.Fork());
  EXPECT_EQ(Quantize(0.26, 0.1), 0.30000000000000004);  // 0.1 · 3
  EXPECT_EQ(Quantize(0.26, 0.0), 0.26);
  EXPECT_FALSE(std::signbit(Quantize(-0.01, 0.1)));  // no −0
}

}  // namespace
}  // namespace dynid::sim
