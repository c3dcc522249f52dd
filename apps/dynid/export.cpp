// dynid export: a trained model as a C99 header, a C++ header for the header-only runtime, or
// JSON (docs/export.md). Thin: parse, call dynid::runtime, print.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/runtime/export.h"

namespace dynid::cli {
namespace {

struct ExportArgs {
  std::string model;
  std::string format;
  std::string out;
  std::string name = "dynid_model";
};

void RunExport(const ExportArgs& a) {
  runtime::ExportOptions o;
  if (!runtime::StringToExportFormat(a.format, &o.format)) {
    throw Error("--format '" + a.format + "': expected c, cpp or json");
  }
  o.name = a.name;
  std::string error;
  if (!o.IsValid(&error)) throw Error("--name: " + error);
  const runtime::ExportSummary summary = runtime::ExportModelFile(a.model, a.out, o);
  Print(fmt::format("wrote {} ({})\n", a.out, runtime::ExportFormatToString(o.format)));
  // The exported code takes τ_RBD as inputs (docs/export.md): the controller computes the same.
  if (!summary.rigid_body.empty()) Print(summary.rigid_body + "\n");
}

void SetupExportCommand(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* e = app.add_subcommand(
      "export",
      "Export a trained model for controllers (docs/export.md):\n"
      "  c     one self-contained C99 header: NAME_state, NAME_init, NAME_reset, NAME_step,\n"
      "        NAME_predict_window, NAME_NUM_INPUTS, NAME_NUM_OUTPUTS, NAME_WINDOW, NAME_LATENCY\n"
      "  cpp   a header for dynid's header-only runtime (dynid/runtime/models.h)\n"
      "  json  weights, shapes, normalisation, window, columns, provenance, GRU ISS certificate\n"
      "Example: dynid export --model runs/nid/model.h5 --format c --name baxter --out baxter.h");
  e->add_option("--model", args->model, "model.h5 written by dynid train")->required();
  e->add_option("--format", args->format, "c, cpp or json")
      ->required()
      ->check(CLI::IsMember({"c", "cpp", "json"}));
  e->add_option("--out", args->out, "Output file")->required();
  e->add_option("--name", args->name,
                "Prefix of the C symbols / the C++ namespace (a C identifier; default "
                "dynid_model)");
  e->callback([args] { RunExport(*args); });
}

}  // namespace

DYNID_REGISTER_COMMAND(15, SetupExportCommand);

}  // namespace dynid::cli
