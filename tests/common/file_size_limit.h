// An injected write failure for disk-full tests: with RLIMIT_FSIZE set, write(2) past `bytes`
// fails with EFBIG (SIGXFSZ ignored), as a full disk fails with ENOSPC. Child processes (the
// CLI) inherit both; the old limit is restored when the object goes.
#ifndef DYNID_TESTS_COMMON_FILE_SIZE_LIMIT_H_
#define DYNID_TESTS_COMMON_FILE_SIZE_LIMIT_H_

#include <sys/resource.h>

#include <csignal>

namespace dynid::test_support {

class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit r = old_;
    r.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &r);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, SIG_DFL);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit old_{};
};

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_FILE_SIZE_LIMIT_H_
