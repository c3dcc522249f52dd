#include "dynid/sweep/spec.h"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/train/prepared_data.h"
#include "dynid/train/train_config.h"

namespace dynid::sweep {
namespace {

namespace fs = std::filesystem;

// ---- TOML text of values -------------------------------------------------------------------

std::string QuoteToml(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out += fmt::format("\\u{:04X}", static_cast<unsigned>(c));
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string DoubleToml(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

// A node as TOML value text (`quote_strings` = false gives the compact label form: strings
// bare, as a user reads them in a table).
std::string ValueText(const toml::node& n, bool quote_strings, const std::string& where) {
  if (const auto* s = n.as_string()) return quote_strings ? QuoteToml(s->get()) : s->get();
  if (const auto* i = n.as_integer()) return fmt::format("{}", i->get());
  if (const auto* d = n.as_floating_point()) return DoubleToml(d->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (size_t i = 0; i < a->size(); ++i) {
      if (i > 0) out += ", ";
      out += ValueText(*a->get(i), quote_strings, where);
    }
    return out + "]";
  }
  if (const auto* t = n.as_table()) {
    std::string out = "{";
    bool first = true;
    for (const auto& [k, v] : *t) {
      out += first ? " " : ", ";
      out += QuoteToml(std::string(k.str()));
      out += " = ";
      out += ValueText(v, quote_strings, where);
      first = false;
    }
    return out + (first ? "}" : " }");
  }
  throw Error(fmt::format("{}: dates and times are not configuration values", where));
}

// ---- where things are ----------------------------------------------------------------------

struct Origins {
  std::string file;                               // the spec as the user named it
  std::map<std::string, std::string> overridden;  // "section/key" → "--set '...'"

  std::string At(const toml::source_region& r) const {
    if (r.begin.line == 0) return file;
    return fmt::format("{}:{}:{}", file, r.begin.line, r.begin.column);
  }
  std::string Of(const std::string& id, const toml::source_region& r) const {
    const auto it = overridden.find(id);
    return it != overridden.end() ? it->second : At(r);
  }
};

// ---- --set on the spec ---------------------------------------------------------------------

void InsertValue(toml::table& t, const std::string& key, const std::string& text) {
  try {
    toml::table parsed = toml::parse("v = " + text);
    t.insert_or_assign(key, std::move(*parsed.get("v")));
  } catch (const toml::parse_error&) {
    t.insert_or_assign(key, text);  // plain text, as `dynid train --set` takes it
  }
}

void ApplySpecOverride(toml::table& root, const std::string& assignment, Origins* origins) {
  const size_t eq = assignment.find('=');
  const std::string origin = fmt::format("--set '{}'", assignment);
  if (eq == std::string::npos || eq == 0) throw Error(origin + ": expected key=value");
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  // Inside [set], [axes] and [tie] the rest of the key is one configuration key.
  for (const char* section : {"set", "axes", "tie"}) {
    const std::string prefix = std::string(section) + ".";
    if (key.rfind(prefix, 0) == 0 && key.size() > prefix.size()) {
      toml::node* s = root.get(section);
      if (s == nullptr) {
        root.insert(section, toml::table{});
        s = root.get(section);
      }
      if (!s->is_table()) throw Error(fmt::format("{}: '{}' is not a table", origin, section));
      const std::string inner = key.substr(prefix.size());
      InsertValue(*s->as_table(), inner, value);
      origins->overridden[std::string(section) + "/" + inner] = origin;
      return;
    }
  }
  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    const size_t dot = key.find('.', start);
    parts.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  toml::table* t = &root;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* child = t->get(parts[i]);
    if (child == nullptr) {
      t->insert(parts[i], toml::table{});
      child = t->get(parts[i]);
    }
    if (!child->is_table()) throw Error(fmt::format("{}: '{}' is not a table", origin, parts[i]));
    t = child->as_table();
  }
  InsertValue(*t, parts.back(), value);
  const size_t dot = key.find('.');
  origins->overridden[dot == std::string::npos ? "/" + key
                                               : key.substr(0, dot) + "/" + key.substr(dot + 1)] =
      origin;
}

// ---- reading -------------------------------------------------------------------------------

// The entries of a table in the order they were written (toml++ keeps tables sorted by key;
// entries added by --set, which have no position, come last).
struct TableEntry {
  std::string key;
  toml::source_region where;  // of the key: messages point at the line's start
  const toml::node* node;
};

std::vector<TableEntry> InWrittenOrder(const toml::table& t) {
  std::vector<TableEntry> items;
  for (const auto& [k, v] : t) items.push_back({std::string(k.str()), k.source(), &v});
  auto pos = [](const TableEntry& e) {
    const auto& b = e.where.begin;
    return std::pair<std::uint32_t, std::uint32_t>(b.line == 0 ? UINT32_MAX : b.line, b.column);
  };
  std::stable_sort(items.begin(), items.end(),
                   [&](const TableEntry& a, const TableEntry& b) { return pos(a) < pos(b); });
  return items;
}

// [set] may nest tables ([set.training] epochs = 2) or quote dotted keys ("training.epochs");
// both flatten to "training.epochs".
void FlattenSet(const toml::table& t, const std::string& prefix, const Origins& o,
                std::vector<Setting>* out) {
  for (const auto& [k, at, v] : InWrittenOrder(t)) {
    std::string key = prefix;
    if (!key.empty()) key += ".";
    key += k;
    if (const toml::table* inner = v->as_table()) {
      FlattenSet(*inner, key, o, out);
      continue;
    }
    const std::string where = o.Of("set/" + key, at);
    out->push_back({key, ValueText(*v, true, where), where});
  }
}

std::string Where(const Origins& o, const std::string& id, const toml::node& n) {
  return o.Of(id, n.source());
}

const toml::table* SectionTable(const toml::table& root, const char* name, const Origins& o) {
  const toml::node* n = root.get(name);
  if (n == nullptr) return nullptr;
  if (!n->is_table()) {
    throw Error(fmt::format("{}: '{}' must be a table ([{}])",
                            Where(o, std::string("/") + name, *n), name, name));
  }
  return n->as_table();
}

void CheckKeys(const toml::table& t, const std::string& section,
               const std::vector<std::string>& known, const Origins& o) {
  for (const auto& [k, v] : t) {
    if (std::find(known.begin(), known.end(), std::string(k.str())) != known.end()) continue;
    std::string list;
    for (const std::string& s : known) list += (list.empty() ? "" : ", ") + s;
    const std::string name =
        section.empty() ? std::string(k.str()) : section + "." + std::string(k.str());
    throw Error(fmt::format("{}: unknown key '{}' (known{}: {})", o.At(k.source()), name,
                            section.empty() ? "" : " in [" + section + "]", list));
  }
}

std::string GetString(const toml::table& t, const char* key, const std::string& id,
                      const Origins& o, const std::string& fallback) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return fallback;
  if (!n->is_string()) {
    throw Error(
        fmt::format("{}: '{}' must be a string", Where(o, id, *n), id.substr(id.find('/') + 1)));
  }
  return n->as_string()->get();
}

std::int64_t GetInt(const toml::table& t, const char* key, const std::string& id, const Origins& o,
                    std::int64_t fallback, std::int64_t min, std::int64_t max) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return fallback;
  const std::string name = id.substr(id.find('/') + 1);
  if (!n->is_integer())
    throw Error(fmt::format("{}: '{}' must be an integer", Where(o, id, *n), name));
  const std::int64_t v = n->as_integer()->get();
  if (v < min || v > max) {
    throw Error(
        fmt::format("{}: '{}' = {} is outside [{}, {}]", Where(o, id, *n), name, v, min, max));
  }
  return v;
}

std::vector<std::string> GetStrings(const toml::table& t, const char* key, const std::string& id,
                                    const Origins& o) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return {};
  const std::string name = id.substr(id.find('/') + 1);
  if (n->is_string()) return {n->as_string()->get()};
  std::vector<std::string> out;
  if (const toml::array* a = n->as_array()) {
    for (const toml::node& e : *a) {
      if (!e.is_string()) break;
      out.push_back(e.as_string()->get());
    }
    if (out.size() == a->size()) return out;
  }
  throw Error(
      fmt::format("{}: '{}' must be a string or an array of strings", Where(o, id, *n), name));
}

