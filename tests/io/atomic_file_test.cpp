#include "dynid/io/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dynid/core/error.h"

namespace dynid::io {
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

}  // namespace
}  // namespace dynid::io
