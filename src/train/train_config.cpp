#include "dynid/train/train_config.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"

namespace dynid::train {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

// Upper limits of the integer keys. The settings are 64-bit, but layer sizes, window lengths
// and epoch counts end up in int loops and Eigen indices; a limit far above any real use keeps
// 2^32 + 4 from becoming 4 (issue 19).
constexpr std::int64_t kMaxLayerSize = 16384;
constexpr std::int64_t kMaxWindowSide = 1000000;
constexpr std::int64_t kMaxCount = 1000000000;
constexpr std::int64_t kMaxThreads = 1024;

bool AllInRange(const std::vector<std::int64_t>& v, std::int64_t lo, std::int64_t hi) {
  return std::all_of(v.begin(), v.end(), [&](std::int64_t x) { return x >= lo && x <= hi; });
}

// "key must be in [lo, hi], got v" when v is outside; the key comes first, as FromConfig
// names where its value came from by the message's first word.
bool CheckRange(std::string* error, const char* key, std::int64_t v, std::int64_t lo,
                std::int64_t hi) {
  if (v >= lo && v <= hi) return true;
  return Fail(error, fmt::format("{} must be in [{}, {}], got {}", key, lo, hi, v));
}

// The choice keys' spellings, one table per enum, read in both directions (the value of a key,
// the spelling of a default, the allowed values of an error). An enum that train owns has its
// table here: its values with their spellings, in the order the errors list them.
template <typename E>
struct Spelling {
  E value;
  const char* name;
};

template <typename E, std::size_t N>
std::vector<std::string> Names(const Spelling<E> (&table)[N]) {
  std::vector<std::string> names;
  for (const Spelling<E>& s : table) names.emplace_back(s.name);
  return names;
}

template <typename E, std::size_t N>
const char* NameOf(const Spelling<E> (&table)[N], const E& value) {
  for (const Spelling<E>& s : table) {
    if (s.value == value) return s.name;
  }
  return "unknown";
}

// `what` names the choice in the error ("model configuration").
template <typename E, std::size_t N>
E ValueOf(const Spelling<E> (&table)[N], std::string_view name, const char* what) {
  for (const Spelling<E>& s : table) {
    if (name == s.name) return s.value;
  }
  throw Error(fmt::format("unknown {} '{}', expected one of: {}", what, name,
                          fmt::join(Names(table), ", ")));
}

// An enum that another module spells: its values, in the order the errors list them, and that
// module's name function (its XToString), the one source of the spellings; parsed with
// core/enum_names.h FromName over the same function.
template <typename E, std::size_t N, typename NameFn>
struct NamedBy {
  const E (&values)[N];
  NameFn name;
};
template <typename E, std::size_t N, typename NameFn>
NamedBy(const E (&)[N], NameFn) -> NamedBy<E, N, NameFn>;

template <typename E, std::size_t N, typename NameFn>
std::vector<std::string> Names(const NamedBy<E, N, NameFn>& table) {
  std::vector<std::string> names;
  for (const E& value : table.values) names.emplace_back(table.name(value));
  return names;
}

template <typename E, std::size_t N, typename NameFn>
std::string NameOf(const NamedBy<E, N, NameFn>& table, const E& value) {
  return table.name(value);
}

template <typename E, std::size_t N, typename NameFn>
E ValueOf(const NamedBy<E, N, NameFn>& table, std::string_view name, const char* what) {
  E value{};
  if (FromName(name, table.values, table.name, &value)) return value;
  throw Error(fmt::format("unknown {} '{}', expected one of: {}", what, name,
                          fmt::join(Names(table), ", ")));
}

constexpr Spelling<ModelConfiguration> kConfigurations[] = {{ModelConfiguration::kNid, "nid"},
                                                            {ModelConfiguration::kSid, "sid"},
                                                            {ModelConfiguration::kEsid, "esid"}};
constexpr Spelling<StabilityResidual> kStabilityResiduals[] = {{StabilityResidual::kIss, "iss"},
                                                               {StabilityResidual::kDiss, "diss"}};
constexpr Spelling<SequenceMode> kSequenceModes[] = {{SequenceMode::kWindow, "window"},
                                                     {SequenceMode::kSeries, "series"}};
constexpr Spelling<SplitKind> kSplitKinds[] = {{SplitKind::kShuffle, "shuffle"},
                                               {SplitKind::kTrajectory, "trajectory"},
                                               {SplitKind::kChronological, "chronological"}};
constexpr Spelling<OptimizerKind> kOptimizerKinds[] = {{OptimizerKind::kAdam, "adam"},
                                                       {OptimizerKind::kLm, "lm"}};

constexpr NamedBy kModelKinds{nn::kAllModelKinds, &nn::ModelKindToString};
constexpr NamedBy kActivations{nn::kAllActivations, &nn::ActivationToString};
constexpr NamedBy kOnBadRows{data::kAllOnBadRows, &data::OnBadRowToString};
// "none" and data's normalisers, spelt by NormalizationToString (data::NormalizerKindToString).
constexpr Normalization kNormalizationValues[] = {std::nullopt, data::NormalizerKind::kZScore,
                                                  data::NormalizerKind::kMinMax01,
                                                  data::NormalizerKind::kMinMaxSymmetric};
static_assert(std::size(kNormalizationValues) == 1 + std::size(data::kAllNormalizerKinds),
              "kNormalizationValues: \"none\" and every data::NormalizerKind");
constexpr NamedBy kNormalizations{kNormalizationValues, &NormalizationToString};
constexpr NamedBy kWeightDecayTypes{optim::kWeightDecayTypes, &optim::WeightDecayTypeToString};

// The value of `key` as an enum: io::Config::GetChoice's error (file:line:col, the allowed
// values) for a value outside the table.
template <typename E, typename Table>
E GetEnum(io::Config& c, std::string_view key, const E& fallback, const Table& table) {
  const std::string fallback_name = NameOf(table, fallback);
  return ValueOf(table, c.GetChoice(key, fallback_name, Names(table)), "value");
}

}  // namespace

