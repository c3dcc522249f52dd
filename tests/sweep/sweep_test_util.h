// Shared set-up of the sweep tests: a base training configuration on the real Baxter files and
// specs written into a fresh folder.
#ifndef DYNID_TESTS_SWEEP_SWEEP_TEST_UTIL_H_
#define DYNID_TESTS_SWEEP_SWEEP_TEST_UTIL_H_

#include <filesystem>
#include <fstream>
#include <string>

#include "dynid/sweep/results.h"

namespace dynid::sweep_test {

inline std::filesystem::path BaxterDir() {
  return std::filesystem::path(DYNID_SHARED_DIR) / "datasets" / "baxter" / "train";
}

inline std::string Read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

// A small, fast training configuration: an OLS model on two Baxter helices (closed form, no
// epochs), validated on the second file. Sweeps over it take milliseconds per run.
inline std::string OlsBase() {
  return "[model]\nkind = \"ols\"\n[data]\ndir = \"" + BaxterDir().string() +
         "\"\nfiles = [\"sin_XYZ_8s_T2_Tz_4T_r10_ang_vel_torq.csv\", "
         "\"sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv\"]\npast = 1\nfuture = 1\n"
         "on_bad_row = \"skip\"\n[split]\nkind = \"trajectory\"\n";
}

// A small BRNN (GRU 4 per direction) on the same files: a second or so per run.
inline std::string BrnnBase(int epochs) {
  return "[model]\nkind = \"brnn\"\nunits = [4]\n[data]\ndir = \"" + BaxterDir().string() +
         "\"\nfiles = [\"sin_XYZ_8s_T2_Tz_4T_r10_ang_vel_torq.csv\", "
         "\"sin_XYZ_8s_T2_Tz_4T_r5_ang_vel_torq.csv\"]\npast = 2\nfuture = 2\nfraction = 0.5\n"
         "on_bad_row = \"skip\"\n[split]\nkind = \"trajectory\"\n[training]\nepochs = " +
         std::to_string(epochs) + "\nbatch = 64\ncheckpoint_every = 1\n";
}

// The rows of a results table without the columns that hold timings.
inline sweep::Table WithoutTimings(sweep::Table t) {
  for (const char* c : {"wall_seconds", "train_seconds", "train_windows_per_s", "inference_us"}) {
    const int i = t.Find(c);
    if (i < 0) continue;
    t.header.erase(t.header.begin() + i);
    for (auto& r : t.rows) r.erase(r.begin() + i);
  }
  return t;
}

}  // namespace dynid::sweep_test

#endif  // DYNID_TESTS_SWEEP_SWEEP_TEST_UTIL_H_
