// `dynid sweep report DIR`: a markdown summary of a sweep's results table and its figures.
// For every axis (or the one asked for), within each combination of the other axes' values
// (a slice) and pooled over them: n, mean ± std and the five-number summary of the metric per
// value; with repeats, the one-way ANOVA, Tukey HSD and the compact letter display across the
// values. Figures (PNG and SVG, plot/figure.h): the metric against a numeric axis with error
// bars (the Baxter study's Fig. 4), box plots per value with the letters above them (Fig. 5),
// training curves from the runs' history.csv (Fig. 6), measured against predicted outputs
// over time for the best run (Fig. 7).
#ifndef DYNID_SWEEP_REPORT_H_
#define DYNID_SWEEP_REPORT_H_

#include <filesystem>
#include <string>
#include <vector>

#include "dynid/plot/figure.h"

namespace dynid::sweep {

struct ReportOptions {
  std::string metric = "mae_mean";  // a numeric column of results.csv
  std::string group;                // one axis to compare ("" = every axis)
  std::string eval;                 // evaluation set ("" = the first one after validation)
  std::filesystem::path out_dir;    // "" = DIR/report
  double alpha = 0.05;              // Tukey's family-wise error rate
  bool figures = true;
  int max_samples = 2000;  // samples of the predicted-vs-measured figure
  plot::RenderOptions render;

  bool IsValid(std::string* error) const;
};

struct ReportSummary {
  std::filesystem::path markdown;
  std::vector<std::filesystem::path> figures;
  std::string eval;  // the evaluation set reported
  int rows = 0;      // rows of results.csv used
};

// Writes <out_dir>/README.md and the figures for the sweep folder `dir`. Throws dynid::Error
// naming the problem: no results yet, an unknown metric, axis or evaluation set (listing the
// ones there are), a metric column that is not numeric.
ReportSummary WriteReport(const std::filesystem::path& dir, const ReportOptions& options);

}  // namespace dynid::sweep

#endif  // DYNID_SWEEP_REPORT_H_
