#include "dynid/sweep/report.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/core/table_number.h"
#include "dynid/data/reader.h"
#include "dynid/io/atomic_file.h"
#include "dynid/stats/group_comparison.h"
#include "dynid/sweep/results.h"
#include "dynid/sweep/runner.h"
#include "dynid/train/evaluate.h"
#include "dynid/train/model_store.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;

bool ParseNumber(const std::string& text, double* value) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, *value);
  return ec == std::errc() && ptr == end && !text.empty();
}

// Values that are all positive and spread over more than a factor 20 are drawn on a log axis
// (the hexapod study's Figs. 5–6 span three decades of training length and error).
bool SpansDecades(const std::vector<double>& v) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (double x : v) {
    if (!std::isfinite(x)) continue;
    if (x <= 0.0) return false;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  return hi > 0.0 && hi >= 20.0 * lo;
}

std::string FileStem(const std::string& key) {
  std::string s = key;
  for (char& c : s) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '-') c = '_';
  }
  return s;
}

// The rows of one evaluation set, with their axis labels and metric value.
struct Sample {
  int run = 0;
  int point = 0;
  std::vector<std::string> labels;  // per axis
  double value = 0.0;
};

// Groups of samples in first-appearance order of their key.
template <typename KeyFn>
std::vector<std::pair<std::string, std::vector<const Sample*>>> GroupBy(
    const std::vector<Sample>& samples, KeyFn key) {
  std::vector<std::pair<std::string, std::vector<const Sample*>>> out;
  std::map<std::string, size_t> where;
  for (const Sample& s : samples) {
    const std::string k = key(s);
    auto it = where.find(k);
    if (it == where.end()) {
      it = where.emplace(k, out.size()).first;
      out.emplace_back(k, std::vector<const Sample*>{});
    }
    out[it->second].second.push_back(&s);
  }
  return out;
}

std::string Join(const std::vector<std::string>& keys, const std::vector<std::string>& labels,
                 size_t skip) {
  std::string out;
  for (size_t i = 0; i < keys.size(); ++i) {
    if (i == skip) continue;
    out += (out.empty() ? "" : ", ") + keys[i] + " = " + labels[i];
  }
  return out;
}

struct Comparison {
  std::string title;                 // the slice ("model.units = [64]") or "pooled"
  std::vector<stats::Group> groups;  // the axis's values
  std::vector<stats::SampleSummary> summaries;
  bool tested = false;  // ANOVA + Tukey (every group has >= 2 values, >= 2 groups)
  stats::GroupComparison comparison;
};

Comparison Compare(const std::string& title,
                   const std::vector<std::pair<std::string, std::vector<const Sample*>>>& by_value,
                   const ReportOptions& options) {
  Comparison c;
  c.title = title;
  for (const auto& [label, samples] : by_value) {
    stats::Group g{label, {}};
    for (const Sample* s : samples) g.values.push_back(s->value);
    c.groups.push_back(std::move(g));
  }
  c.summaries = stats::SummarizeGroups(c.groups);
  c.tested = c.groups.size() >= 2 &&
             std::all_of(c.groups.begin(), c.groups.end(),
                         [](const stats::Group& g) { return g.values.size() >= 2; });
  if (c.tested) {
    stats::GroupComparisonOptions o;
    o.tukey.alpha = options.alpha;
    o.letter_order = stats::LetterOrder::kGroupOrder;
    c.comparison = stats::CompareGroups(c.groups, o);
  }
  return c;
}

