// Errors that reach a user: one exception type whose message is a complete, single-line
// description of what is wrong (file, line and column where there are such things).
#ifndef DYNID_CORE_ERROR_H_
#define DYNID_CORE_ERROR_H_

#include <stdexcept>
#include <string>

namespace dynid {

// Thrown for bad input (files, options, shapes). The CLI prints what() and exits non-zero.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace dynid

#endif  // DYNID_CORE_ERROR_H_
