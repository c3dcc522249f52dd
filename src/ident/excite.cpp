#include "dynid/ident/excite.h"

#include <fmt/format.h>

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <set>
#include <thread>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/data/reader.h"
#include "dynid/data/text_io.h"
#include "dynid/ident/identify.h"
#include "ident/chain_model_section_internal.h"

namespace dynid::ident {
namespace {

// Strict reading of the excite configuration: every key read is recorded and keys nobody read
// are errors, as io::Config does (which has no numeric-array getter).
class StrictToml {
 public:
  explicit StrictToml(const std::string& path) : source_(path) {
    try {
      table_ = toml::parse_file(path);
    } catch (const toml::parse_error& e) {
      const auto& begin = e.source().begin;
      throw Error(fmt::format("{}:{}:{}: {}", path, begin.line, begin.column, e.description()));
    }
  }
  const std::string& source() const { return source_; }
  std::filesystem::path directory() const {
    return std::filesystem::absolute(source_).parent_path();
  }
  bool Has(const std::string& key) const { return Node(key) != nullptr; }

  double Double(const std::string& key, double fallback) {
    const toml::node* n = Use(key);
    if (n == nullptr) return fallback;
    if (n->is_floating_point()) return *n->value<double>();
    if (n->is_integer()) return static_cast<double>(*n->value<std::int64_t>());
    TypeError(key, "a number");
  }
  std::int64_t Int(const std::string& key, std::int64_t fallback) {
    const toml::node* n = Use(key);
    if (n == nullptr) return fallback;
    if (n->is_integer()) return *n->value<std::int64_t>();
    TypeError(key, "an integer");
  }
  bool Bool(const std::string& key, bool fallback) {
    const toml::node* n = Use(key);
    if (n == nullptr) return fallback;
    if (n->is_boolean()) return *n->value<bool>();
    TypeError(key, "true or false");
  }
  std::string String(const std::string& key, const std::string& fallback) {
    const toml::node* n = Use(key);
    if (n == nullptr) return fallback;
    if (n->is_string()) return *n->value<std::string>();
    TypeError(key, "a string");
  }
  std::string Choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& choices) {
    std::string v = String(key, fallback);
    std::string list;
    for (const std::string& c : choices) {
      if (c == v) return v;
      list += (list.empty() ? "" : ", ") + c;
    }
    throw Error(fmt::format("{}: key '{}' is '{}', expected one of: {}", Where(key), key, v, list));
  }
  // A named enum value, one of `values` (default `fallback`), read through the enum's name
  // table `name`: the error lists those names and gives the key's line and column.
  template <typename Enum, std::size_t N>
  Enum Named(const std::string& key, Enum fallback, const Enum (&values)[N],
             const char* (*name)(Enum)) {
    Enum value = fallback;
    (void)FromName(Choice(key, name(fallback), NamesOf(values, name)), values, name, &value);
    return value;
  }
  // "file:line:column" of the key, or the file when the key is absent.
  std::string Where(const std::string& key) const {
    const toml::node* n = Node(key);
    if (n == nullptr) return source_;
    return fmt::format("{}:{}:{}", source_, n->source().begin.line, n->source().begin.column);
  }
  std::vector<std::string> Strings(const std::string& key) {
    const toml::node* n = Use(key);
    std::vector<std::string> out;
    if (n == nullptr) return out;
    const toml::array* a = n->as_array();
    if (a == nullptr) TypeError(key, "an array of strings");
    for (const toml::node& e : *a) {
      if (!e.is_string()) TypeError(key, "an array of strings");
      out.push_back(*e.value<std::string>());
    }
    return out;
  }
  // An array of numbers of any length (empty when the key is absent).
  std::vector<double> Numbers(const std::string& key) {
    const toml::node* n = Use(key);
    std::vector<double> out;
    if (n == nullptr) return out;
    const toml::array* a = n->as_array();
    if (a == nullptr) TypeError(key, "an array of numbers");
    for (const toml::node& e : *a) {
      if (!e.is_number()) TypeError(key, "an array of numbers");
      out.push_back(*e.value<double>());
    }
    return out;
  }
  // A number (the same for every joint) or an array of `size` numbers.
  Eigen::VectorXd Vector(const std::string& key, Eigen::Index size) {
    const toml::node* n = Use(key);
    if (n == nullptr) throw Error(fmt::format("{}: missing key '{}'", source_, key));
    if (n->is_number()) return Eigen::VectorXd::Constant(size, *n->value<double>());
    const toml::array* a = n->as_array();
    if (a == nullptr) TypeError(key, "a number or an array of numbers");
    if (static_cast<Eigen::Index>(a->size()) != size) {
      throw Error(
          fmt::format("{}: key '{}' has {} entries for {} joints", source_, key, a->size(), size));
    }
    Eigen::VectorXd v(size);
    for (Eigen::Index i = 0; i < size; ++i) {
      const toml::node& e = *a->get(static_cast<size_t>(i));
      if (!e.is_number()) TypeError(key, "a number or an array of numbers");
      v(i) = *e.value<double>();
    }
    return v;
  }
  void CheckAllUsed() const { Check(table_, ""); }