std::string ComparisonMarkdown(const Comparison& c, const std::string& axis,
                               const std::string& metric) {
  std::string md = fmt::format(
      "**{}**\n\n| {} | n | {} mean ± std | min | Q1 | median | Q3 | "
      "max |{}\n|---|---|---|---|---|---|---|---|{}\n",
      c.title, axis, metric, c.tested ? " letters |" : "", c.tested ? "---|" : "");
  for (size_t i = 0; i < c.groups.size(); ++i) {
    const stats::SampleSummary& s = c.summaries[i];
    md += fmt::format("| {} | {} | {} ± {} | {} | {} | {} | {} | {} |{}\n", c.groups[i].name, s.n,
                      TableNumber(s.mean), TableNumber(s.std), TableNumber(s.min),
                      TableNumber(s.q1), TableNumber(s.median), TableNumber(s.q3),
                      TableNumber(s.max), c.tested ? " " + c.comparison.letters[i] + " |" : "");
  }
  if (c.tested) {
    const stats::AnovaTable& a = c.comparison.anova;
    md += fmt::format(
        "\nOne-way ANOVA: F({}, {}) = {:.4g}, p = {:.4g}. Values sharing a letter do "
        "not differ at family-wise α = {} (Tukey HSD).\n",
        a.df_between, a.df_within, a.f, a.p, c.comparison.tukey.alpha);
    if (c.groups.size() <= 8) {
      md += "\n| pair | difference | CI low | CI high | p adj |\n|---|---|---|---|---|\n";
      for (const stats::TukeyPair& p : c.comparison.tukey.pairs) {
        md += fmt::format("| {} − {} | {} | {} | {} | {:.4g} |\n", p.name_a, p.name_b,
                          TableNumber(p.diff), TableNumber(p.lower), TableNumber(p.upper), p.p);
      }
    }
  } else {
    md += "\n(no test: it needs two or more values, each with two or more runs)\n";
  }
  return md + "\n";
}

// Sums and counts of a loss per epoch, over runs.
using EpochSums = std::map<int, std::pair<double, int>>;

// Adds one run's history.csv (if it has one) to the training and validation sums.
void AddRunHistory(const fs::path& history, EpochSums* tr, EpochSums* va) {
  std::error_code ec;
  if (!fs::is_regular_file(history, ec)) return;
  const Table t = ReadCsvFile(history, false);
  const int e = t.Find("epoch"), a = t.Find("train_loss"), b = t.Find("val_loss");
  if (e < 0 || a < 0 || b < 0) return;
  const auto add = [](EpochSums* sums, double epoch, double x) {
    auto& acc = (*sums)[static_cast<int>(epoch)];
    acc.first += x;
    ++acc.second;
  };
  for (const auto& r : t.rows) {
    double epoch, x, y;
    if (!ParseNumber(r[static_cast<size_t>(e)], &epoch)) continue;
    if (ParseNumber(r[static_cast<size_t>(a)], &x) && std::isfinite(x)) add(tr, epoch, x);
    if (ParseNumber(r[static_cast<size_t>(b)], &y) && std::isfinite(y)) add(va, epoch, y);
  }
}

// The mean loss per epoch as a line.
plot::Series MeanCurve(const std::string& label, const EpochSums& sums) {
  plot::Series s{label, {}, {}, {}, "line"};
  for (const auto& [epoch, acc] : sums) {
    s.x.push_back(epoch);
    s.y.push_back(acc.first / acc.second);
  }
  return s;
}

// Training curves: mean over a point's runs of each epoch's losses.
plot::Figure CurvesFigure(const fs::path& dir, const std::vector<Sample>& samples,
                          const std::vector<std::string>& axes, int max_points) {
  plot::Figure f;
  f.file = "curves";
  f.title = "Training curves (mean over each point's runs)";
  plot::Panel train{"training loss (normalised MSE)", "epoch", "loss", false, true, {}, {}};
  plot::Panel val{"validation loss (normalised MSE)", "epoch", "loss", false, true, {}, {}};
  const auto points = GroupBy(samples, [](const Sample& s) { return std::to_string(s.point); });
  int shown = 0;
  for (const auto& [key, runs] : points) {
    if (shown++ >= max_points) break;
    EpochSums tr, va;
    for (const Sample* s : runs) {
      AddRunHistory(dir / "runs" / fmt::format("r{:04d}", s->run) / "history.csv", &tr, &va);
    }
    const std::string label = Join(axes, runs.front()->labels, axes.size());
    const std::string name = label.empty() ? "runs" : label;
    plot::Series st = MeanCurve(name, tr);
    plot::Series sv = MeanCurve(name, va);
    if (!st.x.empty()) train.series.push_back(std::move(st));
    if (!sv.x.empty()) val.series.push_back(std::move(sv));
  }
  if (!train.series.empty()) f.panels.push_back(std::move(train));
  if (!val.series.empty()) f.panels.push_back(std::move(val));
  return f;
}

