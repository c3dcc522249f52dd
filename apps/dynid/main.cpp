// The dynid program: parses the command line and hands each subcommand to the library.
// Errors are one line on stderr ("dynid: error: ...") and a non-zero exit code.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>

#include "command.h"
#include "dynid/core/build_info.h"
#include "dynid/core/error.h"

namespace {

// The manual page of each command (docs/ of the sources, installed to <prefix>/share/doc/dynid).
const std::map<std::string, std::string> kCommandPages = {{"train", "training.md"},
                                                          {"eval", "training.md"},
                                                          {"predict", "training.md"},
                                                          {"sweep", "sweeps.md"},
                                                          {"export", "export.md"},
                                                          {"data", "data.md"},
                                                          {"stats", "stats.md"},
                                                          {"identify", "identification.md"},
                                                          {"excite", "identification.md"},
                                                          {"simulate", "simulate.md"},
                                                          {"rbd", "rbd.md"},
                                                          {"plot", "plot.md"},
                                                          {"observe", "identification.md"},
                                                          {"reproduce", "reproduce.md"}};

// Installed: <prefix>/bin/dynid beside <prefix>/share/doc/dynid; a build tree: the sources' docs.
std::string DocsDir() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "doc" / "dynid";
    if (fs::is_directory(installed, ec)) return installed.string();
  }
  if (fs::is_directory(DYNID_SOURCE_DOCS_DIR, ec)) return DYNID_SOURCE_DOCS_DIR;
  return "docs in the dynid sources";
}

// Each command's --help ends with its manual page. Appended: a command's own footer (simulate's
// robot list) stays.
void AddDocumentationFooters(CLI::App* app, const std::string& docs) {
  for (CLI::App* command : app->get_subcommands([](CLI::App* /*command*/) { return true; })) {
    const auto page = kCommandPages.find(command->get_name());
    if (page == kCommandPages.end()) continue;
    std::string footer = command->get_footer();
    while (!footer.empty() && footer.back() == '\n') footer.pop_back();
    if (!footer.empty()) footer += "\n\n";
    footer += "Documentation: ";
    footer += docs;
    footer += "/";
    footer += page->second;
    command->footer(footer);
  }
}

// Buffered output reaches the file here: a full disk must not pass as success. ferror also
// catches a write that failed earlier (a mid-run flush of output not written by Print).
void FlushStandardOutput() {
  if (std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {
    throw dynid::Error("cannot write to standard output: " + dynid::ErrnoMessage(errno));
  }
}

// CLI11 prints --help and --version inside app.exit (to std::cout, which writes through stdout):
// their output is checked as a command's is.
int ExitAfterPrinting(const CLI::App& app, const CLI::Error& e) {
  const int code = app.exit(e);
  FlushStandardOutput();
  return code;
}

// The program's work: builds the command line, runs the chosen command and returns the exit
// code. CLI11's own outcomes (help, version, a bad command line) return here; dynid's errors
// reach main.
int Run(int argc, char** argv) {
  CLI::App app{
      "dynid: learn and identify the inverse dynamics of robots.\n"
      "Trains recurrent and feed-forward torque models (BRNN/GRU/LSTM/MLP/linear), identifies\n"
      "physical parameters, and reproduces the tables of the studies it implements.\n"
      "Run 'dynid <command> --help' for the options of a command.",
      "dynid"};
  app.require_subcommand(0, 1);
  app.set_version_flag("--version", dynid::BuildInfo());
  const std::string docs = DocsDir();
  app.footer("Documentation: " + docs +
             "/ (README.md of the sources lists the commands). Exit codes: 0 success, 1 bad "
             "input or failed run, 2 bad command line.");

  // With --json stdout holds exactly one JSON document: the library's log goes to stderr.
  for (int i = 1; i < argc; ++i) {
    if (std::string_view(argv[i]) == "--json") {
      spdlog::set_default_logger(spdlog::stderr_color_mt("dynid"));
      break;
    }
  }

  auto& registry = dynid::cli::CommandRegistry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  for (const auto& entry : registry) entry.setup(app);
  AddDocumentationFooters(&app, docs);

  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) {
      dynid::cli::Print(app.help());
    }
    FlushStandardOutput();
  } catch (const CLI::CallForHelp& e) {
    return ExitAfterPrinting(app, e);
  } catch (const CLI::CallForAllHelp& e) {
    return ExitAfterPrinting(app, e);
  } catch (const CLI::CallForVersion& e) {
    return ExitAfterPrinting(app, e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // The error line is the last thing the program can say: if stderr fails too, nothing can.
  try {
    return Run(argc, argv);
  } catch (const dynid::Error& e) {
    (void)std::fprintf(stderr, "dynid: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    (void)std::fprintf(stderr, "dynid: error: %s\n", dynid::EscapeMessage(e.what()).c_str());
    return 1;
  }
}