void ReadAxes(const toml::table& axes, const Origins& o, SweepSpec* spec) {
  for (const auto& [key, at, node] : InWrittenOrder(axes)) {
    const std::string where = o.Of("axes/" + key, at);
    if (key.find('.') == std::string::npos || key.front() == '.' || key.back() == '.') {
      throw Error(fmt::format(
          "{}: axis '{}' is not a configuration key (section.key); write the key quoted, e.g. "
          "\"data.past\" = [1, 2]",
          where, key));
    }
    Axis axis{key, where, {}};
    if (const toml::array* a = node->as_array()) {
      for (const toml::node& v : *a) {
        axis.values.push_back({ValueText(v, false, where), ValueText(v, true, where)});
      }
    } else if (const toml::table* labelled = node->as_table()) {
      for (const auto& [label, label_at, v] : InWrittenOrder(*labelled)) {
        axis.values.push_back({label, ValueText(*v, true, where)});
      }
    } else {
      throw Error(fmt::format(
          "{}: axis '{}' must be an array of values or a table of labelled values, found {}", where,
          key, ValueText(*node, true, where)));
    }
    if (axis.values.empty()) throw Error(fmt::format("{}: axis '{}' has no values", where, key));
    std::set<std::string> labels;
    for (const AxisValue& v : axis.values) {
      if (!labels.insert(v.label).second) {
        throw Error(fmt::format("{}: axis '{}' lists '{}' twice", where, key, v.label));
      }
    }
    spec->axes.push_back(std::move(axis));
  }
}

