// A fresh folder per test under the system temporary directory, named after the test (and the
// process, so parallel ctest runs never share one): FreshTestDir, kept afterwards for a look, or
// TempDir, removed when it goes out of scope.
#ifndef DYNID_TESTS_COMMON_TEMP_DIR_H_
#define DYNID_TESTS_COMMON_TEMP_DIR_H_

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace dynid::test_support {

// <tmp>/<prefix>_<pid>_<test name>, emptied and created.
inline std::filesystem::path FreshTestDir(const std::string& prefix) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      (prefix + "_" + std::to_string(getpid()) + "_" +
       ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// <tmp>/<prefix>_<pid>_<n>_<test name> (n counts the folders of this process), created, and
// removed with everything in it by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "dynid") {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            (prefix + "_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + "_" +
             (info != nullptr ? std::string(info->name()) : std::string("x")));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string path() const { return path_.string(); }
  // Writes `content` verbatim to <dir>/<name> and returns its path.
  std::string Write(const std::string& name, const std::string& content) const {
    const std::string p = (path_ / name).string();
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_TEMP_DIR_H_
