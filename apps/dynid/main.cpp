// The dynid program: parses the command line and hands each subcommand to the library.
// Errors are one line on stderr ("dynid: error: ...") and a non-zero exit code.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "command.h"
#include "dynid/core/build_info.h"
#include "dynid/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{
      "dynid: learn and identify the inverse dynamics of robots.\n"
      "Trains recurrent and feed-forward torque models (BRNN/GRU/LSTM/MLP/linear), identifies\n"
      "physical parameters, and reproduces the tables of the studies it implements.\n"
      "Run 'dynid <command> --help' for the options of a command.",
      "dynid"};
  app.require_subcommand(0, 1);
  app.set_version_flag("--version", dynid::BuildInfo());
  app.footer("Documentation: docs/ in the source tree. Exit codes: 0 success, 1 bad input or "
             "failed run, 2 bad command line.");

  auto& registry = dynid::cli::CommandRegistry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  for (const auto& entry : registry) entry.setup(app);

  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) {
      std::fputs(app.help().c_str(), stdout);
    }
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const dynid::Error& e) {
    std::fprintf(stderr, "dynid: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dynid: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