// Measured against predicted outputs of one run on the first file of an evaluation set.
plot::Figure PredictionFigure(const fs::path& dir, int run, const std::string& eval,
                              int max_samples, std::string* described) {
  plot::Figure f;
  const fs::path run_dir = dir / "runs" / fmt::format("r{:04d}", run);
  std::ifstream in(run_dir / "run.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  std::string path;
  for (const auto& e : j.at("evaluate")) {
    if (e.at("name") == eval) path = e.at("path").get<std::string>();
  }
  if (path.empty()) return f;
  std::vector<std::string> files = {path};
  if (fs::is_directory(path)) files = {data::ListDataFiles(path).front()};
  const train::TrainedModel model = train::LoadTrainedModel(run_dir / "model.h5");
  data::ReadOptions ro;
  ro.on_bad_row = data::StringToOnBadRow(j.value("on_bad_row", "error"));
  const data::Dataset d = data::ReadDataset(files, ro, nullptr);
  const std::vector<train::FilePrediction> p = train::PredictDataset(model, d, {});
  const train::FilePrediction& fp = p.front();
  const double dt = d.trajectories.front().dt;
  const auto n = std::min<Eigen::Index>(fp.predicted.rows(), max_samples);
  f.file = "predicted";
  f.title = fmt::format("{}: r{:04d} on {}", eval, run, fp.name);
  for (size_t o = 0; o < model.columns.outputs.size(); ++o) {
    plot::Panel panel{
        model.columns.outputs[o], dt > 0 ? "time [s]" : "sample", "", false, false, {}, {}};
    plot::Series measured{"measured", {}, {}, {}, "line"};
    plot::Series predicted{"predicted", {}, {}, {}, "line"};
    for (Eigen::Index i = 0; i < n; ++i) {
      const double t = dt > 0 ? static_cast<double>(fp.rows[static_cast<size_t>(i)]) * dt
                              : static_cast<double>(fp.rows[static_cast<size_t>(i)]);
      measured.x.push_back(t);
      predicted.x.push_back(t);
      measured.y.push_back(fp.measured(i, static_cast<Eigen::Index>(o)));
      predicted.y.push_back(fp.predicted(i, static_cast<Eigen::Index>(o)));
    }
    panel.series = {std::move(measured), std::move(predicted)};
    f.panels.push_back(std::move(panel));
  }
  *described =
      fmt::format("run r{:04d} (the lowest on {}) on {}, first {} samples", run, eval, fp.name, n);
  return f;
}

// The columns of results.csv that a report reads.
struct ResultColumns {
  int metric = -1;
  int eval = -1;
  int status = -1;
  int run = -1;
  int point = -1;
};

ResultColumns FindResultColumns(const Table& t, const fs::path& csv, const std::string& metric) {
  ResultColumns c;
  c.metric = t.Find(metric);
  c.eval = t.Find("eval");
  c.status = t.Find("status");
  c.run = t.Find("run");
  c.point = t.Find("point");
  if (c.metric < 0) {
    throw Error(fmt::format("{}: no column '{}' (columns: {})", csv.string(), metric,
                            fmt::join(t.header, ", ")));
  }
  if (c.eval < 0 || c.status < 0 || c.run < 0 || c.point < 0) {
    throw Error(fmt::format("{}: not a sweep results table (needs run, point, eval, status)",
                            csv.string()));
  }
  return c;
}

// The evaluation sets there are, in order.
std::vector<std::string> EvaluationSets(const Table& t, const ResultColumns& cols,
                                        const fs::path& csv) {
  std::vector<std::string> sets;
  for (const auto& r : t.rows) {
    const std::string& e = r[static_cast<size_t>(cols.eval)];
    if (!e.empty() && std::find(sets.begin(), sets.end(), e) == sets.end()) sets.push_back(e);
  }
  if (sets.empty()) throw Error(fmt::format("{}: no finished run succeeded", csv.string()));
  return sets;
}

// The requested set, or by default the second (the first held-out one) if there is one.
std::string ChooseEvaluationSet(const std::vector<std::string>& sets, const std::string& requested,
                                const fs::path& csv) {
  std::string eval = requested;
  if (eval.empty()) eval = sets.size() > 1 ? sets[1] : sets[0];
  if (std::find(sets.begin(), sets.end(), eval) == sets.end()) {
    throw Error(fmt::format("{}: no evaluation set '{}' (sets: {})", csv.string(), eval,
                            fmt::join(sets, ", ")));
  }
  return eval;
}

void CheckGroupAxis(const fs::path& dir, const std::vector<std::string>& axes,
                    const std::string& group) {
  if (group.empty()) return;
  if (std::find(axes.begin(), axes.end(), group) == axes.end()) {
    throw Error(fmt::format("{}: '{}' is not an axis of this sweep (axes: {})", dir.string(), group,
                            axes.empty() ? "none" : fmt::format("{}", fmt::join(axes, ", "))));
  }
}

// The successful rows on one evaluation set; *failed counts the rows of failed runs.
std::vector<Sample> CollectSamples(const Table& t, const ResultColumns& cols,
                                   const std::vector<int>& axis_cols, const std::string& eval,
                                   const fs::path& csv, const std::string& metric, int* failed) {
  std::vector<Sample> samples;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const auto& r = t.rows[i];
    if (r[static_cast<size_t>(cols.status)] != "ok") {
      ++*failed;
      continue;
    }
    if (r[static_cast<size_t>(cols.eval)] != eval) continue;
    Sample s;
    double v;
    if (!ParseNumber(r[static_cast<size_t>(cols.metric)], &v) || !std::isfinite(v)) {
      throw Error(fmt::format("{}: row {}: '{}' is not a finite number: '{}'", csv.string(), i + 2,
                              metric, r[static_cast<size_t>(cols.metric)]));
    }
    s.value = v;
    double run, point;
    ParseNumber(r[static_cast<size_t>(cols.run)].substr(1), &run);
    ParseNumber(r[static_cast<size_t>(cols.point)], &point);
    s.run = static_cast<int>(run);
    s.point = static_cast<int>(point);
    for (int c : axis_cols) s.labels.push_back(c >= 0 ? r[static_cast<size_t>(c)] : "");
    samples.push_back(std::move(s));
  }
  return samples;
}

