// A whole file read into a string, with the error every reader of dynid gives.
#ifndef DYNID_CORE_READ_FILE_H_
#define DYNID_CORE_READ_FILE_H_

#include <filesystem>
#include <string>
#include <string_view>

namespace dynid {

// The bytes of `path`. Throws dynid::Error "<path>: cannot open the <what>" (or
// "<path>: cannot open" for an empty `what`) when the file cannot be opened, and
// "<path>: cannot read ..." when reading fails part-way.
std::string ReadFileText(const std::filesystem::path& path, std::string_view what = {});

}  // namespace dynid

#endif  // DYNID_CORE_READ_FILE_H_
