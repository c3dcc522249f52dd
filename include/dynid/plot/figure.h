// Figures for reports (`dynid sweep report`, `dynid plot`): dynid describes each figure (panels,
// series, boxes, letters) and hands the description to matplotlib, which draws it as PNG and
// SVG (share/dynid_plot.py, run with Debian's python3 and python3-matplotlib; docs/sweeps.md
// says why). Every panel, series, box and letter label carries an SVG id
// ("panel-P", "series-P-S", "box-P-B", "letters-P-B"), so tests and users can find them.
#ifndef DYNID_PLOT_FIGURE_H_
#define DYNID_PLOT_FIGURE_H_

#include <filesystem>
#include <string>
#include <vector>

namespace dynid::plot {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> yerr;  // error bars (empty: none)
  std::string style;         // "line" (default), "markers", "line+markers"
};

struct Box {
  std::string label;
  std::vector<double> values;
  std::string letters;  // compact letter display above the box ("" = none)
};

struct Panel {
  std::string title;
  std::string xlabel, ylabel;
  bool logx = false, logy = false;
  std::vector<Series> series;
  std::vector<Box> boxes;  // a box-plot panel when not empty
};

struct Figure {
  std::string file;   // base name: <file>.png and <file>.svg
  std::string title;
  int columns = 0;    // panel grid columns (0 = automatic)
  std::vector<Panel> panels;
};

// The description of `figures` as the JSON the drawing script reads.
std::string FiguresJson(const std::vector<Figure>& figures);

struct RenderOptions {
  // Interpreter and script; empty = $DYNID_PYTHON or /usr/bin/python3 (Debian's, which has
  // python3-matplotlib), and $DYNID_PLOT_SCRIPT or share/dynid[/]dynid_plot.py beside the program.
  std::filesystem::path python;
  std::filesystem::path script;
  int dpi = 110;
};

// Draws every figure into `out_dir` (<file>.png and <file>.svg, written atomically) and returns
// the paths written. Throws dynid::Error with the script's message when drawing fails (e.g. no
// matplotlib: the message says which package to install).
std::vector<std::filesystem::path> Render(const std::vector<Figure>& figures,
                                          const std::filesystem::path& out_dir,
                                          const RenderOptions& options = {});

// The drawing script Render uses with `options` (checked to exist).
std::filesystem::path PlotScript(const RenderOptions& options);

}  // namespace dynid::plot

#endif  // DYNID_PLOT_FIGURE_H_
