#include "dynid/plot/figure.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/io/atomic_file.h"

namespace dynid::plot {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

Json Numbers(const std::vector<double>& v) {
  Json a = Json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? Json(x) : Json());  // NaN → null: a gap
  return a;
}

// Runs argv[0] (searched in PATH) with `argv`, no shell, stdout and stderr to `log`; returns
// the wait status (exit code 127 when the program cannot be executed, as a shell says).
int RunLogged(const std::vector<std::string>& argv, const fs::path& log) {
  std::vector<std::string> args = argv;  // posix_spawnp takes char* const*
  std::vector<char*> pointers;
  pointers.reserve(args.size() + 1);
  for (std::string& a : args) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  if (posix_spawn_file_actions_init(&actions) != 0) throw Error("cannot start the plotting script");
  int rc = posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                            0644);
  if (rc == 0) rc = posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  if (rc == 0) rc = posix_spawnp(&pid, pointers[0], &actions, nullptr, pointers.data(), environ);
  (void)posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    io::WriteFileAtomic(log,
                        fmt::format("cannot execute {}: {}\n", argv.front(), ErrnoMessage(rc)));
    return 127 << 8;  // what a wait status of exit code 127 reads
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR)
      throw Error(fmt::format("{}: waitpid: {}", argv.front(), ErrnoMessage(errno)));
  }
  return status;
}

fs::path ProgramDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

std::string FiguresJson(const std::vector<Figure>& figures) {
  Json out = Json::array();
  for (const Figure& f : figures) {
    Json panels = Json::array();
    for (const Panel& p : f.panels) {
      Json series = Json::array();
      for (const Series& s : p.series) {
        series.push_back({{"label", s.label},
                          {"x", Numbers(s.x)},
                          {"y", Numbers(s.y)},
                          {"yerr", Numbers(s.yerr)},
                          {"style", s.style.empty() ? "line" : s.style}});
      }
      Json boxes = Json::array();
      for (const Box& b : p.boxes) {
        boxes.push_back(
            {{"label", b.label}, {"values", Numbers(b.values)}, {"letters", b.letters}});
      }
      panels.push_back({{"title", p.title},
                        {"xlabel", p.xlabel},
                        {"ylabel", p.ylabel},
                        {"logx", p.logx},
                        {"logy", p.logy},
                        {"series", series},
                        {"boxes", boxes}});
    }
    out.push_back(
        {{"file", f.file}, {"title", f.title}, {"columns", f.columns}, {"panels", panels}});
  }
  return Json({{"figures", out}}).dump() + "\n";
}

fs::path PlotScript(const RenderOptions& options) {
  std::vector<fs::path> candidates;
  // NOLINTNEXTLINE(concurrency-mt-unsafe): read by the CLI's thread before figures are drawn
  const char* env = std::getenv("DYNID_PLOT_SCRIPT");
  if (!options.script.empty()) {
    candidates.push_back(options.script);
  } else if (env != nullptr && *env != 0) {
    candidates.emplace_back(env);
  } else {
    // Installed: <prefix>/bin/dynid and <prefix>/share/dynid/; build tree: <build>/bin/dynid and
    // <build>/share/dynid/ (CMake copies it there).
    const fs::path bin = ProgramDir();
    candidates.push_back(bin.parent_path() / "share" / "dynid" / "dynid_plot.py");
  }
  std::error_code ec;
  for (const fs::path& c : candidates) {
    if (fs::is_regular_file(c, ec)) return c;
  }
  throw Error(
      fmt::format("the plotting script is missing (looked for {}); set DYNID_PLOT_SCRIPT "
                  "to share/dynid_plot.py of the dynid sources",
                  candidates.front().string()));
}

namespace {

// A failed drawing (a full disk, say) leaves none of the figures: no spec without its
// pictures, no half the pictures. Throws the script's last line (`message`: its output).
[[noreturn]] void DrawingFailed(const std::vector<Figure>& figures, const fs::path& out_dir,
                                const fs::path& spec, const fs::path& python,
                                const fs::path& script, std::string message) {
  OutputSet outputs;
  outputs.Add(spec);
  for (const Figure& f : figures) {
    outputs.Add(out_dir / (f.file + ".png"));
    outputs.Add(out_dir / (f.file + ".svg"));
  }
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  const size_t last = message.rfind('\n');
  const std::string tail = last == std::string::npos ? message : message.substr(last + 1);
  if (message.find("No module named 'matplotlib'") != std::string::npos) {
    throw Error(
        fmt::format("{} has no matplotlib: install Debian's python3-matplotlib, or set "
                    "DYNID_PYTHON to a python3 that has it",
                    python.string()));
  }
  throw Error(fmt::format("drawing figures with {} {} failed: {}", python.string(), script.string(),
                          tail.empty() ? "no message" : tail));
}

}  // namespace

std::vector<fs::path> Render(const std::vector<Figure>& figures, const fs::path& out_dir,
                             const RenderOptions& options) {
  if (figures.empty()) return {};
  fs::path python = options.python;
  if (python.empty()) {
    // NOLINTNEXTLINE(concurrency-mt-unsafe): read by the CLI's thread before figures are drawn
    const char* env = std::getenv("DYNID_PYTHON");
    python = env != nullptr && *env != 0 ? fs::path(env) : fs::path("/usr/bin/python3");
  }
  const fs::path script = PlotScript(options);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create folder: {}", out_dir.string(), ec.message()));
  const fs::path spec = out_dir / "figures.json";
  io::WriteFileAtomic(spec, FiguresJson(figures));
  const fs::path log = out_dir / ".figures.log";
  const int status = RunLogged({python.string(), script.string(), spec.string(), out_dir.string(),
                                "--dpi", std::to_string(options.dpi)},
                               log);
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string message = ss.str();
  fs::remove(log, ec);
  if (status != 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    DrawingFailed(figures, out_dir, spec, python, script, message);
  }
  std::vector<fs::path> written;
  for (const Figure& f : figures) {
    for (const char* ext : {".png", ".svg"}) {
      const fs::path p = out_dir / (f.file + ext);
      if (!fs::is_regular_file(p, ec)) {
        throw Error(fmt::format("{}: the plotting script did not write it", p.string()));
      }
      written.push_back(p);
    }
  }
  return written;
}

}  // namespace dynid::plot
