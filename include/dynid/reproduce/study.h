// `dynid reproduce <study>`: the four studies' tables and figures from one command. A study is
// a manifest, experiments/<study>/reproduce.toml (docs/reproduce.md), of items in the papers'
// numbering; each item runs dynid commands (simulate, train, identify, ...) and/or a sweep
// spec, then lays our numbers beside the paper's in DIR/<study>/README.md with the figures, the
// exact commands and one line per deviation. Everything resumes: a finished step is not run
// again (its command line is recorded), a sweep resumes as `dynid sweep run` does.
//
//   study = "joint-module"
//   title = "Friction identification of a joint module"
//   paper = "joint_module_friction_observer.txt"        # in ${DYNID_SHARED_DIR}/papers
//   [[item]]
//   id = "table3"
//   title = "Table III: identified friction"
//   deviations = ["simulated bench: the study's recordings are not public"]
//   [[item.step]]                                       # run in the item's folder
//   args = ["simulate", "joint_module", "--config", "{study}/simulate.toml", "--out", "sim"]
//   quick = ["--set", "recordings.duration=5"]          # appended under --quick
//   [[item.step]]
//   args = ["identify", "--config", "{study}/identify.toml", "--json"]
//   stdout = "identify.json"
//   [[item.value]]
//   name = "f_c [Nm]"
//   paper = "image only"
//   json = "identify.json"
//   pointer = "/parameters/f_c"
//   truth_json = "sim/truth.json"                       # optional: a simulator's truth
//   truth_pointer = "/coulomb"
#ifndef DYNID_REPRODUCE_STUDY_H_
#define DYNID_REPRODUCE_STUDY_H_

#include <atomic>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dynid/sweep/backend.h"

namespace dynid::reproduce {

// The studies dynid reproduces, in the order `dynid reproduce all` runs them.
const std::vector<std::string>& StudyNames();

// One dynid command of an item. Arguments may hold {study} (the manifest's folder), {item} (the
// item's output folder, also the working directory), {shared} (DYNID_SHARED_DIR) and
// {baxter_test} (--baxter-test).
struct Step {
  std::vector<std::string> args;
  std::vector<std::string> quick;  // appended under --quick
  std::string stdout_file;         // item-relative file for the command's stdout ("" = log)
  std::string where;               // manifest file:line
};

// A sweep of an item and how its table is read.
struct SweepItem {
  std::string spec;                          // sweep spec (placeholders allowed)
  std::vector<std::string> quick;            // spec overrides under --quick ("repeats=1", ...)
  std::vector<std::string> set;              // spec overrides always
  std::string metric = "mae_mean";           // results.csv column
  std::string group;                         // axis whose values are the table's rows
  std::string columns;                       // optional: a column of ours per value of this axis
  std::vector<std::string> also;             // more metrics: a table and figures each
  std::string eval;                          // evaluation set ("" = validation)
  std::vector<std::string> where;            // row filters "column=value"
  std::vector<std::string> quick_where;      // under --quick (default: where)
  std::string paper_column;                  // what the paper reports per group ("MSE from Fig. 4")
  std::map<std::string, std::string> paper;  // group value → the paper's figure
  std::string where_in_manifest;
};

// One quantity of an item: the paper's value and ours (and, for simulators, the truth).
struct Value {
  std::string name;
  std::string paper;  // as the paper gives it
  // Ours: a JSON file of the item (and a JSON pointer into it), or a sweep metric.
  std::string json;
  std::string pointer;
  std::string sweep_metric;
  std::string missing;                   // or why ours is not computed (yet)
  std::vector<std::string> where;        // sweep row filters
  std::vector<std::string> quick_where;  // under --quick (default: where)
  double scale = 1.0;                    // ours × scale (unit conversion)
  std::string truth_json;
  std::string truth_pointer;
  std::string where_in_manifest;
};

// An item's `when` / `unless` in the manifest: absent, or "baxter_test" (--baxter-test given).
enum class ItemCondition { kNone, kBaxterTest };

struct Item {
  std::string id;
  std::string title;
  ItemCondition when = ItemCondition::kNone;    // kBaxterTest: runs only with --baxter-test
  ItemCondition unless = ItemCondition::kNone;  // kBaxterTest: runs only without it
  std::vector<Step> steps;
  std::optional<SweepItem> sweep;
  std::vector<Value> values;
  std::vector<std::string> deviations;
  std::string note;
  // Images the steps wrote (item-relative PNG paths), shown in the README; a missing one fails
  // the item.
  std::vector<std::string> figures;
};

struct Study {
  std::filesystem::path file;  // the manifest (absolute)
  std::filesystem::path dir;   // its folder
  std::string name;
  std::string title;
  std::string paper;
  std::string note;
  std::vector<Item> items;

  // Reads a manifest strictly: an unknown key, a wrong type, a duplicate item id, an item with
  // neither steps nor a sweep is refused with the file's line and column.
  static Study FromFile(const std::filesystem::path& path);
};

// The manifest of a study given by name (experiments_dir/<name>/reproduce.toml) or by path.
std::filesystem::path FindStudy(const std::string& name_or_path,
                                const std::filesystem::path& experiments_dir);

// Where the sweeps of a study run (--backend): the sweep module's enum and spellings.
using sweep::StringToSweepBackend;
using sweep::SweepBackend;
using sweep::SweepBackendToString;

struct ReproduceOptions {
  std::filesystem::path out;  // DIR: DIR/<study>/ is written
  bool quick = false;         // reduced sizes (a few minutes for all four studies)
  SweepBackend backend = SweepBackend::kLocal;
  std::string only;                   // one item id ("" = all)
  std::filesystem::path program;      // dynid for steps and runs ("" = this executable)
  std::filesystem::path shared;       // {shared} ("" = $DYNID_SHARED_DIR, else ../shared)
  std::filesystem::path baxter_test;  // the released Baxter test trajectories ("" = none)
  int jobs = 0;                       // sweeps: runs at once (0 = automatic)
  bool progress = true;
  const std::atomic<bool>* stop = nullptr;

  bool IsValid(std::string* error) const;
};

struct ItemSummary {
  std::string id;
  bool ran = false;  // false: skipped (--only, when/unless)
  bool ok = false;
  std::string error;
  double seconds = 0.0;           // this invocation
  double recorded_seconds = 0.0;  // the steps' and sweep runs' recorded wall time
};

struct ReproduceSummary {
  std::filesystem::path readme;
  std::vector<ItemSummary> items;
  double seconds = 0.0;
  bool interrupted = false;
  int failed() const;
};

// Runs (or resumes) every item of `study` and writes options.out/<study>/README.md. A failing
// item is recorded in the README (its error and log) and the others go on.
ReproduceSummary Reproduce(const Study& study, const ReproduceOptions& options);

}  // namespace dynid::reproduce

#endif  // DYNID_REPRODUCE_STUDY_H_
