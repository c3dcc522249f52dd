// libFuzzer target: the model-file loader (io::ReadModelFile) on arbitrary bytes written to an
// in-memory file. Refusals are dynid::Error; anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "dynid/core/error.h"
#include "dynid/io/model_file.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static dynid::fuzz::MemoryFile file;
  const std::string& path = file.Write(data, size);
  try {
    dynid::io::ModelFile m = dynid::io::ReadModelFile(path);
    for (const auto& [name, w] : m.weights) {
      if (w.size() < 0) __builtin_trap();
    }
  } catch (const dynid::Error& e) {
    if (std::getenv("DYNID_FUZZ_VERBOSE") != nullptr) std::fprintf(stderr, "%s\n", e.what());
  }
  return 0;
}
