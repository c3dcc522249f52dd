// Shared by the fuzz targets: the input as a file HDF5 can open by name.
#ifndef DYNID_FUZZ_FUZZ_UTIL_H_
#define DYNID_FUZZ_FUZZ_UTIL_H_

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace dynid::fuzz {

// A file in /dev/shm (memory; HDF5 resolves the real path of what it opens, so a memfd's
// /proc/self/fd/N does not do), unique to the process and removed at exit.
class MemoryFile {
 public:
  MemoryFile() {
    const char* dir = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    path_ = std::string(dir) + "/dynid-fuzz-" + std::to_string(::getpid()) + ".h5";
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd_ < 0) std::abort();
  }
  ~MemoryFile() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;

  // Replaces the content with `data`; returns the path.
  const std::string& Write(const std::uint8_t* data, std::size_t size) {
    if (::ftruncate(fd_, 0) != 0) std::abort();
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) std::abort();
      done += static_cast<std::size_t>(n);
    }
    return path_;
  }

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace dynid::fuzz

#endif  // DYNID_FUZZ_FUZZ_UTIL_H_
