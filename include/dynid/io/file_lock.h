// Advisory whole-file locks (flock(2)) for folders that several processes may write: a sweep's
// run folders and results table, a training run's output folder. The lock is released when the
// object is destroyed or the process dies (kill -9 included), so a crashed holder never leaves
// a stale lock behind.
#ifndef DYNID_IO_FILE_LOCK_H_
#define DYNID_IO_FILE_LOCK_H_

#include <filesystem>

namespace dynid::io {

class FileLock {
 public:
  enum class Mode { kWait, kTry };
  // Opens (creating) `path` and takes an exclusive lock on it. With kTry, held() is false when
  // another process holds it; with kWait the call blocks until the lock is free. Throws
  // dynid::Error naming the path when the file cannot be opened.
  FileLock(const std::filesystem::path& path, Mode mode);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;

  bool held() const { return held_; }
  int fd() const { return fd_; }

  // True when some process holds a lock on `path` (the file exists and cannot be locked now).
  static bool IsHeld(const std::filesystem::path& path);

 private:
  int fd_ = -1;
  bool held_ = false;
};

}  // namespace dynid::io

#endif  // DYNID_IO_FILE_LOCK_H_
