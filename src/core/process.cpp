#include "dynid/core/process.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>

#include "dynid/core/error.h"

namespace dynid {
namespace {

// write(2) until done or failed: async-signal-safe, for a forked child before exec. The child
// has nobody to report a failed write to (it exits 127 either way).
void WriteAll(int fd, const char* text, std::size_t size) noexcept {
  while (size > 0) {
    const ssize_t written = ::write(fd, text, size);
    if (written <= 0) return;
    text += written;
    size -= static_cast<std::size_t>(written);
  }
}

// The forked child, up to exec: only async-signal-safe calls (everything it needs was prepared
// before the fork). Never returns.
[[noreturn]] void ExecChild(char* const* argv, const char* log, const std::string& exec_failed,
                            const ProcessOptions& o) noexcept {
  if (!o.cwd.empty() && ::chdir(o.cwd.c_str()) != 0) ::_exit(126);
  if (o.die_with != 0) {
    // Die with the coordinator, whatever kills it.
    (void)::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != o.die_with) ::_exit(127);
  }
  if (log != nullptr) {
    const int fd = ::open(log, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
  }
  if (o.stdout_fd >= 0) ::dup2(o.stdout_fd, 1);
  if (o.stderr_to_null) {
    const int null_err = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (null_err >= 0) ::dup2(null_err, 2);
  }
  if (o.stdin_from_null) {
    const int null_in = ::open("/dev/null", O_RDONLY);
    if (null_in >= 0) ::dup2(null_in, 0);
  }
  // Valid signals: signal() cannot fail here.
  (void)::signal(SIGINT, SIG_DFL);
  (void)::signal(SIGTERM, SIG_DFL);
  if (o.search_path) {
    ::execvp(argv[0], argv);
  } else {
    ::execv(argv[0], argv);
  }
  // strerrordesc_np: the text of strerror from a static table, without its locale and buffer.
  const char* reason = strerrordesc_np(errno);
  if (reason == nullptr) reason = "unknown error";
  WriteAll(2, exec_failed.data(), exec_failed.size());
  WriteAll(2, reason, std::strlen(reason));
  WriteAll(2, "\n", 1);
  ::_exit(127);
}

}  // namespace

pid_t StartProcess(const std::vector<std::string>& argv, const ProcessOptions& options) {
  if (argv.empty()) throw Error("StartProcess: no program");
  std::vector<std::string> args = argv;  // execvp takes char* const*
  std::vector<char*> pointers;
  pointers.reserve(args.size() + 1);
  for (std::string& a : args) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  const std::string log = options.log.string();
  const std::string exec_failed = "cannot execute " + argv.front() + ": ";
  // So that the child does not write the parent's buffered output again. A failed flush of
  // the parent's own output is not the child's concern.
  (void)std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    throw Error(fmt::format("cannot start {}: fork: {}", argv.front(), ErrnoMessage(errno)));
  }
  if (pid == 0)
    ExecChild(pointers.data(), log.empty() ? nullptr : log.c_str(), exec_failed, options);
  return pid;
}

int WaitForExit(pid_t pid, const std::string& name) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error(fmt::format("{}: waitpid: {}", name, ErrnoMessage(errno)));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

CapturedOutput RunCaptured(const std::vector<std::string>& argv, bool stderr_to_null) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw Error(fmt::format("cannot run {}: pipe: {}", argv.front(), ErrnoMessage(errno)));
  }
  ProcessOptions o;
  o.stdout_fd = fds[1];
  o.stderr_to_null = stderr_to_null;
  pid_t pid = -1;
  try {
    pid = StartProcess(argv, o);
  } catch (...) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw;
  }
  ::close(fds[1]);
  CapturedOutput r;
  char buffer[4096];
  while (true) {
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n > 0) {
      r.out.append(buffer, static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  ::close(fds[0]);
  r.status = WaitForExit(pid, argv.front());
  return r;
}

}  // namespace dynid
