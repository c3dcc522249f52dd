#include "dynid/core/atomic_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>

#include "dynid/core/error.h"

namespace dynid {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kTmpMark = ".tmp.";

// fsync a file or a folder; a folder's fsync makes a rename in it durable.
bool Sync(const fs::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

void CreateParent(const fs::path& path) {
  const fs::path parent = path.parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw Error(fmt::format("{}: cannot create folder: {}", parent.string(), ec.message()));
}

const std::string& HostName() {
  static const std::string host = [] {
    char buf[256] = {};
    if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return std::string("host");
    std::string h(buf);
    for (char& c : h) {
      if (c == '.' || c == '/') c = '_';  // the name is split on '.'
    }
    return h;
  }();
  return host;
}

// Parses ".<name>.tmp.<host>.<pid>.<n>" (and the older ".<name>.tmp.<pid>.<n>", which named no
// host). Returns the pid when the file is a temporary of this host, else 0.
std::int64_t LocalWriterPid(const std::string& file) {
  if (file.size() < 2 || file[0] != '.') return 0;
  const std::size_t mark = file.rfind(kTmpMark);
  if (mark == std::string::npos || mark == 0) return 0;
  const std::string_view whole = file;
  std::string_view rest = whole.substr(mark + kTmpMark.size());
  const std::size_t last_dot = rest.rfind('.');
  if (last_dot == std::string_view::npos) return 0;
  std::string_view head = rest.substr(0, last_dot);  // "<host>.<pid>" or "<pid>"
  std::string_view counter = rest.substr(last_dot + 1);
  for (char c : counter) {
    if (c < '0' || c > '9') return 0;
  }
  std::string_view pid_text = head;
  const std::size_t host_dot = head.rfind('.');
  if (host_dot != std::string_view::npos) {
    if (head.substr(0, host_dot) != HostName()) return 0;
    pid_text = head.substr(host_dot + 1);
  }
  std::int64_t pid = 0;
  auto [ptr, ec] = std::from_chars(pid_text.data(), pid_text.data() + pid_text.size(), pid);
  if (ec != std::errc() || ptr != pid_text.data() + pid_text.size() || pid <= 0) return 0;
  return pid;
}

}  // namespace

fs::path TemporaryPathFor(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  return path.parent_path() / fmt::format(".{}{}{}.{}.{}", path.filename().string(), kTmpMark,
                                          HostName(), ::getpid(), counter.fetch_add(1));
}

int SweepStaleTemporaries(const fs::path& folder) {
  std::error_code ec;
  fs::directory_iterator it(folder.empty() ? fs::path(".") : folder, ec);
  if (ec) return 0;
  int removed = 0;
  for (const fs::directory_entry& entry : it) {
    const std::int64_t pid = LocalWriterPid(entry.path().filename().string());
    if (pid == 0 || pid == ::getpid()) continue;
    // kill(pid, 0) fails with ESRCH only when no such process exists.
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code ignored;
    if (fs::remove(entry.path(), ignored)) ++removed;
  }
  return removed;
}

void WriteAtomically(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  CreateParent(path);
  SweepStaleTemporaries(path.parent_path());
  const fs::path tmp = TemporaryPathFor(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
  if (!Sync(tmp, O_RDONLY)) {
    const int saved = errno;
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw Error(fmt::format("{}: cannot write: {}", path.string(), ErrnoMessage(saved)));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw Error(fmt::format("{}: cannot write: {}", path.string(), ec.message()));
  }
  Sync(path.parent_path().empty() ? fs::path(".") : path.parent_path(), O_RDONLY | O_DIRECTORY);
}

void WriteFileAtomic(const fs::path& path, std::string_view contents) {
  WriteAtomically(path, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) {
      throw Error(fmt::format("{}: cannot write: {}", path.string(), ErrnoMessage(errno)));
    }
    const size_t written = std::fwrite(contents.data(), 1, contents.size(), f);
    bool ok = written == contents.size() && std::fflush(f) == 0;
    int saved = errno;
    if (std::fclose(f) != 0 && ok) {
      ok = false;
      saved = errno;
    }
    if (!ok) {
      throw Error(fmt::format("{}: cannot write: {}", path.string(), ErrnoMessage(saved)));
    }
  });
}

void CheckNotAnInput(const fs::path& output, std::span<const fs::path> inputs) {
  struct stat out_stat {};
  if (::stat(output.c_str(), &out_stat) != 0) return;  // a new file aliases nothing
  for (const fs::path& input : inputs) {
    struct stat in_stat {};
    if (::stat(input.c_str(), &in_stat) != 0) continue;
    if (in_stat.st_dev == out_stat.st_dev && in_stat.st_ino == out_stat.st_ino) {
      throw Error(fmt::format("{}: refusing to overwrite an input file ({}); choose another --out",
                              output.string(), input.string()));
    }
  }
}

OutputSet::~OutputSet() {
  if (committed_) return;
  for (const fs::path& p : written_) {
    std::error_code ignored;
    fs::remove(p, ignored);
  }
}

void OutputSet::Write(const fs::path& path, std::string_view contents) {
  WriteFileAtomic(path, contents);
  written_.push_back(path);
}

void OutputSet::WriteWith(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  WriteAtomically(path, write);
  written_.push_back(path);
}

}  // namespace dynid