// One row per point: its axis labels and the metric's summary over its runs.
std::string PointsMarkdown(const std::vector<std::string>& axes, const std::vector<Sample>& samples,
                           const std::string& metric) {
  std::string md = "## Points\n\n|";
  for (const std::string& a : axes) md += " " + a + " |";
  md += fmt::format(" runs | {} mean ± std | min | median | max |\n|", metric);
  for (size_t i = 0; i < axes.size() + 5; ++i) md += "---|";
  md += "\n";
  for (const auto& [key, runs] :
       GroupBy(samples, [](const Sample& s) { return std::to_string(s.point); })) {
    std::vector<double> v;
    for (const Sample* s : runs) v.push_back(s->value);
    const stats::SampleSummary s = stats::Summarize(v);
    md += "|";
    for (const std::string& l : runs.front()->labels) md += " " + l + " |";
    md += fmt::format(" {} | {} ± {} | {} | {} | {} |\n", s.n, TableNumber(s.mean),
                      TableNumber(s.std), TableNumber(s.min), TableNumber(s.median),
                      TableNumber(s.max));
  }
  return md + "\n";
}

// The figures of a report, each with its caption.
struct ReportFigures {
  std::vector<plot::Figure> figures;
  std::vector<std::pair<std::string, std::string>> notes;  // file, caption

  void Add(plot::Figure f, const std::string& caption) {
    notes.emplace_back(f.file, caption);
    figures.push_back(std::move(f));
  }
};

// True if every group of every comparison is named by a number (the axis can be an x axis).
bool IsNumericAxis(const std::vector<Comparison>& comparisons) {
  bool numeric = true;
  for (const Comparison& c : comparisons) {
    for (const stats::Group& g : c.groups) {
      double v;
      numeric = numeric && ParseNumber(g.name, &v);
    }
  }
  return numeric;
}

