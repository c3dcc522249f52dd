#include "dynid/core/atomic_file.h"

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dynid/core/error.h"

namespace dynid {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("dynid_atomic_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  size_t FilesIn(const fs::path& d) {
    size_t n = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(d)) ++n;
    return n;
  }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WritesAndReplacesCreatingFolders) {
  const fs::path p = dir_ / "a" / "b.txt";
  WriteFileAtomic(p, "first");
  EXPECT_EQ(ReadAll(p), "first");
  WriteFileAtomic(p, "second, longer");
  EXPECT_EQ(ReadAll(p), "second, longer");
  EXPECT_EQ(FilesIn(p.parent_path()), 1u);  // no temporary left behind
}

// A writer that fails half-way leaves the old file intact and no temporary file.
TEST_F(AtomicFileTest, FailedWriteKeepsOldContents) {
  const fs::path p = dir_ / "model.h5";
  WriteFileAtomic(p, "good");
  EXPECT_THROW(WriteAtomically(p,
                               [](const fs::path& tmp) {
                                 std::ofstream(tmp) << "half";
                                 throw std::runtime_error("crash mid-write");
                               }),
               std::runtime_error);
  EXPECT_EQ(ReadAll(p), "good");
  EXPECT_EQ(FilesIn(dir_), 1u);
}

TEST_F(AtomicFileTest, UnwritableFolderIsNamed) {
  fs::create_directories(dir_);
  const fs::path blocker = dir_ / "file";
  WriteFileAtomic(blocker, "x");
  try {
    WriteFileAtomic(blocker / "sub" / "out.txt", "y");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find((blocker / "sub").string() + ": cannot create folder"),
              std::string::npos)
        << e.what();
  }
}

// A writer killed between write and rename (SIGKILL) leaves its temporary behind; the next
// write into the folder removes it. Temporaries of live processes and of other hosts stay.
TEST_F(AtomicFileTest, NextWriteSweepsADeadWritersTemporary) {
  fs::create_directories(dir_);
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);  // reaped: the pid names no process now
  const std::string name = TemporaryPathFor(dir_ / "checkpoint.h5").filename().string();
  // ".checkpoint.h5.tmp.<host>.<pid>.<n>": swap in the dead child's pid, the parent's (alive),
  // and another host's.
  const std::size_t pid_end = name.rfind('.');
  const std::size_t pid_start = name.rfind('.', pid_end - 1) + 1;
  auto with_pid = [&](long pid) {
    return name.substr(0, pid_start) + std::to_string(pid) + name.substr(pid_end);
  };
  const fs::path dead = dir_ / with_pid(child);
  const fs::path alive = dir_ / with_pid(::getppid());
  const fs::path old_style = dir_ / (".model.h5.tmp." + std::to_string(child) + ".0");
  const fs::path other_host = dir_ / (".model.h5.tmp.elsewhere." + std::to_string(child) + ".0");
  for (const fs::path& p : {dead, alive, old_style, other_host}) std::ofstream(p) << "partial";
  WriteFileAtomic(dir_ / "checkpoint.h5", "new");
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_FALSE(fs::exists(old_style));
  EXPECT_TRUE(fs::exists(alive));
  EXPECT_TRUE(fs::exists(other_host));
  EXPECT_EQ(SweepStaleTemporaries(dir_), 0);
}

// Issue 19 probe: on a nearly full disk train left model.h5 without its metrics, identify its
// --out without --residuals. A set's files go together.
TEST_F(AtomicFileTest, OutputSetLeavesNoneWhenOneFails) {
  {
    OutputSet set;
    set.Write(dir_ / "model.h5", "model");
    EXPECT_THROW(
        set.WriteWith(dir_ / "metrics.json", [](const fs::path&) { throw Error("disk full"); }),
        Error);
  }
  EXPECT_FALSE(fs::exists(dir_ / "model.h5"));
  EXPECT_EQ(FilesIn(dir_), 0u);
  {
    OutputSet set;
    set.Write(dir_ / "model.h5", "model");
    set.Write(dir_ / "metrics.json", "{}");
    set.Commit();
  }
  EXPECT_EQ(ReadAll(dir_ / "model.h5"), "model");
  EXPECT_EQ(FilesIn(dir_), 2u);
}

TEST_F(AtomicFileTest, OutputThatIsAnInputIsRefusedByIdentity) {
  fs::create_directories(dir_ / "sub");
  const fs::path input = dir_ / "sub" / "run.csv";
  WriteFileAtomic(input, "q\n1\n");
  fs::create_hard_link(input, dir_ / "link.csv");
  const fs::path inputs[] = {input};
  // A different spelling and a hard link are the same file.
  for (const fs::path& out : {dir_ / "sub" / "." / "run.csv", dir_ / "link.csv"}) {
    try {
      CheckNotAnInput(out, inputs);
      FAIL() << out;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), out.string() + ": refusing to overwrite an input file (" +
                                           input.string() + "); choose another --out");
    }
  }
  WriteFileAtomic(dir_ / "other.csv", "q\n2\n");
  EXPECT_NO_THROW(CheckNotAnInput(dir_ / "other.csv", inputs));
  EXPECT_NO_THROW(CheckNotAnInput(dir_ / "new.csv", inputs));
}

}  // namespace
}  // namespace dynid
