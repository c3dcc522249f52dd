// libFuzzer target: the strict TOML loader and the training configuration built from it
// (io::Config::FromString, train::TrainConfig::FromConfig, CheckAllUsed, IsValid).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "dynid/core/error.h"
#include "dynid/io/config.h"
#include "dynid/train/train_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    dynid::io::Config config = dynid::io::Config::FromString(text, "fuzz.toml", "/nonexistent");
    dynid::train::TrainConfig train = dynid::train::TrainConfig::FromConfig(config);
    config.CheckAllUsed();
    std::string error;
    train.IsValid(&error);
  } catch (const dynid::Error& e) {
    if (std::getenv("DYNID_FUZZ_VERBOSE") != nullptr) std::fprintf(stderr, "%s\n", e.what());
  }
  return 0;
}
