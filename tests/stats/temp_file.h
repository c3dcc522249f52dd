// A text file in a temporary folder of its own, removed when the object goes out of scope.
#ifndef DYNID_TESTS_STATS_TEMP_FILE_H_
#define DYNID_TESTS_STATS_TEMP_FILE_H_

#include <string>
#include <vector>

#include "common/temp_dir.h"
#include "dynid/stats/group.h"

namespace dynid::stats::testing {

class TempFile {
 public:
  TempFile(const std::string& name, const std::string& contents)
      : path_(dir_.Write(name, contents)) {}
  std::string path() const { return path_; }

 private:
  test_support::TempDir dir_{"dynid_stats"};  // before path_: constructed first
  std::string path_;
};

// The unequal-n example of algorithms.md §2 (A, B, C, D; 19 values). Reference:
// algorithms.md (scipy 1.10) and scipy 1.10.1 (/usr/bin/python3):
//   r = scipy.stats.f_oneway(A, B, C, D)  -> F 35.678303577354484, p 4.5487887052515824e-07
//   two-pass numpy sums                   -> SSB 5.658578947368421, SSW 0.7930000000000004
inline std::vector<Group> UnequalExample() {
  return {{"A", {4.1, 3.9, 4.5, 4.4, 4.0}},
          {"B", {4.6, 4.8, 5.1, 4.9}},
          {"C", {5.6, 5.2, 5.9, 5.4, 5.7, 5.5}},
          {"D", {4.3, 4.7, 4.4, 4.6}}};
}

// The same example as a results table.
inline std::string UnequalExampleCsv() {
  return "model,seed,rmse\n"
         "A,1,4.1\nA,2,3.9\nA,3,4.5\nA,4,4.4\nA,5,4.0\n"
         "B,1,4.6\nB,2,4.8\nB,3,5.1\nB,4,4.9\n"
         "C,1,5.6\nC,2,5.2\nC,3,5.9\nC,4,5.4\nC,5,5.7\nC,6,5.5\n"
         "D,1,4.3\nD,2,4.7\nD,3,4.4\nD,4,4.6\n";
}

}  // namespace dynid::stats::testing

#endif  // DYNID_TESTS_STATS_TEMP_FILE_H_