void CheckKeyClashes(const SweepSpec& spec) {
  // Two entries on one configuration key (or one inside the other) would leave one of them
  // without effect.
  struct Entry {
    std::string key, where, what;
  };
  std::vector<Entry> entries;
  for (const Setting& s : spec.set) entries.push_back({s.key, s.where, "[set]"});
  for (const Axis& a : spec.axes) entries.push_back({a.key, a.where, "axis"});
  for (const Tie& t : spec.ties) entries.push_back({t.key, t.where, "tie"});
  for (size_t i = 0; i < entries.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      const std::string& a = entries[i].key;
      const std::string& b = entries[j].key;
      const bool same = a == b;
      const bool nested = (a.rfind(b + ".", 0) == 0) || (b.rfind(a + ".", 0) == 0);
      if (same || nested) {
        throw Error(fmt::format("{}: {} '{}' {} the {} '{}' at {}", entries[i].where,
                                entries[i].what, a, same ? "sets the same key as" : "overlaps",
                                entries[j].what, b, entries[j].where));
      }
    }
  }
  if (spec.folds == FoldScheme::kLeaveOneTrajectoryOut) {
    for (const Entry& e : entries) {
      if (e.key == "split.kind" ||
          (spec.fold_validation_next && e.key == "split.validation_files")) {
        throw Error(fmt::format("{}: {} '{}': [folds] kind = \"loto\" sets it for every fold",
                                e.where, e.what, e.key));
      }
    }
  }
}

// The spec's TOML with the command line's overrides applied (recorded in *o).
toml::table ParseSpecFile(const fs::path& path, const std::vector<std::string>& overrides,
                          Origins* o) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(fmt::format("{}: no such file", path.string()));
  o->file = path.string();
  toml::table root;
  try {
    root = toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: {}", path.string(), e.source().begin.line,
                            e.source().begin.column, e.description()));
  }
  for (const std::string& a : overrides) ApplySpecOverride(root, a, o);
  return root;
}