const char* ModelConfigurationToString(ModelConfiguration configuration) {
  return NameOf(kConfigurations, configuration);
}
ModelConfiguration StringToModelConfiguration(std::string_view s) {
  return ValueOf(kConfigurations, s, "model configuration");
}
const char* SequenceModeToString(SequenceMode mode) { return NameOf(kSequenceModes, mode); }
SequenceMode StringToSequenceMode(std::string_view s) {
  return ValueOf(kSequenceModes, s, "sequence mode");
}
std::string NormalizationToString(const Normalization& normalization) {
  return normalization ? data::NormalizerKindToString(*normalization) : "none";
}

bool IsRecurrent(ModelKind kind) {
  return kind == ModelKind::kBrnn || kind == ModelKind::kGru || kind == ModelKind::kBrnnLstm ||
         kind == ModelKind::kLstm;
}
bool IsBidirectional(ModelKind kind) {
  return kind == ModelKind::kBrnn || kind == ModelKind::kBrnnLstm;
}
bool IsFeedForward(ModelKind kind) { return kind == ModelKind::kMlp || kind == ModelKind::kRelu; }
bool IsLinear(ModelKind kind) { return kind == ModelKind::kOls || kind == ModelKind::kPoly; }

bool ModelSpec::IsValid(std::string* error) const {
  if (IsRecurrent(kind) && (units.empty() || !AllInRange(units, 1, kMaxLayerSize))) {
    return Fail(error, fmt::format("model.units must list layer sizes in [1, {}]", kMaxLayerSize));
  }
  if (kind == ModelKind::kBrnn && units.size() != 1) {
    return Fail(error, "model.units: a brnn has one GRU per direction (give one size)");
  }
  if (!AllInRange(hidden, 1, kMaxLayerSize)) {
    return Fail(error, fmt::format("model.hidden must list widths in [1, {}]", kMaxLayerSize));
  }
  if (IsFeedForward(kind) && hidden.empty()) {
    return Fail(error, std::string("model.hidden: an ") + ModelKindToString(kind) +
                           " needs at least one hidden width");
  }
  if (!(dropout >= 0.0 && dropout < 1.0)) return Fail(error, "model.dropout must be in [0, 1)");
  // Dropout acts on the outputs of dense hidden layers (nn/mlp.cpp, LstmStack): elsewhere a
  // value would change nothing, silently.
  const bool has_dense_hidden =
      IsFeedForward(kind) || (kind == ModelKind::kLstm && !hidden.empty());
  if (dropout > 0.0 && !has_dense_hidden) {
    return Fail(error,
                "model.dropout acts between dense hidden layers (mlp, relu, or lstm with "
                "model.hidden); a " +
                    std::string(ModelKindToString(kind)) +
                    " model has none, so it would change nothing");
  }
  if (!(stability_weight >= 0.0)) return Fail(error, "model.stability_weight must be >= 0");
  if (!(ridge >= 0.0)) return Fail(error, "model.ridge must be >= 0");
  if (!(leaky_slope >= 0.0 && leaky_slope < 1.0)) {
    return Fail(error, "model.leaky_slope must be in [0, 1)");
  }
  return true;
}

