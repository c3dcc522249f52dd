// dynid plot: figures of one training run or one identification, drawn by matplotlib through
// share/dynid_plot.py as `dynid sweep report` draws its own. Thin: parse, describe, render.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/ident/excite.h"
#include "dynid/ident/identify.h"
#include "dynid/observer/observe_file.h"
#include "dynid/plot/figure.h"
#include "dynid/train/figures.h"

namespace dynid::cli {
namespace {

struct PlotArgs {
  std::string path;
  std::vector<std::string> data;
  std::string out;
  int max_samples = 5000;
};

// "LABEL=FILE" as {LABEL, FILE}; a bare FILE (when `bare` allows it) is labelled by its stem.
std::pair<std::string, std::string> Labelled(const std::string& s, const char* option, bool bare) {
  const size_t eq = s.find('=');
  if (eq == std::string::npos && bare) return {std::filesystem::path(s).stem().string(), s};
  if (eq == std::string::npos || eq == 0 || eq + 1 == s.size()) {
    throw Error(fmt::format("{}'{}': expected LABEL=FILE{}", option, s, bare ? " or FILE" : ""));
  }
  return {s.substr(0, eq), s.substr(eq + 1)};
}

void PrintWritten(const std::vector<std::filesystem::path>& written) {
  for (const auto& f : written) Print("wrote " + f.string() + "\n");
}

void SetupPlotCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "plot",
      "Figures (PNG and SVG, matplotlib via /usr/bin/python3 and share/dynid/dynid_plot.py):\n"
      "  plot run DIR [--data PATH]  learning curve of a `dynid train` folder; with --data, the\n"
      "                              predicted and measured outputs and the residuals per\n"
      "                              output on the first recording (MATLAB's compare / resid)\n"
      "  plot identify FILE.csv      fit and residuals of `dynid identify --residuals FILE.csv`\n"
      "  plot observe FILE.csv       external torque of `dynid observe --out FILE.csv` beside\n"
      "                              learned estimates (--estimate LABEL=PREDICT.csv), errors\n"
      "  plot excite [LABEL=]FILE.csv...  q, q̇, q̈ of `dynid excite` trajectories against t");
  cmd->require_subcommand(1);

  auto run = std::make_shared<PlotArgs>();
  CLI::App* r = cmd->add_subcommand(
      "run",
      "learning_curve, and with --data predicted and residuals, into --out (default "
      "DIR/figures)");
  r->add_option("dir", run->path, "folder written by dynid train")->required();
  r->add_option("--data", run->data, "recording files or folders (the first one is drawn)");
  r->add_option("--out", run->out, "folder for the figures (created)");
  r->add_option("--max-samples", run->max_samples, "samples drawn per output")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  r->callback([run] {
    train::RunFigureOptions o;
    o.data = run->data;
    o.max_samples = run->max_samples;
    const std::string out = run->out.empty() ? run->path + "/figures" : run->out;
    PrintWritten(plot::Render(train::RunFigures(run->path, o), out));
  });

  auto ident = std::make_shared<PlotArgs>();
  CLI::App* i =
      cmd->add_subcommand("identify", "the figure 'identification' of a residuals CSV into --out");
  i->add_option("residuals", ident->path, "CSV written by dynid identify --residuals")->required();
  i->add_option("--out", ident->out, "folder for the figures (created)")->required();
  i->callback(
      [ident] { PrintWritten(plot::Render(ident::IdentifyFigures(ident->path), ident->out)); });

  auto obs = std::make_shared<PlotArgs>();
  auto estimates = std::make_shared<std::vector<std::string>>();
  CLI::App* o = cmd->add_subcommand(
      "observe",
      "the figure 'external_torque' of a `dynid observe --out` CSV: measured external torque, "
      "the observer's estimate and each --estimate LABEL=PREDICT.csv (a `dynid predict` CSV of "
      "the same recording), and their errors, into --out");
  o->add_option("residuals", obs->path, "CSV written by dynid observe --out")->required();
  o->add_option("--estimate", *estimates,
                "LABEL=FILE: a learned estimate to draw beside the observer's (repeatable)");
  o->add_option("--out", obs->out, "folder for the figures (created)")->required();
  o->callback([obs, estimates] {
    std::vector<observer::EstimateCsv> e;
    for (const std::string& s : *estimates) {
      auto [label, file] = Labelled(s, "--estimate ", false);
      e.push_back({std::move(label), std::move(file)});
    }
    PrintWritten(plot::Render(observer::ObserverFigures(obs->path, e), obs->out));
  });

  auto excite_files = std::make_shared<std::vector<std::string>>();
  auto excite_out = std::make_shared<std::string>();
  CLI::App* e = cmd->add_subcommand(
      "excite",
      "the figure 'excitation' (the joint-module study's Fig. 9): q, q̇ and q̈ against t of each "
      "`dynid excite` CSV (LABEL=FILE names its series; FILE alone is labelled by its stem), "
      "into --out");
  e->add_option("trajectories", *excite_files, "[LABEL=]FILE.csv written by dynid excite")
      ->required();
  e->add_option("--out", *excite_out, "folder for the figures (created)")->required();
  e->callback([excite_files, excite_out] {
    std::vector<std::pair<std::string, std::string>> labelled;
    for (const std::string& s : *excite_files) labelled.push_back(Labelled(s, "", true));
    PrintWritten(plot::Render(ident::ExcitationFigures(labelled), *excite_out));
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(75, SetupPlotCommand);

}  // namespace dynid::cli