// Error bars against a numeric axis, one series per slice.
plot::Figure ErrorBarFigure(const std::vector<Comparison>& comparisons, const std::string& axis,
                            const std::string& eval, const std::string& metric) {
  plot::Figure f;
  f.file = fmt::format("{}_vs_{}", metric, FileStem(axis));
  f.title = fmt::format("{} ({}) against {}", metric, eval, axis);
  plot::Panel p{"mean ± std over runs", axis, metric, false, false, {}, {}};
  for (const Comparison& c : comparisons) {
    plot::Series s{c.title, {}, {}, {}, "line+markers"};
    for (size_t g = 0; g < c.groups.size(); ++g) {
      double x;
      ParseNumber(c.groups[g].name, &x);
      s.x.push_back(x);
      s.y.push_back(c.summaries[g].mean);
      s.yerr.push_back(std::isfinite(c.summaries[g].std) ? c.summaries[g].std : 0.0);
    }
    p.series.push_back(std::move(s));
  }
  std::vector<double> xs, ys;
  for (const plot::Series& s : p.series) {
    xs.insert(xs.end(), s.x.begin(), s.x.end());
    ys.insert(ys.end(), s.y.begin(), s.y.end());
  }
  p.logx = SpansDecades(xs);
  p.logy = SpansDecades(ys);
  f.panels.push_back(std::move(p));
  return f;
}

// Box plots with letters, a panel per slice (at most 12).
plot::Figure BoxFigure(const std::vector<Comparison>& comparisons, const std::string& axis,
                       const std::string& eval, const std::string& metric) {
  plot::Figure box;
  box.file = "box_" + FileStem(axis);
  box.title = fmt::format("{} ({}) per {}", metric, eval, axis);
  for (size_t i = 0; i < comparisons.size() && i < 12; ++i) {
    const Comparison& c = comparisons[i];
    plot::Panel p{c.title, axis, metric, false, false, {}, {}};
    std::vector<double> all;
    for (size_t g = 0; g < c.groups.size(); ++g) {
      p.boxes.push_back({c.groups[g].name, c.groups[g].values,
                         c.tested ? c.comparison.letters[g] : std::string()});
      all.insert(all.end(), c.groups[g].values.begin(), c.groups[g].values.end());
    }
    p.logy = SpansDecades(all);
    box.panels.push_back(std::move(p));
  }
  return box;
}

// The section of one axis: its comparisons per slice of the other axes (and pooled), in
// markdown, and its figures.
std::string AxisSection(const std::vector<Sample>& samples, const std::vector<std::string>& axes,
                        size_t a, const std::string& eval, const ReportOptions& options,
                        ReportFigures* figures) {
  std::string md = fmt::format("## {}\n\n", axes[a]);
  const auto slices = GroupBy(samples, [&](const Sample& s) { return Join(axes, s.labels, a); });
  std::vector<Comparison> comparisons;
  for (const auto& [title, members] : slices) {
    std::vector<Sample> slice;
    for (const Sample* s : members) slice.push_back(*s);
    comparisons.push_back(Compare(title.empty() ? "all runs" : title,
                                  GroupBy(slice, [&](const Sample& s) { return s.labels[a]; }),
                                  options));
  }
  for (const Comparison& c : comparisons) md += ComparisonMarkdown(c, axes[a], options.metric);
  if (slices.size() > 1) {
    md += ComparisonMarkdown(
        Compare(fmt::format("pooled over the other axes"),
                GroupBy(samples, [&](const Sample& s) { return s.labels[a]; }), options),
        axes[a], options.metric);
  }
  if (IsNumericAxis(comparisons)) {
    plot::Figure f = ErrorBarFigure(comparisons, axes[a], eval, options.metric);
    const std::string caption = f.title;
    figures->Add(std::move(f), caption);
  }
  plot::Figure box = BoxFigure(comparisons, axes[a], eval, options.metric);
  const std::string caption = box.title;
  figures->Add(std::move(box), caption);
  return md;
}

