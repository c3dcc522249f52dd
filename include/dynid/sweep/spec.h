// Sweep specifications (`dynid sweep run --spec F`): a base training configuration, axes over
// any of its keys, repeats with fresh seeds, an optional leave-one-trajectory-out fold scheme
// and the data each trained model is evaluated on. docs/sweeps.md describes the file; a spec is
// as strict as a training configuration: every problem is refused, with the spec's file, line
// and column, before anything runs.
//
//   base = "nid.toml"                 # a training config, relative to this file
//   mode = "grid"                     # every combination; "zip" pairs the axes' lists
//   repeats = 3
//   [set]                             # fixed overrides for every point
//   "training.epochs" = 60
//   [axes]                            # dotted config keys, each with its values
//   "data.past" = [1, 2, 3, 5, 7]
//   "model.units" = [[32], [64], [128]]
//   "data.files" = { helices = ["sin_*"], random_only = ["Random*"] }   # labelled values
//   [tie]                             # keys that take another axis's value at every point
//   "data.future" = "data.past"
//   [folds]                           # optional: every point over every fold
//   kind = "loto"
//   [evaluate]
//   data = ["../data/test"]           # files or folders, relative to this file
#ifndef DYNID_SWEEP_SPEC_H_
#define DYNID_SWEEP_SPEC_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/io/config.h"

namespace dynid::sweep {

enum class SweepMode {
  kGrid,  // every combination of the axes' values (the first axis varies slowest)
  kZip,   // the i-th value of every axis together (axes of equal length)
};
const char* SweepModeToString(SweepMode mode);
// "grid" or "zip"; false (leaving *mode alone) for anything else.
bool StringToSweepMode(std::string_view s, SweepMode* mode);

enum class FoldScheme {
  kNone,
  // Leave one trajectory out: for each data file, train on the others (validating on the next
  // file in name order, or as the base configuration says) and evaluate on the held-out file.
  kLeaveOneTrajectoryOut,
};
const char* FoldSchemeToString(FoldScheme scheme);  // "none", "loto" ([folds] kind)
// "none" or "loto"; false (leaving *scheme alone) for anything else.
bool StringToFoldScheme(std::string_view s, FoldScheme* scheme);

// One configuration value set by the spec: a [set] entry, an axis value or a tie.
struct Setting {
  std::string key;    // dotted configuration key ("training.epochs")
  std::string toml;   // the value as TOML text ("60", "[64]", "\"skip\"")
  std::string where;  // "spec.toml:12:1" (or "--set '...'")
};

struct AxisValue {
  std::string label;  // the label of a labelled value, else the value's TOML text
  std::string toml;   // the value as TOML text
};

struct Axis {
  std::string key;    // dotted configuration key
  std::string where;  // spec file:line:column of the axis
  std::vector<AxisValue> values;
};

struct Tie {
  std::string key;   // the configuration key that follows
  std::string axis;  // the axis key it takes its value from
  std::string where;
};

struct EvalSet {
  std::string name;            // file or folder name ("test" for a fold's held-out file)
  std::filesystem::path path;  // absolute
};

struct SweepSpec {
  std::filesystem::path path;  // the spec file (absolute)
  std::filesystem::path base;  // the training configuration (absolute)
  std::string title;           // for reports; default: the spec's file name
  SweepMode mode = SweepMode::kGrid;
  int repeats = 1;
  std::vector<Setting> set;
  std::vector<Axis> axes;  // in the order written
  std::vector<Tie> ties;
  FoldScheme folds = FoldScheme::kNone;
  bool fold_validation_next = true;  // loto: validate on the next file in name order
  int fold_count = 0;                // loto: only the first N folds (0 = all)
  std::vector<EvalSet> evaluate;
  data::OnBadRow evaluate_on_bad_row = data::OnBadRow::kError;  // [evaluate] on_bad_row
  // Runs whose configurations differ only in training.epochs form a chain: each continues the
  // next shorter one's final state instead of training from the start (RunOne), with the same
  // result bit for bit, so an epochs axis of E_1 < … < E_n costs E_n epochs, not their sum.
  bool chain_epochs = false;
  std::string text;  // the effective spec (after --set) as TOML, for the record

  // Reads `path` and applies `overrides` ("key=value" as for `dynid train --set`; keys inside
  // [set] and [axes] are written "set.training.epochs=2", "axes.data.past=[1, 3]"). Throws
  // dynid::Error with file:line:column for every defect of the file itself; the configuration
  // keys are checked by ExpandRuns.
  static SweepSpec FromFile(const std::filesystem::path& path,
                            const std::vector<std::string>& overrides = {});
  // Number of axis combinations.
  int NumPoints() const;
  // Column names of a results table for the axes and ties (their keys).
  std::vector<std::string> AxisColumns() const;
};

// One training run of a sweep: an axis combination, a repeat and a fold.
struct RunSpec {
  int index = 0;                              // 0-based; its folder is runs/<id()>
  int point = 0;                              // axis combination
  int repeat = 0;                             // 0-based
  std::string fold;                           // the held-out file's name ("" without folds)
  std::vector<std::string> labels;            // per AxisColumns() entry, as written
  std::uint64_t train_seed = 0;               // training.seed of this run
  std::uint64_t split_seed = 0;               // split.seed of this run
  std::vector<io::ConfigOverride> overrides;  // applied to the base configuration
  std::vector<EvalSet> evaluate;
  std::string config_toml;  // the resolved configuration (absolute paths): `dynid train
                            // --config` on it alone runs this run

  std::string id() const;  // "r0007"
};

// Every run of `spec` in index order (point-major, then repeat, then fold), with its
// configuration resolved and checked as `dynid train` would check it. A problem names the
// spec line of the axis, [set] entry or tie that caused it.
std::vector<RunSpec> ExpandRuns(const SweepSpec& spec);

// A digest of the runs (ids, resolved configurations, evaluation sets): two sweeps with the
// same fingerprint run the same trainings. 16 hex digits (FNV-1a, 64 bits).
std::string Fingerprint(const std::vector<RunSpec>& runs);

}  // namespace dynid::sweep

#endif  // DYNID_SWEEP_SPEC_H_
