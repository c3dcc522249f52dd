#include "dynid/core/read_file.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "dynid/core/error.h"

namespace dynid {

std::string ReadFileText(const std::filesystem::path& path, std::string_view what) {
  const std::string object = what.empty() ? std::string() : fmt::format(" the {}", what);
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw Error(fmt::format("{}: cannot open{} (a folder)", path.string(), object));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open{}", path.string(), object));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(fmt::format("{}: cannot read{}", path.string(), object));
  return text.str();
}

}  // namespace dynid