// The training curves and, on a held-out set, the predictions of the best run.
void AddRunFigures(const fs::path& dir, const std::vector<Sample>& samples,
                   const std::vector<std::string>& axes, const std::string& eval,
                   const ReportOptions& options, ReportFigures* figures) {
  plot::Figure curves = CurvesFigure(dir, samples, axes, 12);
  if (!curves.panels.empty()) {
    const std::string caption = curves.title;
    figures->Add(std::move(curves), caption);
  }
  if (eval == "validation" || samples.empty()) return;
  const Sample& best =
      *std::min_element(samples.begin(), samples.end(),
                        [](const Sample& x, const Sample& y) { return x.value < y.value; });
  std::string described;
  plot::Figure f = PredictionFigure(dir, best.run, eval, options.max_samples, &described);
  if (!f.panels.empty()) figures->Add(std::move(f), "Measured and predicted: " + described);
}

std::string FiguresMarkdown(const ReportFigures& figures) {
  std::string md = "## Figures\n\n";
  for (const auto& [file, caption] : figures.notes) {
    md += fmt::format("{}\n\n![{}]({}.png) ([SVG]({}.svg))\n\n", caption, caption, file, file);
  }
  return md;
}

}  // namespace

bool ReportOptions::IsValid(std::string* error) const {
  if (!(alpha > 0.0 && alpha < 1.0)) {
    if (error != nullptr) *error = "--alpha must be in (0, 1)";
    return false;
  }
  if (max_samples < 1) {
    if (error != nullptr) *error = "max_samples must be >= 1";
    return false;
  }
  return true;
}

ReportSummary WriteReport(const fs::path& dir, const ReportOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  const SweepInfo info = ReadSweepInfo(dir);
  const fs::path csv = dir / "results.csv";
  std::error_code ec;
  if (!fs::is_regular_file(csv, ec)) {
    throw Error(fmt::format("{}: no results yet (no finished run)", dir.string()));
  }
  const Table t = ReadCsvFile(csv, true);
  const ResultColumns cols = FindResultColumns(t, csv, options.metric);
  const std::vector<std::string> sets = EvaluationSets(t, cols, csv);
  const std::string eval = ChooseEvaluationSet(sets, options.eval, csv);
  const std::vector<std::string>& axes = info.axes;
  CheckGroupAxis(dir, axes, options.group);
  std::vector<int> axis_cols;
  axis_cols.reserve(axes.size());
  for (const std::string& a : axes) axis_cols.push_back(t.Find(a));
  int failed = 0;
  const std::vector<Sample> samples =
      CollectSamples(t, cols, axis_cols, eval, csv, options.metric, &failed);

  const fs::path out = options.out_dir.empty() ? dir / "report" : options.out_dir;
  const SweepCounts counts = CountRuns(dir);
  std::string md = fmt::format("# {}\n\n", info.title);
  md += fmt::format(
      "Sweep folder `{}` (spec `{}`): {} of {} runs done, {} failed, {} left. Metric "
      "`{}` on the evaluation set `{}` ({} rows; sets: {}).\n\n",
      dir.string(), info.spec.string(), counts.done, counts.total, counts.failed, counts.left(),
      options.metric, eval, samples.size(), fmt::join(sets, ", "));
  md += PointsMarkdown(axes, samples, options.metric);
  ReportFigures figures;
  for (size_t a = 0; a < axes.size(); ++a) {
    if (!options.group.empty() && axes[a] != options.group) continue;
    md += AxisSection(samples, axes, a, eval, options, &figures);
  }
  AddRunFigures(dir, samples, axes, eval, options, &figures);

  ReportSummary summary;
  summary.eval = eval;
  summary.rows = static_cast<int>(samples.size());
  if (options.figures) {
    summary.figures = plot::Render(figures.figures, out, options.render);
    md += FiguresMarkdown(figures);
  }
  if (failed > 0) md += fmt::format("{} failed runs are left out (see results.csv).\n", failed);
  summary.markdown = out / "README.md";
  io::WriteFileAtomic(summary.markdown, md);
  return summary;
}

}  // namespace dynid::sweep