bool DataSpec::IsValid(std::string* error) const {
  if (dir.empty()) return Fail(error, "data.dir is not set (use --set data.dir=PATH)");
  if (inputs.empty()) return Fail(error, "data.inputs is empty");
  if (outputs.empty()) return Fail(error, "data.outputs is empty");
  if (!CheckRange(error, "data.past", past, 0, kMaxWindowSide) ||
      !CheckRange(error, "data.future", future, 0, kMaxWindowSide) ||
      !CheckRange(error, "data.stride", stride, 1, kMaxWindowSide) ||
      !CheckRange(error, "data.offset", offset, 0, kMaxWindowSide) ||
      !CheckRange(error, "data.segment_samples", segment_samples, 0, kMaxCount)) {
    return false;
  }
  if (!(dt >= 0.0)) return Fail(error, "data.dt must be >= 0");
  if (!(segment_seconds >= 0.0) || !std::isfinite(segment_seconds)) {
    return Fail(error, "data.segment_seconds must be >= 0 (0: off)");
  }
  if (segment_samples < 0) return Fail(error, "data.segment_samples must be >= 0 (0: off)");
  if (segment_seconds > 0.0 && segment_samples > 0) {
    return Fail(error, "data.segment_seconds and data.segment_samples: set one of them, not both");
  }
  if (segment_seed < -1) return Fail(error, "data.segment_seed must be >= 0 (-1: split.seed)");
  if (!(fraction > 0.0 && fraction <= 1.0)) return Fail(error, "data.fraction must be in (0, 1]");
  return true;
}

bool SplitSpec::IsValid(std::string* error) const {
  if ((kind == SplitKind::kShuffle || kind == SplitKind::kChronological) &&
      !(train_fraction > 0.0 && train_fraction < 1.0)) {
    return Fail(error, "split.train_fraction must be in (0, 1)");
  }
  if (!CheckRange(error, "split.gap", gap, 0, kMaxCount)) return false;
  if (gap > 0 && kind != SplitKind::kChronological) {
    return Fail(error, "split.gap applies to split.kind = \"chronological\" only");
  }
  if (kind == SplitKind::kTrajectory && validation_files.empty() && validation_trajectories < 1) {
    return Fail(error, "split.validation_trajectories must be >= 1");
  }
  return true;
}

// A member like every section's IsValid (TrainConfig::IsValid calls them alike); the enums
// leave nothing to check yet.
// NOLINTNEXTLINE(readability-convert-member-functions-to-static): the section-struct interface
bool NormalizationSpec::IsValid(std::string* /*error*/) const { return true; }

