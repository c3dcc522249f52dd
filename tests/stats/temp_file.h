// A text file in the system's temporary folder, removed when the object goes out of scope.
#ifndef DYNID_TESTS_STATS_TEMP_FILE_H_
#define DYNID_TESTS_STATS_TEMP_FILE_H_

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace dynid::stats::testing {

class TempFile {
 public:
  TempFile(const std::string& name, const std::string& contents)
      : path_(std::filesystem::temp_directory_path() /
              ("dynid_stats_" + std::to_string(::getpid()) + "_" + name)) {
    std::ofstream(path_) << contents;
  }
  ~TempFile() {
    std::error_code ignored;
    std::filesystem::remove(path_, ignored);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  std::string path() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

// The unequal-n example of algorithms.md §2 as a results table (A, B, C, D; 19 runs).
inline std::string UnequalExampleCsv() {
  return "model,seed,rmse\n"
         "A,1,4.1\nA,2,3.9\nA,3,4.5\nA,4,4.4\nA,5,4.0\n"
         "B,1,4.6\nB,2,4.8\nB,3,5.1\nB,4,4.9\n"
         "C,1,5.6\nC,2,5.2\nC,3,5.9\nC,4,5.4\nC,5,5.7\nC,6,5.5\n"
         "D,1,4.3\nD,2,4.7\nD,3,4.4\nD,4,4.6\n";
}

}  // namespace dynid::stats::testing

#endif  // DYNID_TESTS_STATS_TEMP_FILE_H_