// base (the training configuration, relative to the spec), title, mode, repeats and
// chain_epochs.
void ReadTopLevel(const toml::table& root, const Origins& o, SweepSpec* spec) {
  std::error_code ec;
  const fs::path dir = spec->path.parent_path();
  const toml::node* base = root.get("base");
  if (base == nullptr)
    throw Error(fmt::format("{}: missing key 'base' (the training configuration)", o.file));
  const std::string base_text = GetString(root, "base", "/base", o, "");
  spec->base = (dir / base_text).lexically_normal();
  if (fs::path(base_text).is_absolute()) spec->base = base_text;
  if (!fs::is_regular_file(spec->base, ec)) {
    throw Error(fmt::format("{}: base '{}': no such file", Where(o, "/base", *base), base_text));
  }
  spec->title = GetString(root, "title", "/title", o, spec->path.stem().string());
  const std::string mode = GetString(root, "mode", "/mode", o, "grid");
  if (!StringToSweepMode(mode, &spec->mode)) {
    throw Error(fmt::format("{}: mode is '{}', expected grid or zip",
                            Where(o, "/mode", *root.get("mode")), mode));
  }
  spec->repeats = static_cast<int>(GetInt(root, "repeats", "/repeats", o, 1, 1, 1000));
  if (const toml::node* chain = root.get("chain_epochs")) {
    if (!chain->is_boolean()) {
      throw Error(
          fmt::format("{}: chain_epochs must be true or false", Where(o, "/chain_epochs", *chain)));
    }
    spec->chain_epochs = *chain->value<bool>();
  }
}

// [tie]: keys that take the value of an axis.
void ReadTies(const toml::table& tie, const Origins& o, SweepSpec* spec) {
  for (const auto& [key, at, node] : InWrittenOrder(tie)) {
    const std::string where = o.Of("tie/" + key, at);
    if (!node->is_string()) {
      throw Error(fmt::format("{}: tie '{}' must name an axis (a string)", where, key));
    }
    const std::string axis = node->as_string()->get();
    const bool known = std::any_of(spec->axes.begin(), spec->axes.end(),
                                   [&](const Axis& a) { return a.key == axis; });
    if (!known) {
      std::string list;
      for (const Axis& a : spec->axes) list += (list.empty() ? "" : ", ") + a.key;
      throw Error(fmt::format("{}: tie '{}' = '{}' is not an axis (axes: {})", where, key, axis,
                              list.empty() ? "none" : list));
    }
    spec->ties.push_back({key, axis, where});
  }
}

// [folds]: kind, validation and count.
void ReadFolds(const toml::table& folds, const Origins& o, SweepSpec* spec) {
  CheckKeys(folds, "folds", {"kind", "validation", "count"}, o);
  const std::string kind = GetString(folds, "kind", "folds/kind", o, "none");
  if (!StringToFoldScheme(kind, &spec->folds)) {
    throw Error(fmt::format("{}: folds.kind is '{}', expected loto or none",
                            Where(o, "folds/kind", *folds.get("kind")), kind));
  }
  const std::string validation = GetString(folds, "validation", "folds/validation", o, "next");
  if (validation != "next" && validation != "config") {
    throw Error(fmt::format(
        "{}: folds.validation is '{}', expected next (the next file in name order) or config "
        "(the base configuration's split)",
        Where(o, "folds/validation", *folds.get("validation")), validation));
  }
  spec->fold_validation_next = validation == "next";
  spec->fold_count = static_cast<int>(GetInt(folds, "count", "folds/count", o, 0, 0, 100000));
}

// [evaluate]: the extra evaluation sets, named by their file or folder, and on_bad_row.
void ReadEvaluate(const toml::table& ev, const Origins& o, SweepSpec* spec) {
  std::error_code ec;
  const fs::path dir = spec->path.parent_path();
  CheckKeys(ev, "evaluate", {"data", "on_bad_row"}, o);
  std::set<std::string> names;
  for (const std::string& p : GetStrings(ev, "data", "evaluate/data", o)) {
    const std::string where = Where(o, "evaluate/data", *ev.get("data"));
    const bool from_command_line = o.overridden.contains("evaluate/data");
    fs::path full = fs::path(p).is_absolute() ? fs::path(p)
                    : from_command_line       ? fs::absolute(p).lexically_normal()
                                              : (dir / p).lexically_normal();
    if (!fs::exists(full, ec)) {
      throw Error(fmt::format("{}: evaluate.data '{}': no such file or folder", where, p));
    }
    std::string name = full.filename().string();
    if (name.empty()) name = full.parent_path().filename().string();
    if (name == "validation" || name == "test" || !names.insert(name).second) {
      throw Error(fmt::format(
          "{}: evaluate.data: two sets named '{}' (sets are named by their file or folder; "
          "'validation' and 'test' are reserved)",
          where, name));
    }
    spec->evaluate.push_back({name, fs::absolute(full)});
  }
  const std::string on_bad_row = GetString(ev, "on_bad_row", "evaluate/on_bad_row", o, "error");
  if (!data::TryStringToOnBadRow(on_bad_row, &spec->evaluate_on_bad_row)) {
    throw Error(fmt::format("{}: evaluate.on_bad_row is '{}', expected error or skip",
                            Where(o, "evaluate/on_bad_row", *ev.get("on_bad_row")), on_bad_row));
  }
}