bool OptimizerSpec::IsValid(std::string* error) const {
  if (!(lr > 0.0)) return Fail(error, "optimizer.lr must be > 0");
  if (!(beta1 >= 0.0 && beta1 < 1.0) || !(beta2 >= 0.0 && beta2 < 1.0)) {
    return Fail(error, "optimizer.beta1 and optimizer.beta2 must be in [0, 1)");
  }
  if (!(epsilon > 0.0)) return Fail(error, "optimizer.epsilon must be > 0");
  if (!(l2 >= 0.0)) return Fail(error, "optimizer.l2 must be >= 0");
  if (!(mu > 0.0 && mu_dec > 0.0 && mu_dec < 1.0 && mu_inc > 1.0 && mu_max > mu)) {
    return Fail(error, "optimizer: need mu > 0, 0 < mu_dec < 1 < mu_inc, mu_max > mu");
  }
  return CheckRange(error, "optimizer.max_fail", max_fail, 1, kMaxCount);
}

bool TrainingSpec::IsValid(std::string* error) const {
  return CheckRange(error, "training.epochs", epochs, 1, kMaxCount) &&
         CheckRange(error, "training.batch", batch, 1, kMaxCount) &&
         CheckRange(error, "training.threads", threads, 1, kMaxThreads) &&
         CheckRange(error, "training.patience", patience, 0, kMaxCount) &&
         CheckRange(error, "training.checkpoint_every", checkpoint_every, 0, kMaxCount) &&
         (std::isfinite(input_noise) && input_noise >= 0.0
              ? true
              : Fail(error, "training.input_noise must be a finite number >= 0"));
}

namespace {

// data.sequence = "series" against the other sections (a message starts with its key).
bool SeriesIsValid(const TrainConfig& t, std::string* error) {
  if (t.data.sequence != SequenceMode::kSeries) return true;
  if (t.model.kind != ModelKind::kLstm) {
    return Fail(error, fmt::format("data.sequence = \"series\" trains model.kind = \"lstm\" only "
                                   "(sequence to sequence); a {} model is many-to-one: use "
                                   "data.sequence = \"window\"",
                                   ModelKindToString(t.model.kind)));
  }
  const char* why =
      "with data.sequence = \"series\" the LSTM reads each whole series from its first sample, "
      "so there is no window around a sample";
  if (t.data.past != 0) return Fail(error, fmt::format("data.past must be 0: {}", why));
  if (t.data.future != 0) return Fail(error, fmt::format("data.future must be 0: {}", why));
  if (t.data.offset != 0) return Fail(error, fmt::format("data.offset must be 0: {}", why));
  if (t.data.stride != 1) {
    return Fail(error,
                "data.stride must be 1 with data.sequence = \"series\" (every sample of a "
                "series is read)");
  }
  if (t.split.kind == SplitKind::kShuffle) {
    return Fail(error,
                "split.kind = \"shuffle\" splits single samples, not series: with "
                "data.sequence = \"series\" use split.kind = \"trajectory\" (whole "
                "series held out) or \"chronological\"");
  }
  return true;
}

}  // namespace

bool TrainConfig::IsValid(std::string* error) const {
  if (!(model.IsValid(error) && data.IsValid(error) && split.IsValid(error) &&
        normalization.IsValid(error) && optimizer.IsValid(error) && training.IsValid(error) &&
        SeriesIsValid(*this, error))) {
    return false;
  }
  if (training.input_noise > 0.0 && IsLinear(model.kind)) {
    return Fail(error, fmt::format("training.input_noise applies to networks trained by steps; a "
                                   "{} model is solved in closed form (use model.ridge)",
                                   ModelKindToString(model.kind)));
  }
  return true;
}

