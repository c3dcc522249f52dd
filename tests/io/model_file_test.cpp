#include "dynid/io/model_file.h"
#include "common/error_message.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "dynid/core/error.h"

namespace dynid::io {
namespace {

namespace fs = std::filesystem;

using test_support::ErrorMessage;

class ModelFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("dynid_model_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static ModelFile Sample() {
    ModelFile m;
    m.kind = "brnn";
    m.architecture = {{"units", 3}, {"past", 5}, {"future", 5}};
    m.input_columns = {"ang_left_s0", "vel_left_s0"};
    m.output_columns = {"torq_left_s0"};
    m.input_scaling = {"zscore", Eigen::Vector2d(0.5, -1.0), Eigen::Vector2d(2.0, 0.25)};
    m.output_scaling = {"none", Eigen::VectorXd(), Eigen::VectorXd()};
    m.weights["gru_fwd/W"] = Eigen::MatrixXd::Constant(9, 2, 0.375);
    m.weights["gru_fwd/b"] = Eigen::MatrixXd::Constant(9, 1, -1.5);
    m.weights["dense/W"] = Eigen::MatrixXd::Constant(1, 6, 0.125);
    m.provenance = {{"seed", 7}};
    return m;
  }
  fs::path dir_;
};

TEST_F(ModelFileTest, RoundTrip) {
  const fs::path p = dir_ / "model.h5";
  WriteModelFile(p, Sample());
  ModelFile m = ReadModelFile(p);
  EXPECT_EQ(m.kind, "brnn");
  EXPECT_EQ(m.architecture["units"], 3);
  EXPECT_EQ(m.input_columns, Sample().input_columns);
  EXPECT_EQ(m.output_columns, Sample().output_columns);
  EXPECT_EQ(m.input_scaling.kind, "zscore");
  EXPECT_EQ(m.input_scaling.scale(1), 0.25);
  EXPECT_EQ(m.output_scaling.kind, "none");
  ASSERT_EQ(m.weights.size(), 3u);
  EXPECT_EQ(m.Weight("gru_fwd/W", 9, 2)(8, 1), 0.375);
  EXPECT_EQ(m.Weight("gru_fwd/b", 9, 1)(0, 0), -1.5);
  EXPECT_EQ(m.provenance["seed"], 7);
}

TEST_F(ModelFileTest, BadFilesAreRejectedClearly) {
  const fs::path p = dir_ / "model.h5";
  WriteModelFile(p, Sample());
  ModelFile m = ReadModelFile(p);
  EXPECT_EQ(ErrorMessage([&] { m.Weight("gru_fwd/W", 192, 14); }),
            p.string() + ": /weights/gru_fwd/W: has shape 9x2, expected 192x14");
  EXPECT_EQ(ErrorMessage([&] { m.Weight("gru_bwd/W", 9, 2); }),
            p.string() + ": /weights/gru_bwd/W: missing");

  // A valid HDF5 file that is not a dynid model.
  const fs::path foreign = dir_ / "foreign.h5";
  {
    H5Writer w(foreign);
    w.WriteVector("/x", Eigen::Vector3d::Zero());
    w.Close();
  }
  EXPECT_EQ(ErrorMessage([&] { ReadModelFile(foreign); }),
            foreign.string() + ": not a dynid model file (no format = 'dynid-model' attribute)");

  // A newer format.
  const fs::path newer = dir_ / "newer.h5";
  {
    H5Writer w(newer);
    w.SetAttribute("/", "format", std::string("dynid-model"));
    w.SetAttribute("/", "format_version", std::int64_t{99});
    w.Close();
  }
  EXPECT_EQ(
      ErrorMessage([&] { ReadModelFile(newer); }),
      newer.string() + ": model format version 99 is not supported (this dynid reads 1 to 2)");

  // Truncated at every tenth of its length: always a clean error, never a crash.
  for (int tenth = 1; tenth < 10; ++tenth) {
    const fs::path cut = dir_ / ("cut" + std::to_string(tenth) + ".h5");
    fs::copy_file(p, cut);
    fs::resize_file(cut, fs::file_size(p) * tenth / 10);
    std::string msg = ErrorMessage([&] { ReadModelFile(cut); });
    EXPECT_EQ(msg.rfind(cut.string() + ": ", 0), 0u) << msg;
  }
}

TEST_F(ModelFileTest, InconsistentNormalisationIsRefusedOnWrite) {
  ModelFile m = Sample();
  m.input_scaling.scale = Eigen::Vector3d::Ones();
  EXPECT_EQ(ErrorMessage([&] { WriteModelFile(dir_ / "m.h5", m); }),
            "/normalization/inputs normalisation has 2 offsets and 3 scales for 2 columns");
  EXPECT_FALSE(fs::exists(dir_ / "m.h5"));
}

}  // namespace
}  // namespace dynid::io