// mode = "zip" pairs the axes' values: they must have as many each.
void CheckZipLengths(const SweepSpec& spec) {
  if (spec.mode != SweepMode::kZip) return;
  for (const Axis& a : spec.axes) {
    if (a.values.size() != spec.axes.front().values.size()) {
      throw Error(fmt::format(
          "{}: mode = \"zip\" pairs the axes' values, but '{}' has {} and '{}' has {}", a.where,
          a.key, a.values.size(), spec.axes.front().key, spec.axes.front().values.size()));
    }
  }
}
}  // namespace

const char* SweepModeToString(SweepMode mode) { return mode == SweepMode::kGrid ? "grid" : "zip"; }
bool StringToSweepMode(std::string_view s, SweepMode* mode) {
  return FromName(s, {SweepMode::kGrid, SweepMode::kZip}, SweepModeToString, mode);
}
const char* FoldSchemeToString(FoldScheme scheme) {
  return scheme == FoldScheme::kLeaveOneTrajectoryOut ? "loto" : "none";
}
bool StringToFoldScheme(std::string_view s, FoldScheme* scheme) {
  return FromName(s, {FoldScheme::kNone, FoldScheme::kLeaveOneTrajectoryOut}, FoldSchemeToString,
                  scheme);
}

SweepSpec SweepSpec::FromFile(const fs::path& path, const std::vector<std::string>& overrides) {
  Origins o;
  const toml::table root = ParseSpecFile(path, overrides, &o);
  SweepSpec spec;
  spec.path = fs::absolute(path).lexically_normal();
  CheckKeys(root, "",
            {"base", "title", "mode", "repeats", "set", "axes", "tie", "folds", "evaluate",
             "chain_epochs"},
            o);
  ReadTopLevel(root, o, &spec);
  if (const toml::table* set = SectionTable(root, "set", o)) FlattenSet(*set, "", o, &spec.set);
  if (const toml::table* axes = SectionTable(root, "axes", o)) ReadAxes(*axes, o, &spec);
  if (const toml::table* tie = SectionTable(root, "tie", o)) ReadTies(*tie, o, &spec);
  if (const toml::table* folds = SectionTable(root, "folds", o)) ReadFolds(*folds, o, &spec);
  if (const toml::table* ev = SectionTable(root, "evaluate", o)) ReadEvaluate(*ev, o, &spec);
  CheckZipLengths(spec);
  CheckKeyClashes(spec);
  std::stringstream ss;
  ss << root;
  spec.text = ss.str();
  return spec;
}

int SweepSpec::NumPoints() const {
  if (axes.empty()) return 1;
  if (mode == SweepMode::kZip) return static_cast<int>(axes.front().values.size());
  std::int64_t n = 1;
  for (const Axis& a : axes) {
    n *= static_cast<std::int64_t>(a.values.size());
    if (n > 1000000)
      throw Error(fmt::format("{}: more than 10^6 axis combinations", path.string()));
  }
  return static_cast<int>(n);
}

std::vector<std::string> SweepSpec::AxisColumns() const {
  std::vector<std::string> out;
  for (const Axis& a : axes) out.push_back(a.key);
  for (const Tie& t : ties) out.push_back(t.key);
  return out;
}

std::string RunSpec::id() const { return fmt::format("r{:04d}", index); }

