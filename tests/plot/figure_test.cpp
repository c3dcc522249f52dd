#include "dynid/plot/figure.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "common/error_message.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::plot {
namespace {

namespace fs = std::filesystem;

// A stand-in for python3: a shell script run as `<it> <script> <spec> <out_dir> --dpi N`.
fs::path FakePython(const fs::path& dir, const std::string& body) {
  const fs::path path = dir / "python";
  std::ofstream(path) << "#!/bin/sh\n" << body;
  fs::permissions(path, fs::perms::owner_all);
  return path;
}

std::vector<Figure> OneFigure() {
  Figure f;
  f.file = "fig";
  f.title = "T";
  Panel p;
  p.title = "loss";
  p.series.push_back({"train", {1.0, 2.0}, {0.5, 0.25}, {}, ""});
  f.panels.push_back(p);
  return {f};
}

TEST(FigureTest, FiguresJsonHoldsEveryFieldWithGapsAsNull) {
  Figure f;
  f.file = "sweep";
  f.title = "RMSE";
  f.columns = 2;
  Panel p;
  p.title = "a";
  p.xlabel = "epoch";
  p.ylabel = "rmse";
  p.logy = true;
  p.series.push_back(
      {"run", {1.0, 2.0}, {0.5, std::numeric_limits<double>::quiet_NaN()}, {0.1, 0.2}, ""});
  p.series.push_back({"m", {3.0}, {4.0}, {}, "markers"});
  p.boxes.push_back({"g1", {1.0, 2.5}, "a"});
  f.panels.push_back(p);
  EXPECT_EQ(FiguresJson({f}),
            R"({"figures":[{"file":"sweep","title":"RMSE","columns":2,"panels":[{"title":"a",)"
            R"("xlabel":"epoch","ylabel":"rmse","logx":false,"logy":true,"series":[{"label":"run",)"
            R"("x":[1.0,2.0],"y":[0.5,null],"yerr":[0.1,0.2],"style":"line"},{"label":"m",)"
            R"("x":[3.0],"y":[4.0],"yerr":[],"style":"markers"}],"boxes":[{"label":"g1",)"
            R"("values":[1.0,2.5],"letters":"a"}]}]}]})"
            "\n");
  EXPECT_EQ(FiguresJson({}), "{\"figures\":[]}\n");
}

TEST(FigureTest, PlotScriptIsTheGivenOneOrNamesWhatIsMissing) {
  const fs::path dir = test_support::FreshTestDir("dynid_plot");
  RenderOptions options;
  options.script = dir / "plot.py";
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)PlotScript(options); }),
            "the plotting script is missing (looked for " + options.script.string() +
                "); set DYNID_PLOT_SCRIPT to share/dynid_plot.py of the dynid sources");
  std::ofstream(options.script) << "";
  EXPECT_EQ(PlotScript(options), options.script);
}

TEST(FigureTest, RenderRunsTheScriptAndReturnsThePictures) {
  const fs::path dir = test_support::FreshTestDir("dynid_plot");
  RenderOptions options;
  options.script = dir / "plot.py";
  std::ofstream(options.script) << "";
  // Writes <out>/fig.png and .svg and records its arguments.
  options.python =
      FakePython(dir, "echo \"$@\" > \"$3/args\"; : > \"$3/fig.png\"; : > \"$3/fig.svg\"\n");
  options.dpi = 72;
  const fs::path out = dir / "out";
  const std::vector<fs::path> written = Render(OneFigure(), out, options);
  EXPECT_EQ(written, (std::vector<fs::path>{out / "fig.png", out / "fig.svg"}));
  std::ifstream args(out / "args");
  std::string line;
  std::getline(args, line);
  EXPECT_EQ(line, options.script.string() + " " + (out / "figures.json").string() + " " +
                      out.string() + " --dpi 72");
  std::ifstream spec(out / "figures.json");
  std::string text((std::istreambuf_iterator<char>(spec)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, FiguresJson(OneFigure()));
  EXPECT_FALSE(fs::exists(out / ".figures.log"));
  EXPECT_TRUE(Render({}, dir / "none", options).empty());
  EXPECT_FALSE(fs::exists(dir / "none"));
}

TEST(FigureTest, AFailedDrawingLeavesNoFiguresAndGivesTheLastLine) {
  const fs::path dir = test_support::FreshTestDir("dynid_plot");
  RenderOptions options;
  options.script = dir / "plot.py";
  std::ofstream(options.script) << "";
  const fs::path out = dir / "out";
  options.python = FakePython(dir, ": > \"$3/fig.png\"; echo first; echo 'disk full  '; exit 3\n");
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)Render(OneFigure(), out, options); }),
            "drawing figures with " + options.python.string() + " " + options.script.string() +
                " failed: disk full");
  EXPECT_FALSE(fs::exists(out / "figures.json"));
  EXPECT_FALSE(fs::exists(out / "fig.png"));

  options.python =
      FakePython(dir, "echo \"ModuleNotFoundError: No module named 'matplotlib'\"; exit 1\n");
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)Render(OneFigure(), out, options); }),
            options.python.string() +
                " has no matplotlib: install Debian's python3-matplotlib, or set DYNID_PYTHON to "
                "a python3 that has it");

  options.python = FakePython(dir, "exit 0\n");  // succeeds without drawing
  EXPECT_EQ(test_support::ErrorMessage([&] { (void)Render(OneFigure(), out, options); }),
            (out / "fig.png").string() + ": the plotting script did not write it");
}

}  // namespace
}  // namespace dynid::plot
