// A fresh folder per test under the system temporary directory, named after the test (and the
// process, so parallel ctest runs never share one).
#ifndef DYNID_TESTS_COMMON_TEMP_DIR_H_
#define DYNID_TESTS_COMMON_TEMP_DIR_H_

#include <unistd.h>

#include <filesystem>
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

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_TEMP_DIR_H_