 private:
  const toml::node* Node(const std::string& key) const { return table_.at_path(key).node(); }
  const toml::node* Use(const std::string& key) {
    used_.insert(key);
    return Node(key);
  }
  [[noreturn]] void TypeError(const std::string& key, const char* expected) const {
    const toml::node* n = Node(key);
    throw Error(fmt::format("{}:{}:{}: key '{}' must be {}", source_, n->source().begin.line,
                            n->source().begin.column, key, expected));
  }
  void Check(const toml::table& table, const std::string& prefix) const {
    for (const auto& [k, v] : table) {
      const std::string key = prefix + std::string(k.str());
      if (const toml::table* sub = v.as_table()) {
        Check(*sub, key + ".");
      } else if (!used_.contains(key)) {
        throw Error(fmt::format("{}:{}:{}: unknown key '{}'", source_, v.source().begin.line,
                                v.source().begin.column, key));
      }
    }
  }

  std::string source_;
  toml::table table_;
  std::set<std::string> used_;
};

}  // namespace

namespace {

// [model] kind = "single_joint": independent joints with friction (and an offset).
void ReadSingleJointModel(StrictToml& toml, const std::string& path, ExciteConfig* config) {
  ExciteConfig& c = *config;
  // The design knows the Coulomb + viscous columns only.
  c.joint.friction = toml.Named("model.friction", FrictionKind::kCoulombViscous,
                                {FrictionKind::kCoulombViscous}, FrictionKindToString);
  c.joint.offset = toml.Bool("model.offset", false);
  c.joint_names = toml.Strings("joints.names");
  if (c.joint_names.empty()) {
    throw Error(fmt::format("{}: key 'joints.names' must list at least one joint", path));
  }
}

// The [model] keys of excite's reader, for the chain loader excite shares with identify.
class TomlModelKeys : public internal::ModelKeys {
 public:
  explicit TomlModelKeys(StrictToml* toml) : toml_(toml) {}
  const std::string& source() const override { return toml_->source(); }
  bool Has(const std::string& key) const override { return toml_->Has(key); }
  std::string String(const std::string& key) override { return toml_->String(key, ""); }
  bool Bool(const std::string& key, bool fallback) override { return toml_->Bool(key, fallback); }
  std::vector<std::string> Strings(const std::string& key) override { return toml_->Strings(key); }
  std::filesystem::path Path(const std::string& key) override {
    std::filesystem::path p = ExpandEnvironment(toml_->String(key, ""), source(), key);
    return p.is_relative() ? toml_->directory() / p : p;
  }

