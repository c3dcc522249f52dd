// `dynid stats`: statistics of results tables (CSV, one row per run): per-group summaries,
// one-way ANOVA, Tukey HSD and compact letter display. The work is done by dynid::stats; this
// file parses options and prints (text or one JSON object).
#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/stats/group_comparison.h"
#include "dynid/stats/letters.h"
#include "dynid/stats/results_csv.h"

namespace dynid::cli {
namespace {

struct StatsArguments {
  std::string results;
  std::string group;
  std::string metric;
  double alpha = 0.05;
  std::string letters = "given";
  bool json = false;
  std::vector<std::string> where;  // column=value
};

stats::GroupedColumnOptions TableOptions(const StatsArguments& args, std::size_t* skipped) {
  stats::GroupedColumnOptions o;
  for (const std::string& w : args.where) {
    const size_t eq = w.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw Error(fmt::format("--where '{}': expected column=value", w));
    }
    o.where.emplace_back(w.substr(0, eq), w.substr(eq + 1));
  }
  // Sweep results tables (dynid sweep run): one evaluation set at a time, failed runs left out.
  o.single_valued = {"eval"};
  o.status_column = "status";
  o.skipped_rows = skipped;
  return o;
}

void NoteSkipped(std::size_t skipped) {
  if (skipped > 0) {
    Print(fmt::format("dynid stats: left out {} rows of failed runs (status is not ok)\n", skipped),
          stderr);
  }
}

void AddTableOptions(CLI::App* command, StatsArguments& args) {
  command
      ->add_option("--results", args.results,
                   "results table: CSV with a header line, one row per run")
      ->required();
  command->add_option("--group", args.group, "column whose text names the group of each row")
      ->required();
  command->add_option("--metric", args.metric, "numeric column to compare")->required();
  command->add_flag("--json", args.json, "print one JSON object instead of tables");
  command->add_option("--where", args.where,
                      "only rows whose column has this text: --where eval=validation "
                      "--where model.units=[64] (repeatable; all must hold). A sweep's "
                      "results.csv needs one evaluation set (--where eval=NAME) when it has "
                      "several; rows of failed runs (status not ok) are left out");
}

// nlohmann::ordered_json keeps the groups in the file's order.
using Json = nlohmann::ordered_json;

void RunAnova(const StatsArguments& args) {
  std::size_t skipped = 0;
  stats::GroupedColumnOptions read_options = TableOptions(args, &skipped);
  read_options.min_groups = 2;
  const auto groups = stats::ReadGroupedColumn(args.results, args.group, args.metric, read_options);
  NoteSkipped(skipped);
  stats::GroupComparisonOptions options;
  options.tukey.alpha = args.alpha;
  options.letter_order = stats::StringToLetterOrder(args.letters);
  const stats::GroupComparison c = stats::CompareGroups(groups, options);
  if (!args.json) {
    Print(stats::FormatGroupComparison(c, args.metric, args.group));
    return;
  }
  Json out;
  out["anova"] = {
      {"F", c.anova.f}, {"df_between", c.anova.df_between}, {"df_within", c.anova.df_within},
      {"p", c.anova.p}, {"ss_between", c.anova.ss_between}, {"ss_within", c.anova.ss_within}};
  Json tukey = Json::array();
  for (const auto& p : c.tukey.pairs) {
    tukey.push_back({{"a", p.name_a},
                     {"b", p.name_b},
                     {"diff", p.diff},
                     {"lower", p.lower},
                     {"upper", p.upper},
                     {"p", p.p}});
  }
  out["tukey"] = tukey;
  Json letters = Json::object();
  Json summary = Json::object();
  for (std::size_t i = 0; i < c.groups.size(); ++i) {
    letters[c.groups[i].name] = c.letters[i];
    summary[c.groups[i].name] = {
        {"n", c.summaries[i].n}, {"mean", c.summaries[i].mean}, {"std", c.summaries[i].std}};
  }
  out["letters"] = letters;
  out["groups"] = summary;
  Print(out.dump(2) + "\n");
}

void RunSummary(const StatsArguments& args) {
  std::size_t skipped = 0;
  const auto groups =
      stats::ReadGroupedColumn(args.results, args.group, args.metric, TableOptions(args, &skipped));
  NoteSkipped(skipped);
  const auto summaries = stats::SummarizeGroups(groups);
  if (!args.json) {
    Print(stats::FormatGroupSummaries(groups, summaries, args.metric, args.group));
    return;
  }
  Json out;
  Json per_group = Json::object();
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const auto& s = summaries[i];
    per_group[groups[i].name] = {{"n", s.n},     {"mean", s.mean}, {"std", s.std},
                                 {"min", s.min}, {"q1", s.q1},     {"median", s.median},
                                 {"q3", s.q3},   {"max", s.max}};
  }
  out["groups"] = per_group;
  Print(out.dump(2) + "\n");
}

void SetupStatsCommand(CLI::App& app) {
  CLI::App* stats = app.add_subcommand(
      "stats",
      "Statistics of results tables: per-group summaries, one-way ANOVA, Tukey HSD and letters.\n"
      "Input: a CSV results file (header line, one row per run) with a group column (text) and\n"
      "a numeric metric column; rows are grouped by the group column's text, in file order.");
  stats->require_subcommand(1);

  auto anova_args = std::make_shared<StatsArguments>();
  CLI::App* anova = stats->add_subcommand(
      "anova",
      "One-way ANOVA of --metric across the groups of --group, then Tukey HSD (Tukey–Kramer for\n"
      "unequal group sizes) for every pair and a compact letter display.\n"
      "Output: the ANOVA table (df, SS, MS, F, p), each pair's difference of means with its\n"
      "simultaneous 1 − alpha confidence interval and adjusted p, and n, mean, std and letters\n"
      "per group (groups sharing a letter do not differ). --json prints one object:\n"
      "{\"anova\": {F, df_between, df_within, p, ss_between, ss_within}, \"tukey\": [{a, b, diff,\n"
      "lower, upper, p}], \"letters\": {group: letters}, \"groups\": {group: {n, mean, std}}}\n"
      "(diff = mean(a) − mean(b)). Needs >= 2 groups of >= 2 values each.");
  AddTableOptions(anova, *anova_args);
  anova
      ->add_option("--alpha", anova_args->alpha,
                   "family-wise error rate of the Tukey intervals and letters")
      ->default_val(0.05)
      ->check(CLI::Range(1e-12, 1.0 - 1e-12));
  anova
      ->add_option("--letters", anova_args->letters,
                   "letter order: 'given' (default: groups in the file's order, which reproduces "
                   "the reference example of algorithms.md section 2) or 'mean' (groups by "
                   "decreasing mean, 'a' = highest)")
      ->default_val("given")
      ->check(CLI::IsMember(NamesOf(stats::kAllLetterOrders, stats::LetterOrderToString)));
  anova->callback([anova_args] { RunAnova(*anova_args); });

  auto summary_args = std::make_shared<StatsArguments>();
  CLI::App* summary = stats->add_subcommand(
      "summary",
      "Per-group summary of --metric: n, mean ± sample standard deviation (n − 1) and the\n"
      "five-number summary (min, Q1, median, Q3, max; quartiles by R's default type 7).\n"
      "--json prints {\"groups\": {group: {n, mean, std, min, q1, median, q3, max}}}.\n"
      "Needs >= 2 values per group.");
  AddTableOptions(summary, *summary_args);
  summary->callback([summary_args] { RunSummary(*summary_args); });
}

}  // namespace
}  // namespace dynid::cli

DYNID_REGISTER_COMMAND(50, dynid::cli::SetupStatsCommand);
