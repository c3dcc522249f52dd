// libFuzzer target: the delimited-text parser behind data::ReadTextFile, with the delimiter,
// header and bad-row options taken from the first input byte. Any exception other than
// dynid::Error, any crash or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "dynid/core/error.h"
#include "dynid/data/text_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  dynid::data::ReadOptions options;
  const std::uint8_t mode = data[0];
  options.delimiter = static_cast<dynid::data::Delimiter>(mode % 3);
  options.header = static_cast<dynid::data::HeaderMode>((mode / 3) % 3);
  options.on_bad_row =
      (mode & 0x80) != 0 ? dynid::data::OnBadRow::kSkip : dynid::data::OnBadRow::kError;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    dynid::data::TrajectorySummary summary;
    dynid::data::Trajectory t = dynid::data::ParseText(text, "fuzz.csv", options, &summary);
    if (t.values.cols() != static_cast<Eigen::Index>(t.columns.size())) __builtin_trap();
  } catch (const dynid::Error& e) {
    if (std::getenv("DYNID_FUZZ_VERBOSE") != nullptr) std::fprintf(stderr, "%s\n", e.what());
  }
  return 0;
}
