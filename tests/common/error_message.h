// The message of the dynid::Error a call throws, for tests that assert exact messages.
#ifndef DYNID_TESTS_COMMON_ERROR_MESSAGE_H_
#define DYNID_TESTS_COMMON_ERROR_MESSAGE_H_

#include <functional>
#include <string>

#include "dynid/core/error.h"

namespace dynid::test_support {

// e.what() of the dynid::Error that f() throws, or "(no error)" when it returns normally.
inline std::string ErrorMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_ERROR_MESSAGE_H_