namespace {

// [physics] (docs/training.md): the rigid-body part of a sid/esid model.
physics::PhysicsOptions PhysicsFromConfig(io::Config& c, const TrainConfig& t) {
  physics::PhysicsOptions p;
  if (!c.Has("physics.urdf")) {
    throw Error(fmt::format("{}: [physics] needs the key 'physics.urdf'", c.source()));
  }
  p.urdf = c.GetPath("physics.urdf", {}).string();
  p.base = c.GetString("physics.base", p.base);
  p.tip = c.GetString("physics.tip", p.tip);
  if (c.Has("physics.parameters")) p.parameters = c.GetPath("physics.parameters", {}).string();
  p.q = c.GetString("physics.q", p.q);
  p.qd = c.GetString("physics.qd", p.qd);
  p.qdd = c.GetString("physics.qdd", p.qdd);
  p.tau = c.GetString("physics.tau", p.tau);
  p.filter_hz = c.GetDouble("physics.filter_hz", p.filter_hz);
  p.kinematics_delay = c.GetDouble("physics.kinematics_delay", p.kinematics_delay);
  p.column = c.GetString("physics.column", p.column);
  if (t.model.configuration == ModelConfiguration::kNid) {
    throw Error(fmt::format(
        "{}: [physics] needs model.configuration = \"sid\" or \"esid\" (an nid model has no "
        "rigid-body part)",
        c.OriginOf("model.configuration")));
  }
  if (c.Has("data.rbd")) {
    throw Error(fmt::format(
        "{}: data.rbd selects τ_RBD columns; with [physics] the model computes them (named by "
        "physics.column): remove one of the two",
        c.OriginOf("data.rbd")));
  }
  std::string error;
  p = physics::LoadPhysicsFiles(std::move(p));
  if (!p.IsValid(&error)) throw Error(fmt::format("{}: {}", c.source(), error));
  return p;
}

}  // namespace

namespace {

// The keys of one table, each read with the field's current value as its default:
// Read("lr", &o.lr) reads optimizer.lr into o.lr.
class Section {
 public:
  Section(io::Config& c, std::string_view table) : c_(c), table_(table) {}

  void Read(std::string_view key, double* v) { *v = c_.GetDouble(Key(key), *v); }
  void Read(std::string_view key, std::int64_t* v) { *v = c_.GetInt(Key(key), *v); }
  void Read(std::string_view key, std::uint64_t* v) {
    *v = static_cast<std::uint64_t>(c_.GetInt(Key(key), static_cast<std::int64_t>(*v)));
  }
  void Read(std::string_view key, bool* v) { *v = c_.GetBool(Key(key), *v); }
  void Read(std::string_view key, std::vector<std::string>* v) { *v = c_.GetStrings(Key(key), *v); }
  void Read(std::string_view key, std::vector<std::int64_t>* v) { *v = c_.GetInts(Key(key), *v); }
  void Read(std::string_view key, std::filesystem::path* v) { *v = c_.GetPath(Key(key), *v); }
  void Read(std::string_view key, std::vector<std::filesystem::path>* v) {
    *v = c_.GetPaths(Key(key), *v);
  }
  // A choice: one of `table`'s spellings (Spelling<E>[], NamedBy).
  template <typename E, typename Table>
  void Read(std::string_view key, E* v, const Table& table) {
    *v = GetEnum(c_, Key(key), *v, table);
  }

 private:
  std::string Key(std::string_view key) const { return fmt::format("{}.{}", table_, key); }