 private:
  StrictToml* toml_;
};

// [model] kind = "chain": the base parameters of a URDF chain; excite's offset column is off
// unless [model] offset = true (docs/identification.md).
void ReadChainModel(StrictToml& toml, const std::string& path, ExciteConfig* config) {
  ExciteConfig& c = *config;
  TomlModelKeys keys(&toml);
  c.chain = internal::LoadChainModelSection(&keys, /*default_offset=*/false).chain;
  c.joint_names = c.chain->model.JointNames();
  if (toml.Has("joints.names") && toml.Strings("joints.names") != c.joint_names) {
    throw Error(fmt::format("{}: key 'joints.names' differs from the URDF chain's joints", path));
  }
}

// [joints] limits (a chain's own from its URDF unless given) and the start position.
void ReadLimitsAndStart(StrictToml& toml, const std::string& path, ExciteConfig* config) {
  ExciteConfig& c = *config;
  ExcitationOptions& o = config->optimizer;
  const auto n = static_cast<Eigen::Index>(c.joint_names.size());
  if (c.chain != nullptr) {
    const rbd::Model& m = c.chain->model;
    Eigen::VectorXd velocity(n);
    for (Eigen::Index j = 0; j < n; ++j) velocity(j) = m.body(static_cast<int>(j)).limits.velocity;
    c.limits.q_min = toml.Has("joints.q_min") ? toml.Vector("joints.q_min", n) : m.LowerLimits();
    c.limits.q_max = toml.Has("joints.q_max") ? toml.Vector("joints.q_max", n) : m.UpperLimits();
    c.limits.qd_max = toml.Has("joints.qd_max") ? toml.Vector("joints.qd_max", n) : velocity;
  } else {
    c.limits.q_min = toml.Vector("joints.q_min", n);
    c.limits.q_max = toml.Vector("joints.q_max", n);
    c.limits.qd_max = toml.Vector("joints.qd_max", n);
  }
  c.limits.qdd_max = toml.Vector("joints.qdd_max", n);
  std::string error;
  if (!c.limits.IsValid(static_cast<int>(n), &error)) throw Error(path + ": " + error);
  o.free_offsets = toml.Bool("trajectory.free_offsets", o.free_offsets);
  if (o.free_offsets && toml.Has("trajectory.start")) {
    throw Error(fmt::format(
        "{}: key 'trajectory.start' cannot be given with trajectory.free_offsets = true", path));
  }
  c.q_start = toml.Has("trajectory.start")
                  ? toml.Vector("trajectory.start", n)
                  : Eigen::VectorXd(0.5 * (c.limits.q_min + c.limits.q_max));
}

// The optimizer's sampling, criterion, stages and budgets.
void ReadStages(StrictToml& toml, ExciteConfig* config) {
  ExcitationOptions& o = config->optimizer;
  o.criterion_samples =
      static_cast<int>(toml.Int("optimizer.criterion_samples", o.criterion_samples));
  o.constraint_samples =
      static_cast<int>(toml.Int("optimizer.constraint_samples", o.constraint_samples));
  o.criterion = toml.Named("optimizer.criterion", ExcitationCriterion::kConditionNumber,
                           kAllExcitationCriteria, ExcitationCriterionToString);
  o.global_algorithm =
      toml.Named("optimizer.global", o.global_algorithm, kAllGlobalStages, GlobalStageToString);
  o.local_algorithm =
      toml.Named("optimizer.local", o.local_algorithm, kAllLocalStages, LocalAlgorithmToString);
  o.global_evaluations =
      static_cast<int>(toml.Int("optimizer.global_evaluations", o.global_evaluations));
  o.local_evaluations =
      static_cast<int>(toml.Int("optimizer.local_evaluations", o.local_evaluations));
  o.multistart_points =
      static_cast<int>(toml.Int("optimizer.multistart_points", o.multistart_points));
  o.random_starts = static_cast<int>(toml.Int("optimizer.random_starts", o.random_starts));
  o.seed = static_cast<unsigned>(toml.Int("optimizer.seed", o.seed));
  o.formulation = toml.Named("optimizer.formulation", o.formulation, kAllExcitationFormulations,
                             ExcitationFormulationToString);
  o.log_criterion = toml.Bool("optimizer.log_criterion", o.log_criterion);
  o.local_starts = static_cast<int>(toml.Int("optimizer.local_starts", o.local_starts));
  o.initial_step = toml.Double("optimizer.initial_step", o.initial_step);
  o.continuation = toml.Numbers("optimizer.continuation");
}

// The Coulomb smoothing of the regressor Jacobian, which the linear chain design needs.
void ReadSmoothing(StrictToml& toml, const std::string& path, ExciteConfig* config) {
  ExciteConfig& c = *config;
  ExcitationOptions& o = config->optimizer;
  c.coulomb_smoothing = toml.Double("optimizer.coulomb_smoothing", c.coulomb_smoothing);
  c.polish_smoothing = toml.Double("optimizer.polish_smoothing", c.coulomb_smoothing);
  for (const auto& [key, value] :
       {std::pair<const char*, double>{"coulomb_smoothing", c.coulomb_smoothing},
        {"polish_smoothing", c.polish_smoothing}}) {
    if (!(value >= 0.0 && std::isfinite(value))) {
      throw Error(fmt::format("{}: key 'optimizer.{}' must be finite and non-negative, got {}",
                              path, key, value));
    }
    if (value > 0.0 && (c.chain == nullptr || o.formulation != ExcitationFormulation::kLinear)) {
      throw Error(fmt::format(
          "{}: key 'optimizer.{}' needs [model] kind = \"chain\" and "
          "optimizer.formulation = \"linear\" (it smooths the regressor Jacobian's Coulomb "
          "columns)",
          path, key));
    }
  }
}

// The polish of the best design.
void ReadPolish(StrictToml& toml, ExciteConfig* config) {
  ExcitationOptions& o = config->optimizer;
  o.polish_evaluations =
      static_cast<int>(toml.Int("optimizer.polish_evaluations", o.polish_evaluations));
  if (toml.Has("optimizer.polish")) {
    o.polish_algorithm = toml.Named("optimizer.polish", LocalAlgorithm::kCobyla,
                                    kAllLocalAlgorithms, LocalAlgorithmToString);
  }
  if (toml.Has("optimizer.polish_smoothing") && o.polish_algorithm.has_value() &&
      IsUnconstrainedAlgorithm(*o.polish_algorithm)) {
    throw Error(fmt::format(
        "{}: key 'optimizer.polish_smoothing' has no effect with optimizer.polish = \"{}\" (a "
        "direct search of the exact criterion, without the smoothed Jacobian)",
        toml.Where("optimizer.polish_smoothing"), LocalAlgorithmToString(*o.polish_algorithm)));
  }
}

// Basin hopping and the worker threads.
void ReadHopsAndThreads(StrictToml& toml, ExciteConfig* config) {
  ExcitationOptions& o = config->optimizer;
  o.hops = static_cast<int>(toml.Int("optimizer.hops", o.hops));
  o.hop_size = toml.Double("optimizer.hop_size", o.hop_size);
  o.hop_continuation = toml.Numbers("optimizer.hop_continuation");
  o.hop_round = static_cast<int>(toml.Int("optimizer.hop_round", o.hop_round));
  o.hop_joints = static_cast<int>(toml.Int("optimizer.hop_joints", o.hop_joints));
  // Default: every core (the result does not depend on it), at most 8.
  o.threads = static_cast<int>(
      toml.Int("optimizer.threads",
               std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 8)));
}

}  // namespace