namespace {

// The value index of every axis at `point`.
std::vector<size_t> PointValues(const SweepSpec& spec, int point) {
  std::vector<size_t> idx(spec.axes.size(), 0);
  if (spec.mode == SweepMode::kZip) {
    std::fill(idx.begin(), idx.end(), static_cast<size_t>(point));
    return idx;
  }
  auto rest = static_cast<size_t>(point);
  for (size_t a = spec.axes.size(); a-- > 0;) {  // the last axis varies fastest
    idx[a] = rest % spec.axes[a].values.size();
    rest /= spec.axes[a].values.size();
  }
  return idx;
}

std::uint64_t SeedOf(io::Config& c, const char* key) {
  const std::int64_t v = c.GetInt(key, 1);
  if (v < 0) throw Error(fmt::format("{}: key '{}' must be >= 0", c.OriginOf(key), key));
  return static_cast<std::uint64_t>(v);
}

std::string TomlList(const std::vector<std::string>& items) {
  std::string out = "[";
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += ", ";
    out += QuoteToml(items[i]);
  }
  return out + "]";
}

// The configuration overrides of one point (the spec's [set], then its axis values and ties)
// and its axis labels.
struct PointSettings {
  std::vector<io::ConfigOverride> overrides;
  std::vector<std::string> labels;
};

PointSettings PointSettingsOf(const SweepSpec& spec, const std::vector<size_t>& idx) {
  PointSettings point;
  // Relative paths in spec values are relative to the spec; in --set values, to the
  // working directory.
  auto dir = [&spec](const std::string& where) {
    return where.rfind("--set", 0) == 0 ? fs::path() : spec.path.parent_path();
  };
  for (const Setting& s : spec.set) {
    point.overrides.push_back({s.key + "=" + s.toml, s.where, dir(s.where)});
  }
  for (size_t a = 0; a < spec.axes.size(); ++a) {
    const Axis& axis = spec.axes[a];
    const AxisValue& v = axis.values[idx[a]];
    point.overrides.push_back({axis.key + "=" + v.toml,
                               fmt::format("{} (axis '{}' = {})", axis.where, axis.key, v.label),
                               dir(axis.where)});
    point.labels.push_back(v.label);
  }
  for (const Tie& t : spec.ties) {
    size_t a = 0;
    while (spec.axes[a].key != t.axis) ++a;
    const AxisValue& v = spec.axes[a].values[idx[a]];
    point.overrides.push_back({t.key + "=" + v.toml,
                               fmt::format("{} (tie '{}' = {})", t.where, t.key, v.label),
                               dir(t.where)});
    point.labels.push_back(v.label);
  }
  return point;
}

// The names of a point's data files under [folds] kind = "loto" (none otherwise), cached in
// *files_of by data.dir and data.files.
std::vector<std::string> FoldFilesOf(const SweepSpec& spec,
                                     const std::vector<io::ConfigOverride>& overrides, int point,
                                     std::map<std::string, std::vector<std::string>>* files_of) {
  if (spec.folds != FoldScheme::kLeaveOneTrajectoryOut) return {};
  io::Config c = io::Config::FromFile(spec.base, overrides);
  const train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  const std::string cache_key = tc.data.dir.string() + "\n" + TomlList(tc.data.files);
  auto it = files_of->find(cache_key);
  if (it == files_of->end()) {
    std::vector<std::string> names;
    for (const std::string& f : train::ResolveDataFiles(tc.data)) {
      names.push_back(fs::path(f).filename().string());
    }
    it = files_of->emplace(cache_key, std::move(names)).first;
  }
  std::vector<std::string> fold_files = it->second;
  if (fold_files.size() < (spec.fold_validation_next ? 3u : 2u)) {
    throw Error(fmt::format(
        "{}: [folds] kind = \"loto\" needs at least {} data files; point {} has {}",
        spec.path.string(), spec.fold_validation_next ? 3 : 2, point, fold_files.size()));
  }
  return fold_files;
}

size_t NumFolds(const SweepSpec& spec, const std::vector<std::string>& fold_files) {
  if (fold_files.empty()) return 1;
  return spec.fold_count > 0
             ? std::min<size_t>(static_cast<size_t>(spec.fold_count), fold_files.size())
             : fold_files.size();
}