  io::Config& c_;
  std::string_view table_;
};

// The sections of FromConfig.
ModelSpec ModelFromConfig(io::Config& c) {
  ModelSpec m;
  Section section(c, "model");
  section.Read("kind", &m.kind, kModelKinds);
  section.Read("configuration", &m.configuration, kConfigurations);
  section.Read("units", &m.units);
  // The studies' dense networks: the Baxter MLP 64-128-64, the hexapod's leaky ReLU 100.
  if (m.kind == ModelKind::kMlp) m.hidden = {64, 128, 64};
  if (m.kind == ModelKind::kRelu) {
    m.hidden = {100};
    m.activation = nn::Activation::kLeakyRelu;
  }
  section.Read("hidden", &m.hidden);
  section.Read("activation", &m.activation, kActivations);
  section.Read("leaky_slope", &m.leaky_slope);
  section.Read("dropout", &m.dropout);
  section.Read("stability_weight", &m.stability_weight);
  section.Read("stability_margin", &m.stability_margin);
  section.Read("stability", &m.stability, kStabilityResiduals);
  section.Read("ridge", &m.ridge);
  return m;
}

DataSpec DataFromConfig(io::Config& c) {
  DataSpec d;
  Section section(c, "data");
  section.Read("dir", &d.dir);
  section.Read("files", &d.files);
  section.Read("inputs", &d.inputs);
  section.Read("outputs", &d.outputs);
  section.Read("rbd", &d.rbd);
  section.Read("past", &d.past);
  section.Read("future", &d.future);
  section.Read("stride", &d.stride);
  section.Read("offset", &d.offset);
  section.Read("sequence", &d.sequence, kSequenceModes);
  section.Read("on_bad_row", &d.on_bad_row, kOnBadRows);
  section.Read("test_files", &d.test_files);
  section.Read("dt", &d.dt);
  section.Read("segment_seconds", &d.segment_seconds);
  section.Read("segment_samples", &d.segment_samples);
  section.Read("segment_seed", &d.segment_seed);
  section.Read("fraction", &d.fraction);
  return d;
}

SplitSpec SplitFromConfig(io::Config& c) {
  SplitSpec s;
  Section section(c, "split");
  section.Read("kind", &s.kind, kSplitKinds);
  section.Read("train_fraction", &s.train_fraction);
  section.Read("gap", &s.gap);
  section.Read("seed", &s.seed);
  section.Read("validation_files", &s.validation_files);
  section.Read("validation_trajectories", &s.validation_trajectories);
  return s;
}

NormalizationSpec NormalizationFromConfig(io::Config& c) {
  NormalizationSpec n;
  Section section(c, "normalization");
  section.Read("inputs", &n.inputs, kNormalizations);
  section.Read("outputs", &n.outputs, kNormalizations);
  return n;
}

OptimizerSpec OptimizerFromConfig(io::Config& c) {
  OptimizerSpec o;
  Section section(c, "optimizer");
  section.Read("kind", &o.kind, kOptimizerKinds);
  section.Read("lr", &o.lr);
  section.Read("beta1", &o.beta1);
  section.Read("beta2", &o.beta2);
  section.Read("epsilon", &o.epsilon);
  section.Read("l2", &o.l2);
  section.Read("l2_mode", &o.l2_mode, kWeightDecayTypes);
  section.Read("mu", &o.mu);
  section.Read("mu_dec", &o.mu_dec);
  section.Read("mu_inc", &o.mu_inc);
  section.Read("mu_max", &o.mu_max);
  section.Read("min_grad", &o.min_grad);
  section.Read("max_fail", &o.max_fail);
  return o;
}

TrainingSpec TrainingFromConfig(io::Config& c) {
  TrainingSpec r;
  Section section(c, "training");
  section.Read("epochs", &r.epochs);
  section.Read("batch", &r.batch);
  section.Read("seed", &r.seed);
  section.Read("threads", &r.threads);
  section.Read("patience", &r.patience);
  section.Read("checkpoint_every", &r.checkpoint_every);
  section.Read("restore_best", &r.restore_best);
  section.Read("input_noise", &r.input_noise);
  return r;
}

}  // namespace

TrainConfig TrainConfig::FromConfig(io::Config& c) {
  TrainConfig t;
  t.model = ModelFromConfig(c);
  t.data = DataFromConfig(c);
  t.split = SplitFromConfig(c);
  t.normalization = NormalizationFromConfig(c);
  t.optimizer = OptimizerFromConfig(c);
  t.training = TrainingFromConfig(c);
  if (c.Has("physics")) t.physics = PhysicsFromConfig(c, t);

  c.CheckAllUsed();
  std::string error;
  if (!t.IsValid(&error)) {
    // Messages start with the key they are about: name where its value came from.
    throw Error(
        fmt::format("{}: {}", c.OriginOf(error.substr(0, error.find_first_of(" :"))), error));
  }
  t.toml = c.ToToml();
  return t;
}

}  // namespace dynid::train