ExciteConfig LoadExciteConfig(const std::string& path) {
  StrictToml toml(path);
  ExciteConfig c;
  c.source = path;
  ExcitationOptions& o = c.optimizer;
  o.harmonics = static_cast<int>(toml.Int("trajectory.harmonics", o.harmonics));
  o.period = toml.Double("trajectory.period", o.period);
  c.rate = toml.Double("trajectory.rate", c.rate);
  if (!(c.rate > 0.0)) {
    throw Error(fmt::format("{}: key 'trajectory.rate' must be positive, got {}", path, c.rate));
  }
  // Choice refuses other spellings (naming the file, line and the choices).
  c.kind = toml.Named("model.kind", ModelKind::kSingleJoint, kAllModelKinds, ModelKindToString);
  if (c.kind == ModelKind::kSingleJoint) {
    ReadSingleJointModel(toml, path, &c);
  } else {
    ReadChainModel(toml, path, &c);
  }
  ReadLimitsAndStart(toml, path, &c);
  ReadStages(toml, &c);
  ReadSmoothing(toml, path, &c);
  ReadPolish(toml, &c);
  ReadHopsAndThreads(toml, &c);
  toml.CheckAllUsed();
  std::string error;
  if (!o.IsValid(&error)) throw Error(path + ": " + error);
  return c;
}

RegressorFunction MakeExciteRegressor(const ExciteConfig& config) {
  if (config.chain != nullptr) return BaseRegressorFunction(*config.chain);
  const JointModuleOptions joint = config.joint;
  // Independent joints: joint j's columns [q̈_j, sgn q̇_j, q̇_j, (1)] in row j only.
  return [joint](const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& qd,
                 const Eigen::VectorXd& qdd, Eigen::MatrixXd* rows) {
    const Eigen::Index n = qd.size(), p = joint.offset ? 4 : 3;
    rows->setZero(n, n * p);
    for (Eigen::Index j = 0; j < n; ++j) {
      rows->block(j, j * p, 1, p) =
          JointModuleRegressor(joint, qd.segment(j, 1), qdd.segment(j, 1));
    }
  };
}

