// Every command that writes, on a full disk (issue 19): the write fails with one line naming
// the file and the system's reason, the exit code is 1 (no crash), and the output folder holds
// no new file, complete or partial, and no temporary. The fault is injected with the file-size
// limit (RLIMIT_FSIZE = 0, SIGXFSZ ignored: every write fails with EFBIG, as one to a full disk
// fails with ENOSPC), which needs neither root nor a tmpfs mount.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/temp_dir.h"

namespace dynid::io {
namespace {

namespace fs = std::filesystem;
using test_support::CliRun;
using test_support::RunDynid;
using test_support::RunDynidOnFullDisk;

const std::string kShared = DYNID_SHARED_DIR;
const std::string kSource = DYNID_SOURCE_DIR;

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

// The files under `dir` (hidden ones too, not folders: a command may have made its output
// folder before the write failed), sorted; empty if it does not exist.
std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec)) {
    if (!e.is_directory()) names.push_back(fs::relative(e.path(), dir).string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

class FullDiskCliTest : public ::testing::Test {
 protected:
  // Inputs made once, without a limit: recordings u0 u1 y and a GRU trained on them, and a
  // simulated joint module with its identification.
  static void SetUpTestSuite() {
    dir_ =
        new fs::path(fs::temp_directory_path() / ("dynid_full_disk_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_ / "data");
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int f = 0; f < 2; ++f) {
      std::ofstream out(*dir_ / "data" / ("run" + std::to_string(f) + ".csv"));
      out.precision(17);
      out << "u0 u1 y\n";
      for (int k = 0; k < 300; ++k) {
        const double u0 = u(rng), u1 = u(rng);
        out << u0 << " " << u1 << " " << u0 + 0.5 * u1 << "\n";
      }
    }
    std::ofstream(*dir_ / "gru.toml") << "[model]\nkind = \"gru\"\nunits = [4]\n[data]\n"
                                         "dir = \"data\"\ninputs = [\"u*\"]\noutputs = [\"y\"]\n"
                                         "past = 2\nfuture = 0\n[split]\nkind = \"trajectory\"\n"
                                         "[training]\nepochs = 1\n";
    setup_log_ = new std::string;
    Prepare("train --quiet --config " + Q(*dir_ / "gru.toml") + " --out " + Q(*dir_ / "model"));
    Prepare("simulate joint_module --quick --quiet --set output.format=csv --out " +
            Q(*dir_ / "sim"));
    Prepare("identify --config " +
            Q(kSource + "/experiments/joint_module/identify_simulated.toml") +
            " --set data.dir=" + Q(*dir_ / "sim") + " --set validation.dir=" + Q(*dir_ / "sim") +
            " --out " + Q(*dir_ / "identify.json"));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete setup_log_;
  }
  static void Prepare(const std::string& args) {
    const CliRun r = RunDynid(args);
    if (r.exit_code != 0) *setup_log_ += "dynid " + args + ":\n" + r.out;
  }

  void SetUp() override {
    ASSERT_EQ(*setup_log_, "");
    out_ = test_support::FreshTestDir("dynid_full_disk_out");
  }
  void TearDown() override { fs::remove_all(out_); }

  // Runs `args` on a full disk: exit 1, one error line that names `file` and the reason, and
  // nothing new under out_.
  void ExpectCleanFailure(const std::string& args, const fs::path& file) {
    const std::vector<std::string> before = Entries(out_);
    const CliRun r = RunDynidOnFullDisk(0, args);
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("dynid: error: " + file.string() + ": "), std::string::npos)
        << args << "\n"
        << r.out;
    EXPECT_NE(r.out.find("File too large"), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(Entries(out_), before) << args << "\n" << r.out;
  }

  static fs::path* dir_;
  static std::string* setup_log_;
  fs::path out_;
};

fs::path* FullDiskCliTest::dir_ = nullptr;
std::string* FullDiskCliTest::setup_log_ = nullptr;

TEST_F(FullDiskCliTest, Predict) {
  ExpectCleanFailure("predict --model " + Q(*dir_ / "model/model.h5") + " --data " +
                         Q(*dir_ / "data/run0.csv") + " --out " + Q(out_ / "p.csv"),
                     out_ / "p.csv");
}

TEST_F(FullDiskCliTest, ExportEveryFormat) {
  for (const char* format : {"c", "cpp", "json"}) {
    ExpectCleanFailure("export --model " + Q(*dir_ / "model/model.h5") + " --format " + format +
                           " --name m --out " + Q(out_ / "m.out"),
                       out_ / "m.out");
  }
}

TEST_F(FullDiskCliTest, DataConvertToTextAndHdf5) {
  ExpectCleanFailure("data convert " + Q(*dir_ / "data") + " --out " + Q(out_ / "csv"),
                     out_ / "csv" / "run0.csv");
  ExpectCleanFailure("data convert " + Q(*dir_ / "data") + " --out " + Q(out_ / "d.h5"),
                     out_ / "d.h5");
}

// The run's folder, made by train and holding only its lock file when model.h5 fails, goes.
TEST_F(FullDiskCliTest, Train) {
  ExpectCleanFailure("train --quiet --config " + Q(*dir_ / "gru.toml") + " --out " + Q(out_ / "t"),
                     out_ / "t" / "model.h5");
  EXPECT_FALSE(fs::exists(out_ / "t"));
}

TEST_F(FullDiskCliTest, Rbd) {
  ExpectCleanFailure("rbd --urdf " + Q(kShared + "/robots/baxter/baxter.urdf") +
                         " --base left_arm_mount --tip left_hand --data " +
                         Q(kShared + "/datasets/baxter/train/Random_ang_vel_torq.csv") + " --out " +
                         Q(out_ / "rbd"),
                     out_ / "rbd" / "Random_ang_vel_torq.csv");
}

TEST_F(FullDiskCliTest, Excite) {
  std::ofstream(out_ / "excite.toml")
      << "[trajectory]\nharmonics = 2\nperiod = 2.0\nrate = 100.0\n[joints]\nnames = [\"j\"]\n"
         "q_min = -2.0\nq_max = 2.0\nqd_max = 3.0\nqdd_max = 15.0\n[model]\n"
         "kind = \"single_joint\"\nfriction = \"coulomb_viscous\"\n[optimizer]\nseed = 1\n"
         "global_evaluations = 50\nlocal_evaluations = 50\nrandom_starts = 2\n";
  ExpectCleanFailure("excite --config " + Q(out_ / "excite.toml") + " --out " + Q(out_ / "e.csv"),
                     out_ / "e.csv");
}

TEST_F(FullDiskCliTest, IdentifyAndItsResiduals) {
  const std::string args =
      "identify --config " + Q(kSource + "/experiments/joint_module/identify_simulated.toml") +
      " --set data.dir=" + Q(*dir_ / "sim") + " --set validation.dir=" + Q(*dir_ / "sim");
  ExpectCleanFailure(args + " --out " + Q(out_ / "id.json"), out_ / "id.json");
  ExpectCleanFailure(args + " --residuals " + Q(out_ / "res.csv"), out_ / "res.csv");
}

TEST_F(FullDiskCliTest, Observe) {
  ExpectCleanFailure("observe --data " + Q(*dir_ / "sim/validation.csv") + " --params " +
                         Q(*dir_ / "identify.json") + " --out " + Q(out_ / "r.csv"),
                     out_ / "r.csv");
}

TEST_F(FullDiskCliTest, Simulate) {
  const std::vector<std::string> before = Entries(out_);
  const CliRun r = RunDynidOnFullDisk(
      0, "simulate joint_module --quick --quiet --set output.format=csv --out " + Q(out_ / "s"));
  EXPECT_EQ(r.exit_code, 1) << r.out;
  // The message names the file, not a temporary of it.
  EXPECT_NE(r.out.find("dynid: error: " + (out_ / "s").string() + "/"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(".tmp."), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
  EXPECT_EQ(Entries(out_), before);
}

}  // namespace
}  // namespace dynid::io
