// dynid plot: figures of one training run or one identification, drawn by matplotlib through
// share/dynid_plot.py as `dynid sweep report` draws its own. Thin: parse, describe, render.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/ident/identify.h"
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

void PrintWritten(const std::vector<std::filesystem::path>& written) {
  for (const auto& f : written) std::printf("wrote %s\n", f.string().c_str());
}

void SetupPlotCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "plot",
      "Figures (PNG and SVG, matplotlib via /usr/bin/python3 and share/dynid/dynid_plot.py):\n"
      "  plot run DIR [--data PATH]  learning curve of a `dynid train` folder; with --data, the\n"
      "                              predicted and measured outputs and the residuals per\n"
      "                              output on the first recording (MATLAB's compare / resid)\n"
      "  plot identify FILE.csv      fit and residuals of `dynid identify --residuals FILE.csv`");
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
}

}  // namespace

DYNID_REGISTER_COMMAND(75, SetupPlotCommand);

}  // namespace dynid::cli
