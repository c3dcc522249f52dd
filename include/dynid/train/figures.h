// Figures of one training run (`dynid plot run`): the learning curve from history.csv and, on a
// recording, the predicted against the measured outputs and the residuals per output (what
// MATLAB's `compare` and `resid` show). Drawn with dynid::plot (share/dynid_plot.py).
#ifndef DYNID_TRAIN_FIGURES_H_
#define DYNID_TRAIN_FIGURES_H_

#include <filesystem>
#include <string>
#include <vector>

#include "dynid/plot/figure.h"

namespace dynid::train {

struct RunFigureOptions {
  std::vector<std::string> data;  // recordings for predicted/residuals (empty: curve only)
  int max_samples = 5000;         // samples per output drawn from the first recording
  bool IsValid(std::string* error) const;
};

// "learning_curve": one panel, train_loss and val_loss against epoch (log y), series
// "train" and "validation". With data: "predicted" (a panel per output, series "measured" and
// "predicted" against time, or sample when the period is unknown) and "residuals" (a panel per
// output, series "measured − predicted"), both on the first recording. Throws dynid::Error
// naming the file when history.csv or model.h5 is missing or malformed.
std::vector<plot::Figure> RunFigures(const std::filesystem::path& run_dir,
                                     const RunFigureOptions& options);

}  // namespace dynid::train

#endif  // DYNID_TRAIN_FIGURES_H_