data::Trajectory TrajectoryTable(const FourierTrajectory& trajectory,
                                 const std::vector<std::string>& joint_names, double rate) {
  const TrajectorySamples s = trajectory.SampleAtRate(rate);
  data::Trajectory table;
  table.name = "excitation";
  table.dt = 1.0 / rate;
  table.AddColumn("t", s.t);
  const std::pair<const char*, const Eigen::MatrixXd*> signals[3] = {
      {"q_", &s.q}, {"qd_", &s.qd}, {"qdd_", &s.qdd}};
  for (const auto& [prefix, m] : signals) {
    for (size_t j = 0; j < joint_names.size(); ++j) {
      table.AddColumn(prefix + joint_names[j], m->col(static_cast<Eigen::Index>(j)));
    }
  }
  return table;
}

nlohmann::json ExciteJson(const ExciteConfig& config, const ExciteResult& result) {
  const ExcitationSummary& s = result.summary;
  const FourierTrajectory& f = s.trajectory;
  const double w = f.omega();
  const InformationSpectrum spectrum =
      ScaledInformationSpectrum(f, MakeExciteRegressor(config), config.optimizer.criterion_samples);
  nlohmann::json j;
  j["source"] = config.source;
  j["criterion"] = ExcitationCriterionToString(config.optimizer.criterion);
  j["start_criterion"] = s.start_criterion;
  j["final_criterion"] = s.final_criterion;
  // cond of the column-scaled regressor over criterion_samples states, whatever the criterion.
  j["condition_number"] = std::sqrt(spectrum.lambda.maxCoeff() / spectrum.lambda.minCoeff());
  j["max_violation"] = s.max_violation;
  j["evaluations"] = s.evaluations;
  j["seconds"] = s.seconds;
  j["period"] = f.period();
  j["omega"] = w;
  j["harmonics"] = f.harmonics();
  j["rate"] = config.rate;
  const data::Trajectory& t = result.samples;
  nlohmann::json joints = nlohmann::json::array();
  for (int i = 0; i < f.dof(); ++i) {
    const std::string& name = config.joint_names[static_cast<size_t>(i)];
    const Eigen::VectorXd q = t.Column("q_" + name), qd = t.Column("qd_" + name),
                          qdd = t.Column("qdd_" + name);
    nlohmann::json joint;
    joint["name"] = name;
    joint["limits"] = {{"q_min", config.limits.q_min(i)},
                       {"q_max", config.limits.q_max(i)},
                       {"qd_max", config.limits.qd_max(i)},
                       {"qdd_max", config.limits.qdd_max(i)}};
    joint["reached"] = {{"q_min", q.minCoeff()},
                        {"q_max", q.maxCoeff()},
                        {"qd_max", qd.cwiseAbs().maxCoeff()},
                        {"qdd_max", qdd.cwiseAbs().maxCoeff()}};
    std::vector<double> a(static_cast<size_t>(f.harmonics())), b(a.size()), sin_c(a.size()),
        cos_c(a.size());
    for (int l = 0; l < f.harmonics(); ++l) {
      const auto k = static_cast<size_t>(l);
      a[k] = f.a()(i, l);
      b[k] = f.b()(i, l);
      sin_c[k] = a[k] / (w * (l + 1));
      cos_c[k] = -b[k] / (w * (l + 1));
    }
    joint["q0"] = f.q0()(i);
    joint["a"] = a;
    joint["b"] = b;
    joint["position_series"] = {{"a", f.q0()(i)}, {"b", sin_c}, {"c", cos_c}};
    joints.push_back(std::move(joint));
  }
  j["joints"] = std::move(joints);
  return j;
}