// The overrides that make fold f: train on every file but the held-out one (and, with
// validation = "next", validate on the file after it).
void AddFoldOverrides(const SweepSpec& spec, const std::vector<std::string>& fold_files, size_t f,
                      RunSpec* run) {
  run->fold = fold_files[f];
  std::vector<std::string> train_files;
  for (const std::string& name : fold_files) {
    if (name != run->fold) train_files.push_back(name);
  }
  const std::string fold_origin = fmt::format("{} (fold {}: {})", spec.path.string(), f, run->fold);
  run->overrides.push_back({fmt::format("data.files={}", TomlList(train_files)), fold_origin, {}});
  if (spec.fold_validation_next) {
    run->overrides.push_back({"split.kind=\"trajectory\"", fold_origin, {}});
    run->overrides.push_back({fmt::format("split.validation_files={}",
                                          TomlList({fold_files[(f + 1) % fold_files.size()]})),
                              fold_origin,
                              {}});
  }
}

// Repeat r of a point (seeds + r) on fold f, with its resolved configuration and evaluation sets.
RunSpec MakeRun(const SweepSpec& spec, int index, int point, const PointSettings& settings,
                std::uint64_t train_seed, std::uint64_t split_seed, int r,
                const std::vector<std::string>& fold_files, size_t f) {
  RunSpec run;
  run.index = index;
  run.point = point;
  run.repeat = r;
  run.labels = settings.labels;
  run.train_seed = train_seed + static_cast<std::uint64_t>(r);
  run.split_seed = split_seed + static_cast<std::uint64_t>(r);
  run.overrides = settings.overrides;
  const std::string repeat_origin = fmt::format("{} (repeat {})", spec.path.string(), r);
  run.overrides.push_back({fmt::format("training.seed={}", run.train_seed), repeat_origin, {}});
  run.overrides.push_back({fmt::format("split.seed={}", run.split_seed), repeat_origin, {}});
  if (!fold_files.empty()) AddFoldOverrides(spec, fold_files, f, &run);
  io::Config c = io::Config::FromFile(spec.base, run.overrides);
  const train::TrainConfig tc = train::TrainConfig::FromConfig(c);
  run.config_toml = c.ToResolvedToml();
  if (!run.fold.empty()) run.evaluate.push_back({"test", tc.data.dir / run.fold});
  run.evaluate.insert(run.evaluate.end(), spec.evaluate.begin(), spec.evaluate.end());
  return run;
}
}  // namespace

std::vector<RunSpec> ExpandRuns(const SweepSpec& spec) {
  std::vector<RunSpec> runs;
  const int points = spec.NumPoints();
  std::map<std::string, std::vector<std::string>> files_of;  // data.dir + files → names
  for (int p = 0; p < points; ++p) {
    const PointSettings settings = PointSettingsOf(spec, PointValues(spec, p));
    // Seeds of the point's configuration; repeats add 0, 1, 2, ...
    io::Config point_config = io::Config::FromFile(spec.base, settings.overrides);
    const std::uint64_t train_seed = SeedOf(point_config, "training.seed");
    const std::uint64_t split_seed = SeedOf(point_config, "split.seed");
    const std::vector<std::string> fold_files = FoldFilesOf(spec, settings.overrides, p, &files_of);
    const size_t n_folds = NumFolds(spec, fold_files);
    for (int r = 0; r < spec.repeats; ++r) {
      for (size_t f = 0; f < n_folds; ++f) {
        runs.push_back(MakeRun(spec, static_cast<int>(runs.size()), p, settings, train_seed,
                               split_seed, r, fold_files, f));
      }
    }
  }
  return runs;
}

std::string Fingerprint(const std::vector<RunSpec>& runs) {
  std::uint64_t h = 1469598103934665603ULL;
  auto add = [&h](const std::string& s) {
    for (const char c : s) {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ULL;
    }
    h ^= 0xff;
    h *= 1099511628211ULL;
  };
  for (const RunSpec& r : runs) {
    add(r.id());
    add(r.config_toml);
    for (const EvalSet& e : r.evaluate) add(e.name + "=" + e.path.string());
  }
  return fmt::format("{:016x}", h);
}

}  // namespace dynid::sweep
