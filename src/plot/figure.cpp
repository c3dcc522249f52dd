#include "dynid/plot/figure.h"

#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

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

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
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
  if (!options.script.empty()) {
    candidates.push_back(options.script);
  } else if (const char* env = std::getenv("DYNID_PLOT_SCRIPT"); env != nullptr && *env) {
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

std::vector<fs::path> Render(const std::vector<Figure>& figures, const fs::path& out_dir,
                             const RenderOptions& options) {
  if (figures.empty()) return {};
  fs::path python = options.python;
  if (python.empty()) {
    const char* env = std::getenv("DYNID_PYTHON");
    python = env != nullptr && *env ? fs::path(env) : fs::path("/usr/bin/python3");
  }
  const fs::path script = PlotScript(options);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create folder: {}", out_dir.string(), ec.message()));
  const fs::path spec = out_dir / "figures.json";
  io::WriteFileAtomic(spec, FiguresJson(figures));
  const fs::path log = out_dir / ".figures.log";
  const std::string command =
      fmt::format("{} {} {} {} --dpi {} > {} 2>&1", ShellQuote(python.string()),
                  ShellQuote(script.string()), ShellQuote(spec.string()),
                  ShellQuote(out_dir.string()), options.dpi, ShellQuote(log.string()));
  const int status = std::system(command.c_str());
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string message = ss.str();
  fs::remove(log, ec);
  if (status != 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    // A failed drawing (a full disk, say) leaves none of the figures: no spec without its
    // pictures, no half the pictures.
    OutputSet outputs;
    outputs.Add(spec);
    for (const Figure& f : figures) {
      outputs.Add(out_dir / (f.file + ".png"));
      outputs.Add(out_dir / (f.file + ".svg"));
    }
    while (!message.empty() && (message.back() == '\n' || message.back() == ' '))
      message.pop_back();
    const size_t last = message.rfind('\n');
    const std::string tail = last == std::string::npos ? message : message.substr(last + 1);
    if (message.find("No module named 'matplotlib'") != std::string::npos) {
      throw Error(
          fmt::format("{} has no matplotlib: install Debian's python3-matplotlib, or set "
                      "DYNID_PYTHON to a python3 that has it",
                      python.string()));
    }
    throw Error(fmt::format("drawing figures with {} {} failed: {}", python.string(),
                            script.string(), tail.empty() ? "no message" : tail));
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
