// Where the tests of the stats module find the shared reference data: the DYNID_SHARED_DIR
// environment variable when set (ctest sets it), else the compile-time DYNID_SHARED_DIR.
#ifndef DYNID_TESTS_STATS_TEST_PATHS_H_
#define DYNID_TESTS_STATS_TEST_PATHS_H_

#include <cstdlib>
#include <string>

namespace dynid::stats::testing {

inline std::string SharedDir() {
  const char* env = std::getenv("DYNID_SHARED_DIR");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string(DYNID_SHARED_DIR);
}

}  // namespace dynid::stats::testing

#endif  // DYNID_TESTS_STATS_TEST_PATHS_H_
