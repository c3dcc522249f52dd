#include "dynid/io/atomic_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>

#include "dynid/core/error.h"

namespace dynid::io {
namespace {

void SyncFile(const std::filesystem::path& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;  // nothing to sync; rename reports real problems
  ::fsync(fd);
  ::close(fd);
}

void CreateParent(const std::filesystem::path& path) {
  std::filesystem::path parent = path.parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(parent, ec);
  if (ec) throw Error(fmt::format("{}: cannot create folder: {}", parent.string(), ec.message()));
}

}  // namespace

std::filesystem::path TemporaryPathFor(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path name = path.filename();
  return path.parent_path() /
         fmt::format(".{}.tmp.{}.{}", name.string(), ::getpid(), counter.fetch_add(1));
}

void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write) {
  CreateParent(path);
  const std::filesystem::path tmp = TemporaryPathFor(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
  SyncFile(tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw Error(fmt::format("{}: cannot write: {}", path.string(), ec.message()));
  }
}

void WriteFileAtomic(const std::filesystem::path& path, std::string_view contents) {
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) {
      throw Error(fmt::format("{}: cannot write: {}", path.string(), std::strerror(errno)));
    }
    const size_t written = std::fwrite(contents.data(), 1, contents.size(), f);
    const bool ok = written == contents.size() && std::fflush(f) == 0;
    const int saved = errno;
    std::fclose(f);
    if (!ok) {
      throw Error(fmt::format("{}: cannot write: {}", path.string(), std::strerror(saved)));
    }
  });
}

}  // namespace dynid::io