std::vector<plot::Figure> ExcitationFigures(
    const std::vector<std::pair<std::string, std::string>>& labelled_csvs) {
  if (labelled_csvs.empty()) throw Error("excitation figure: no trajectory given");
  plot::Figure f;
  f.file = "excitation";
  f.title = "Excitation trajectories";
  f.columns = 1;
  const std::pair<const char*, const char*> signals[3] = {
      {"q_", "q [rad]"}, {"qd_", "q̇ [rad/s]"}, {"qdd_", "q̈ [rad/s²]"}};
  for (const auto& [prefix, ylabel] : signals) {
    plot::Panel p;
    p.title = ylabel;
    p.xlabel = "t [s]";
    p.ylabel = ylabel;
    f.panels.push_back(std::move(p));
  }
  for (const auto& [label, path] : labelled_csvs) {
    data::ReadOptions options;
    const data::Trajectory t = data::ReadTextFile(path, options, nullptr);
    if (t.FindColumn("t") < 0) {
      throw Error(
          fmt::format("{}: no column t (a `dynid excite` CSV has t, q_*, qd_*, qdd_*)", path));
    }
    const Eigen::VectorXd time = t.Column("t");
    const auto joints = std::count_if(t.columns.begin(), t.columns.end(),
                                      [](const std::string& c) { return c.rfind("q_", 0) == 0; });
    int drawn = 0;
    for (size_t k = 0; k < 3; ++k) {
      const std::string prefix = signals[k].first;
      for (const std::string& column : t.columns) {
        if (column.rfind(prefix, 0) != 0) continue;
        const std::string joint = column.substr(prefix.size());
        const Eigen::VectorXd y = t.Column(column);
        plot::Series series;
        series.label = joints == 1 ? label : fmt::format("{}: {}", label, joint);
        series.x.assign(time.data(), time.data() + time.size());
        series.y.assign(y.data(), y.data() + y.size());
        f.panels[k].series.push_back(std::move(series));
        ++drawn;
      }
    }
    if (drawn == 0) {
      throw Error(
          fmt::format("{}: no q_<joint> column (a `dynid excite` CSV has t, q_*, qd_*, "
                      "qdd_*)",
                      path));
    }
  }
  return {f};
}

std::string SpectrumReport(const InformationSpectrum& spectrum,
                           const std::vector<std::string>& names) {
  const Eigen::Index r = spectrum.lambda.size();
  auto direction = [&](Eigen::Index i, const char* what) {
    const Eigen::VectorXd v = spectrum.V.col(i);
    std::vector<Eigen::Index> order(static_cast<size_t>(r));
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    std::stable_sort(order.begin(), order.end(), [&v](Eigen::Index a, Eigen::Index b) {
      return std::abs(v(a)) > std::abs(v(b));
    });
    std::string text = fmt::format("  {} (eigenvalue {:.4g} of mean 1):", what, spectrum.lambda(i));
    for (size_t k = 0; k < std::min<size_t>(3, order.size()); ++k) {
      const Eigen::Index j = order[k];
      text += fmt::format(" {:+.2f} [{}]", v(j),
                          static_cast<size_t>(j) < names.size() ? names[static_cast<size_t>(j)]
                                                                : fmt::format("base_{}", j));
    }
    return text + "\n";
  };
  if (r == 0) return "";
  return "scaled information matrix of the result, largest entries of its extreme eigenvectors:\n" +
         direction(0, "least excited") + direction(r - 1, "most excited");
}

ExciteResult RunExcite(const ExciteConfig& config) {
  ExciteResult result;
  // Each call gives a callback with its own workspace (one per optimiser thread).
  const RegressorFactory regressor = [&config] { return MakeExciteRegressor(config); };
  // The optimiser's stages see the Coulomb columns smoothed (coulomb_smoothing); every
  // criterion reported, and every comparison of designs, uses the exact sgn q̇ regressor.
  const RegressorJacobianFactory jacobian = [&config] {
    return BaseRegressorJacobianFunction(*config.chain, config.coulomb_smoothing);
  };
  const RegressorJacobianFactory polish_jacobian = [&config] {
    return BaseRegressorJacobianFunction(*config.chain, config.polish_smoothing);
  };

  result.summary = OptimizeExcitation(config.optimizer, config.limits, config.q_start, regressor,
                                      config.chain != nullptr ? &jacobian : nullptr,
                                      config.chain != nullptr ? &polish_jacobian : nullptr);
  result.samples = TrajectoryTable(result.summary.trajectory, config.joint_names, config.rate);
  result.report = result.summary.Report(config.optimizer.criterion);
  if (config.chain != nullptr) {
    result.report = fmt::format("chain {} -> {}: {} base parameters of {} conditioned\n",
                                config.chain->model.base_link(), config.chain->model.tip_link(),
                                config.chain->num_base(), config.chain->layout.num_parameters()) +
                    result.report;
    if (config.optimizer.criterion == ExcitationCriterion::kConditionNumber) {
      result.report += SpectrumReport(
          ScaledInformationSpectrum(result.summary.trajectory, MakeExciteRegressor(config),
                                    config.optimizer.criterion_samples),
          config.chain->base.names);
    }
  }
  return result;
}

}  // namespace dynid::ident
