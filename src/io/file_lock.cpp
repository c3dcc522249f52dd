#include "dynid/io/file_lock.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "dynid/core/error.h"

namespace dynid::io {

FileLock::FileLock(const std::filesystem::path& path, Mode mode) {
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw Error(fmt::format("{}: cannot open lock file: {}", path.string(), ErrnoMessage(errno)));
  }
  int rc;
  do {
    rc = ::flock(fd_, LOCK_EX | (mode == Mode::kTry ? LOCK_NB : 0));
  } while (rc != 0 && errno == EINTR);
  held_ = rc == 0;
  if (!held_ && errno != EWOULDBLOCK) {
    const int saved = errno;
    ::close(fd_);
    fd_ = -1;
    throw Error(fmt::format("{}: cannot lock: {}", path.string(), ErrnoMessage(saved)));
  }
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the descriptor releases the lock
}

FileLock::FileLock(FileLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), held_(std::exchange(other.held_, false)) {}

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    held_ = std::exchange(other.held_, false);
  }
  return *this;
}

bool FileLock::IsHeld(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);
  return !free;
}

}  // namespace dynid::io
