// Shared by the fuzz targets: the input as a file HDF5 can open by name.
#ifndef DYNID_FUZZ_FUZZ_UTIL_H_
#define DYNID_FUZZ_FUZZ_UTIL_H_

#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace dynid::fuzz {

// An anonymous in-memory file (memfd), reached as /proc/self/fd/N: nothing is left on disk
// and no disk I/O slows the run.
class MemoryFile {
 public:
  MemoryFile() {
    fd_ = ::memfd_create("dynid-fuzz.h5", MFD_CLOEXEC);
    if (fd_ < 0) std::abort();
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemoryFile() { ::close(fd_); }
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
