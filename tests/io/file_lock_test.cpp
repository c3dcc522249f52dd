#include "dynid/io/file_lock.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <utility>

#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::io {
namespace {

namespace fs = std::filesystem;

// flock(2) locks belong to the open file description: a second FileLock on the same path in
// this process conflicts with the first as another process's would.
TEST(FileLockTest, TryFailsWhileAnotherHolderHasTheLock) {
  const fs::path dir = test_support::FreshTestDir("dynid_file_lock");
  const fs::path path = dir / ".lock";
  EXPECT_FALSE(FileLock::IsHeld(path));  // no file yet
  FileLock first(path, FileLock::Mode::kTry);
  EXPECT_TRUE(first.held());
  EXPECT_GE(first.fd(), 0);
  EXPECT_TRUE(fs::exists(path));  // created
  EXPECT_TRUE(FileLock::IsHeld(path));
  const FileLock second(path, FileLock::Mode::kTry);
  EXPECT_FALSE(second.held());
  EXPECT_GE(second.fd(), 0);
}

TEST(FileLockTest, DestroyingTheHolderReleasesTheLock) {
  const fs::path path = test_support::FreshTestDir("dynid_file_lock") / ".lock";
  {
    const FileLock lock(path, FileLock::Mode::kWait);
    EXPECT_TRUE(lock.held());
    EXPECT_TRUE(FileLock::IsHeld(path));
  }
  EXPECT_TRUE(fs::exists(path));  // the file stays; only the lock goes
  EXPECT_FALSE(FileLock::IsHeld(path));
  const FileLock again(path, FileLock::Mode::kTry);
  EXPECT_TRUE(again.held());
}

TEST(FileLockTest, MovesTransferTheLock) {
  const fs::path dir = test_support::FreshTestDir("dynid_file_lock");
  FileLock a(dir / "a.lock", FileLock::Mode::kTry);
  const int fd = a.fd();
  FileLock b(std::move(a));
  EXPECT_EQ(b.fd(), fd);
  EXPECT_TRUE(b.held());
  EXPECT_EQ(a.fd(), -1);  // NOLINT(bugprone-use-after-move): the moved-from state is specified
  EXPECT_FALSE(a.held());
  EXPECT_TRUE(FileLock::IsHeld(dir / "a.lock"));

  // Move assignment releases the target's own lock first.
  FileLock c(dir / "c.lock", FileLock::Mode::kTry);
  ASSERT_TRUE(c.held());
  c = std::move(b);
  EXPECT_EQ(c.fd(), fd);
  EXPECT_TRUE(c.held());
  EXPECT_FALSE(FileLock::IsHeld(dir / "c.lock"));
  EXPECT_TRUE(FileLock::IsHeld(dir / "a.lock"));
}

TEST(FileLockTest, AnUnopenablePathThrowsNamingIt) {
  const fs::path path = test_support::FreshTestDir("dynid_file_lock") / "no_such_dir" / ".lock";
  try {
    FileLock lock(path, FileLock::Mode::kTry);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()),
                ::testing::StartsWith(path.string() + ": cannot open lock file: "));
  }
  EXPECT_FALSE(FileLock::IsHeld(path));
}

}  // namespace
}  // namespace dynid::io
