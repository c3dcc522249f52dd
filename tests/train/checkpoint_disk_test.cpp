// Issue 19: train's checkpoint (HDF5) on a full disk crashed inside HDF5 at exit. Here the
// disk is "full" through the file-size limit the program inherits: the run fails with one
// line naming the checkpoint, and leaves neither it nor a temporary file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/cli.h"
#include "common/file_size_limit.h"
#include "common/temp_dir.h"

namespace dynid::train {
namespace {

namespace fs = std::filesystem;

TEST(CheckpointDiskTest, FullDiskAtCheckpointFailsCleanly) {
  const fs::path dir = test_support::FreshTestDir("dynid_checkpoint_disk");
  {
    std::ofstream data(dir / "run.csv");
    data << "u y\n";
    for (int k = 0; k < 60; ++k) data << 0.01 * k << " " << 0.02 * k * k << "\n";
  }
  std::ofstream(dir / "mlp.toml") << R"([model]
kind = "mlp"
hidden = [4]
[data]
dir = "."
inputs = ["u"]
outputs = ["y"]
past = 1
future = 0
[training]
epochs = 3
checkpoint_every = 1
)";
  test_support::CliRun run;
  {
    test_support::FileSizeLimit limit(1024);  // the checkpoint needs several KB
    run = test_support::RunDynid("train --config '" + (dir / "mlp.toml").string() + "' --out '" +
                                 (dir / "out").string() + "'");
  }
  EXPECT_EQ(run.exit_code, 1) << run.out;
  const std::string line =
      "dynid: error: " + (dir / "out/checkpoint.h5").string() + ": cannot write: File too large\n";
  ASSERT_GE(run.out.size(), line.size()) << run.out;
  EXPECT_EQ(run.out.substr(run.out.size() - line.size()), line) << run.out;
  std::vector<std::string> left;
  if (fs::exists(dir / "out")) {
    for (const auto& e : fs::directory_iterator(dir / "out")) {
      left.push_back(e.path().filename().string());
    }
  }
  EXPECT_EQ(left, std::vector<std::string>{}) << run.out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dynid::train
