// dynid identify: physical parameter identification from a TOML configuration.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/ident/identify.h"
#include "dynid/io/atomic_file.h"

namespace {

void SetupIdentifyCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "identify",
      "Identify physical parameters (inertia, friction, offsets) by least squares.\n"
      "Input: a TOML configuration ([model] kind = \"single_joint\", friction = "
      "\"coulomb_viscous\" | \"stribeck\", offset; [data] files/dir and the columns q, qd, qdd, "
      "tau; optional [validation] files; [solver] loss, loss_scale, max_iterations; see "
      "docs/identification.md).\n"
      "Output: a Ceres summary, the parameters with standard errors, RMSE and R2 on the "
      "identification and validation data; --json prints the same as JSON, --out writes it "
      "to a file.");
  auto config = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto overrides = std::make_shared<std::vector<std::string>>();
  cmd->add_option("--config", *config, "TOML configuration file")->required();
  cmd->add_option("--out", *out, "write {\"parameters\": {name: {value, std_error}}, ...} here");
  cmd->add_flag("--json", *json, "print the result as JSON instead of the text report");
  cmd->add_option("--set", *overrides, "override a configuration key: --set solver.loss=huber");
  cmd->callback([config, out, json, overrides]() {
    const dynid::ident::IdentifyConfig cfg = dynid::ident::LoadIdentifyConfig(*config, *overrides);
    const dynid::ident::IdentifyResult result = dynid::ident::RunIdentify(cfg);
    const std::string document = result.json.dump(2) + "\n";
    if (!out->empty()) dynid::io::WriteFileAtomic(*out, document);
    std::fputs(*json ? document.c_str() : result.report.c_str(), stdout);
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(70, SetupIdentifyCommand);
