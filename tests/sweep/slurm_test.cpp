// The Slurm backend against a real one-node cluster (scripts/slurm-local.sh, started by ctest's
// slurm_cluster fixture; SLURM_CONF points at it).
#include "dynid/sweep/slurm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "common/cli.h"
#include "common/temp_dir.h"
#include "dynid/sweep/results.h"
#include "sweep/sweep_test_util.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;
using test_support::RunDynid;
using ::testing::HasSubstr;

class SlurmSweepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    setenv("SLURM_CONF", DYNID_SLURM_CONF, 1);
    dir_ = test_support::FreshTestDir("dynid_slurm");
  }
  fs::path dir_;
};

TEST(SlurmIndices, CompressedAsSbatchWritesThem) {
  EXPECT_EQ(CompressIndices({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(CompressIndices({3}), "3");
  EXPECT_EQ(CompressIndices({}), "");
}

// Done when (issue 13): the CI-sized window sweep on Slurm gives the results.csv of the local
// backend in every column but the timings.
TEST_F(SlurmSweepTest, CiWindowSweepOnSlurmEqualsTheLocalRun) {
  const std::string spec =
      "'" + (fs::path(DYNID_SOURCE_DIR) / "experiments/baxter/window_sweep_ci.toml").string() + "'";
  const fs::path local = dir_ / "local", slurm = dir_ / "slurm";
  const auto l = RunDynid("sweep run --quiet --jobs 2 --threads 1 --spec " + spec + " --out '" +
                          local.string() + "'");
  ASSERT_EQ(l.exit_code, 0) << l.out;
  const auto s = RunDynid("sweep run --backend slurm --max-parallel 2 --threads 1 --spec " + spec +
                          " --out '" + slurm.string() + "'");
  ASSERT_EQ(s.exit_code, 0) << s.out;
  EXPECT_THAT(s.out, HasSubstr("submitted 8 runs as Slurm job"));
  const auto st = RunDynid("sweep status '" + slurm.string() + "'");
  EXPECT_THAT(st.out, HasSubstr("of 8 runs"));
  const auto w = RunDynid("sweep wait --poll 0.2 --timeout 600 '" + slurm.string() + "'");
  ASSERT_EQ(w.exit_code, 0) << w.out;
  EXPECT_THAT(w.out, HasSubstr("8 done, 0 failed, 0 left of 8 runs"));
  // Every task wrote its Slurm log, and the array went through sbatch with the throttle.
  EXPECT_THAT(RunDynid("sweep status '" + slurm.string() + "'").out,
              HasSubstr("8 done / 0 running / 0 failed / 0 left of 8 runs (0 queued on Slurm)"));
  const Table a = sweep_test::WithoutTimings(ReadCsvFile(local / "results.csv", false));
  const Table b = sweep_test::WithoutTimings(ReadCsvFile(slurm / "results.csv", false));
  EXPECT_EQ(a.header, b.header);
  ASSERT_EQ(a.rows.size(), 16u);
  EXPECT_EQ(a.rows, b.rows);
  // Submitting again finds nothing to do.
  EXPECT_THAT(RunDynid("sweep run --backend slurm --spec " + spec + " --out '" + slurm.string() + "'")
                  .out,
              HasSubstr("nothing to submit"));
}

// A task that dies (here: its run folder's definition removed) leaves its run pending;
// resubmitting continues the partly failed array with only that run.
TEST_F(SlurmSweepTest, ResubmittingContinuesAPartlyFinishedArray) {
  sweep_test::WriteText(dir_ / "base.toml", sweep_test::OlsBase());
  sweep_test::WriteText(dir_ / "spec.toml",
                        "base = \"base.toml\"\n[axes]\n\"model.ridge\" = [0.0, 1.0, 2.0]\n");
  const fs::path out = dir_ / "out";
  // The whole sweep on Slurm first.
  ASSERT_EQ(RunDynid("sweep run --backend slurm --spec '" + (dir_ / "spec.toml").string() +
                     "' --out '" + out.string() + "' --wait --quiet")
                .exit_code,
            0);
  fs::remove(out / "runs/r0001/rows.csv");  // as if its task had been cancelled
  RebuildResults(out);
  const auto again = RunDynid("sweep run --backend slurm --wait --quiet --spec '" +
                              (dir_ / "spec.toml").string() + "' --out '" + out.string() + "'");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_THAT(again.out, HasSubstr("submitted 1 runs as Slurm job"));
  EXPECT_THAT(again.out, HasSubstr("3 done, 0 failed, 0 left of 3 runs"));
  EXPECT_EQ(ReadCsvFile(out / "results.csv", false).rows.size(), 3u);
}

}  // namespace
}  // namespace dynid::sweep
