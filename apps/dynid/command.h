// Subcommands of the dynid program register themselves here: each apps/dynid/<name>.cpp
// defines a setup function that adds its CLI11 subcommand and a callback, and registers it
// with DYNID_REGISTER_COMMAND. main.cpp knows none of them by name.
#ifndef DYNID_APPS_COMMAND_H_
#define DYNID_APPS_COMMAND_H_

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"

namespace dynid::cli {

using CommandSetup = void (*)(CLI::App& app);

struct CommandEntry {
  int order;  // position in --help
  CommandSetup setup;
};

inline std::vector<CommandEntry>& CommandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

struct CommandRegistrar {
  CommandRegistrar(int order, CommandSetup setup) { CommandRegistry().push_back({order, setup}); }
};

// --on-bad-row: what the data reader does with a malformed row, one of the spellings of
// data::OnBadRowToString (which data::StringToOnBadRow parses). `help` is the command's own
// wording of them.
inline CLI::Option* AddOnBadRowOption(CLI::App* cmd, std::string* value, const std::string& help) {
  const std::vector<std::string> names = NamesOf(data::kAllOnBadRows, data::OnBadRowToString);
  return cmd->add_option("--on-bad-row", *value, help)->check(CLI::IsMember(names));
}

// Writes `text` to `out`. A failed write (a full disk behind a redirection) is an error, not a
// silently short output; main flushes stdout at the end and checks that too.
inline void Print(std::string_view text, std::FILE* out = stdout) {
  if (std::fwrite(text.data(), 1, text.size(), out) != text.size()) {
    throw Error(std::string("cannot write to ") +
                (out == stderr ? "standard error" : "standard output") + ": " +
                ErrnoMessage(errno));
  }
}

}  // namespace dynid::cli

#define DYNID_CLI_CONCAT_INNER(a, b) a##b
#define DYNID_CLI_CONCAT(a, b) DYNID_CLI_CONCAT_INNER(a, b)
// Registers `setup` (a function void(CLI::App&)) at help position `order`.
#define DYNID_REGISTER_COMMAND(order, setup)                                               \
  static const ::dynid::cli::CommandRegistrar DYNID_CLI_CONCAT(kRegistrar_, __COUNTER__) { \
    order, setup                                                                           \
  }

#endif  // DYNID_APPS_COMMAND_H_
