// libFuzzer target: the HDF5 data reader (data::ReadHdf5File, layouts A and B) on arbitrary
// bytes written to an in-memory file; bad rows are skipped or refused by the first byte.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "dynid/core/error.h"
#include "dynid/data/hdf5_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static dynid::fuzz::MemoryFile file;
  const std::string& path = file.Write(data, size);
  dynid::data::ReadOptions options;
  options.on_bad_row = size > 0 && (data[size - 1] & 1) ? dynid::data::OnBadRow::kSkip
                                                        : dynid::data::OnBadRow::kError;
  try {
    std::vector<dynid::data::TrajectorySummary> summaries;
    std::vector<dynid::data::Trajectory> t = dynid::data::ReadHdf5File(path, options, &summaries);
    if (t.size() != summaries.size()) __builtin_trap();
  } catch (const dynid::Error& e) {
    if (std::getenv("DYNID_FUZZ_VERBOSE") != nullptr) std::fprintf(stderr, "%s\n", e.what());
  }
  return 0;
}
