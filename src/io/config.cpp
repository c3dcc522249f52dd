#include "dynid/io/config.h"

#include <fmt/format.h>

#include <toml++/toml.h>
#include <cmath>
#include <fstream>
#include <sstream>

#include "dynid/core/error.h"

namespace dynid::io {
namespace {

std::vector<std::string> SplitKey(std::string_view key) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    size_t dot = key.find('.', start);
    parts.emplace_back(
        key.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return parts;
}

std::string TypeName(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "a date or time";
  }
}

// Parses the value of an override: a TOML value if it is one, else the raw text as a string.
toml::table ParseOverrideValue(const std::string& value) {
  try {
    toml::table t = toml::parse("v = " + value);
    return t;
  } catch (const toml::parse_error&) {
    toml::table t;
    t.insert("v", value);
    return t;
  }
}

// Returns the dotted key the override sets.
std::string ApplyOverride(toml::table& root, const ConfigOverride& o) {
  const std::string& assignment = o.assignment;
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw Error(fmt::format("{}: expected key=value", o.origin));
  }
  std::string key = assignment.substr(0, eq);  // not const: returned by move
  const std::vector<std::string> parts = SplitKey(key);
  toml::table* t = &root;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (parts[i].empty()) throw Error(fmt::format("{}: empty key part in '{}'", o.origin, key));
    if (i + 1 == parts.size()) break;
    toml::node* child = t->get(parts[i]);
    if (child == nullptr) {
      t->insert(parts[i], toml::table{});
      child = t->get(parts[i]);
    }
    if (!child->is_table()) {
      throw Error(fmt::format("{}: '{}' is not a table", o.origin, parts[i]));
    }
    t = child->as_table();
  }
  toml::table value = ParseOverrideValue(assignment.substr(eq + 1));
  t->insert_or_assign(parts.back(), std::move(*value.get("v")));
  return key;
}

void CollectKeys(const toml::table& t, const std::string& prefix, std::vector<std::string>* out) {
  for (const auto& [k, v] : t) {
    std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (v.is_table()) {
      CollectKeys(*v.as_table(), key, out);
    } else {
      out->push_back(key);
    }
  }
}

}  // namespace

struct Config::Table {
  toml::table t;
};

std::vector<ConfigOverride> CommandLineOverrides(const std::vector<std::string>& assignments) {
  std::vector<ConfigOverride> out;
  out.reserve(assignments.size());
  for (const std::string& a : assignments) out.push_back({a, fmt::format("--set '{}'", a), {}});
  return out;
}

Config::Config(Config&&) noexcept = default;
Config& Config::operator=(Config&&) noexcept = default;
Config::~Config() = default;

Config Config::FromString(std::string_view text, const std::string& source,
                          const std::filesystem::path& directory,
                          const std::vector<std::string>& overrides) {
  return FromString(text, source, directory, CommandLineOverrides(overrides));
}

Config Config::FromString(std::string_view text, const std::string& source,
                          const std::filesystem::path& directory,
                          const std::vector<ConfigOverride>& overrides) {
  Config c;
  c.source_ = source;
  c.directory_ = directory;
  try {
    c.table_ = std::make_unique<Table>(Table{toml::parse(text, source)});
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: {}", source, e.source().begin.line, e.source().begin.column,
                            e.description()));
  }
  for (const ConfigOverride& o : overrides) {
    c.overridden_.insert_or_assign(ApplyOverride(c.table_->t, o), o);
  }
  return c;
}

Config Config::FromFile(const std::filesystem::path& path,
                        const std::vector<std::string>& overrides) {
  return FromFile(path, CommandLineOverrides(overrides));
}

Config Config::FromFile(const std::filesystem::path& path,
                        const std::vector<ConfigOverride>& overrides) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error(fmt::format("{}: no such file", path.string()));
  }
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  if (!in && !in.eof()) throw Error(fmt::format("{}: cannot read", path.string()));
  std::filesystem::path dir = std::filesystem::absolute(path).parent_path();
  return FromString(ss.str(), path.string(), dir, overrides);
}

const void* Config::Find(std::string_view key) const {
  const toml::node* n = &table_->t;
  for (const std::string& part : SplitKey(key)) {
    const toml::table* t = n->as_table();
    if (t == nullptr) return nullptr;
    n = t->get(part);
    if (n == nullptr) return nullptr;
  }
  return n;
}

std::string Config::OriginOf(std::string_view key) const {
  const auto it = overridden_.find(key);
  if (it != overridden_.end()) return it->second.origin;
  // A message about a whole table ("optimizer: need mu > 0 ...") blames the override that set a
  // key of it, if any.
  for (const auto& [k, o] : overridden_) {
    if (k.size() > key.size() && k.compare(0, key.size(), key) == 0 && k[key.size()] == '.') {
      return o.origin;
    }
  }
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr || n->source().begin.line == 0) return source_;
  return fmt::format("{}:{}:{}", source_, n->source().begin.line, n->source().begin.column);
}

void Config::TypeError(std::string_view key, const char* expected) const {
  const auto* n = static_cast<const toml::node*>(Find(key));
  throw Error(fmt::format("{}: key '{}' must be {}, found {}", OriginOf(key), key, expected,
                          n != nullptr ? TypeName(*n) : "nothing"));
}

bool Config::Has(std::string_view key) const { return Find(key) != nullptr; }

std::string Config::GetString(std::string_view key, const std::string& fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  if (auto v = n->value<std::string>(); v && n->is_string()) return *v;
  TypeError(key, "a string");
}

std::string Config::RequireString(std::string_view key) {
  if (!Has(key)) throw Error(fmt::format("{}: missing key '{}'", source_, key));
  return GetString(key, "");
}

double Config::GetDouble(std::string_view key, double fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  if (n->is_floating_point()) return Finite(key, *n->value<double>());
  if (n->is_integer()) return static_cast<double>(*n->value<std::int64_t>());
  TypeError(key, "a number");
}

double Config::Finite(std::string_view key, double v) const {
  // TOML spells inf and nan; no dynid setting means either (a learning rate of inf trained
  // nothing and failed deep inside the optimiser).
  if (!std::isfinite(v)) {
    throw Error(
        fmt::format("{}: key '{}' must be a finite number, found {}", OriginOf(key), key, v));
  }
  return v;
}

std::int64_t Config::GetInt(std::string_view key, std::int64_t fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  if (n->is_integer()) return *n->value<std::int64_t>();
  TypeError(key, "an integer");
}

std::int64_t Config::GetInt(std::string_view key, std::int64_t fallback, std::int64_t lo,
                            std::int64_t hi) {
  const std::int64_t v = GetInt(key, fallback);
  if (Has(key)) CheckRange(key, v, lo, hi);
  return v;
}

void Config::CheckRange(std::string_view key, std::int64_t v, std::int64_t lo,
                        std::int64_t hi) const {
  if (v < lo || v > hi) {
    throw Error(
        fmt::format("{}: key '{}' must be in [{}, {}], found {}", OriginOf(key), key, lo, hi, v));
  }
}

bool Config::GetBool(std::string_view key, bool fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  if (n->is_boolean()) return *n->value<bool>();
  TypeError(key, "true or false");
}

std::vector<std::string> Config::GetStrings(std::string_view key,
                                            const std::vector<std::string>& fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  if (n->is_string()) return {*n->value<std::string>()};
  if (const toml::array* a = n->as_array()) {
    std::vector<std::string> out;
    for (const toml::node& e : *a) {
      if (!e.is_string()) TypeError(key, "a string or an array of strings");
      out.push_back(*e.value<std::string>());
    }
    return out;
  }
  TypeError(key, "a string or an array of strings");
}

std::vector<std::int64_t> Config::GetInts(std::string_view key,
                                          const std::vector<std::int64_t>& fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  if (n->is_integer()) return {*n->value<std::int64_t>()};
  if (const toml::array* a = n->as_array()) {
    std::vector<std::int64_t> out;
    for (const toml::node& e : *a) {
      if (!e.is_integer()) TypeError(key, "an integer or an array of integers");
      out.push_back(*e.value<std::int64_t>());
    }
    return out;
  }
  TypeError(key, "an integer or an array of integers");
}

std::vector<std::int64_t> Config::GetInts(std::string_view key,
                                          const std::vector<std::int64_t>& fallback,
                                          std::int64_t lo, std::int64_t hi) {
  std::vector<std::int64_t> v = GetInts(key, fallback);
  if (Has(key)) {
    for (std::int64_t x : v) CheckRange(key, x, lo, hi);
  }
  return v;
}

std::vector<double> Config::GetDoubles(std::string_view key, const std::vector<double>& fallback) {
  used_.emplace(key);
  const auto* n = static_cast<const toml::node*>(Find(key));
  if (n == nullptr) return fallback;
  const auto number = [&](const toml::node& e) {
    return e.is_integer() ? static_cast<double>(*e.value<std::int64_t>())
                          : Finite(key, *e.value<double>());
  };
  if (n->is_number()) return {number(*n)};
  if (const toml::array* a = n->as_array()) {
    std::vector<double> out;
    for (const toml::node& e : *a) {
      if (!e.is_number()) TypeError(key, "a number or an array of numbers");
      out.push_back(number(e));
    }
    return out;
  }
  TypeError(key, "a number or an array of numbers");
}

std::filesystem::path Config::PathBase(std::string_view key) const {
  // A path given on the command line is relative to where the command runs, one from another
  // file (a sweep spec) to that file, and one in this file to this file.
  const auto it = overridden_.find(key);
  if (it == overridden_.end()) return directory_;
  return it->second.directory.empty() ? std::filesystem::current_path() : it->second.directory;
}

std::filesystem::path Config::GetPath(std::string_view key, const std::filesystem::path& fallback) {
  if (!Has(key)) {
    used_.emplace(key);
    return fallback;
  }
  std::filesystem::path p = GetString(key, "");
  if (!p.is_absolute()) p = (PathBase(key) / p).lexically_normal();
  resolved_paths_.insert_or_assign(std::string(key), std::filesystem::absolute(p));
  return p;
}

std::vector<std::filesystem::path> Config::GetPaths(
    std::string_view key, const std::vector<std::filesystem::path>& fallback) {
  if (!Has(key)) {
    used_.emplace(key);
    return fallback;
  }
  std::vector<std::filesystem::path> out, absolute;
  for (const std::string& s : GetStrings(key, {})) {
    std::filesystem::path p = s;
    if (!p.is_absolute()) p = (PathBase(key) / p).lexically_normal();
    out.push_back(p);
    absolute.push_back(std::filesystem::absolute(p));
  }
  resolved_path_lists_.insert_or_assign(std::string(key), std::move(absolute));
  return out;
}

std::string Config::GetChoice(std::string_view key, const std::string& fallback,
                              const std::vector<std::string>& choices) {
  std::string v = GetString(key, fallback);
  for (const std::string& c : choices) {
    if (c == v) return v;
  }
  std::string list;
  for (const std::string& c : choices) list += (list.empty() ? "" : ", ") + c;
  throw Error(
      fmt::format("{}: key '{}' is '{}', expected one of: {}", OriginOf(key), key, v, list));
}

void Config::CheckAllUsed() const {
  std::vector<std::string> keys;
  CollectKeys(table_->t, "", &keys);
  for (const std::string& k : keys) {
    if (used_.contains(k)) continue;
    // Name the known keys of the same table, to point at the likely typo.
    const size_t dot = k.rfind('.');
    const std::string table = dot == std::string::npos ? "" : k.substr(0, dot);
    std::string known;
    for (const std::string& u : used_) {
      const size_t udot = u.rfind('.');
      if ((udot == std::string::npos ? "" : u.substr(0, udot)) == table) {
        known += (known.empty() ? "" : ", ") + u.substr(udot == std::string::npos ? 0 : udot + 1);
      }
    }
    throw Error(fmt::format(
        "{}: unknown key '{}'{}", OriginOf(k), k,
        known.empty() ? std::string() : fmt::format(" (known in [{}]: {})", table, known)));
  }
}

std::string TomlWithout(std::string_view text, const std::string& key, const std::string& source,
                        std::string* value) {
  toml::table table;
  try {
    table = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: {}", source, e.source().begin.line, e.source().begin.column,
                            e.description()));
  }
  const std::vector<std::string> parts = SplitKey(key);
  toml::table* t = &table;
  for (size_t i = 0; i + 1 < parts.size() && t != nullptr; ++i) {
    toml::node* child = t->get(parts[i]);
    t = child != nullptr ? child->as_table() : nullptr;
  }
  if (value != nullptr) value->clear();
  if (t != nullptr) {
    if (const toml::node* n = t->get(parts.back()); n != nullptr && value != nullptr) {
      std::stringstream v;
      n->visit([&v](const auto& node) { v << node; });
      *value = v.str();
    }
    t->erase(parts.back());
  }
  std::stringstream ss;
  ss << table;
  return ss.str();
}

std::string Config::ToToml() const {
  std::stringstream ss;
  ss << table_->t;
  return ss.str();
}

std::string Config::ToResolvedToml() const {
  toml::table copy = table_->t;
  // Replaces the value of dotted `key` in `copy` (if its tables exist) by `value`.
  const auto replace = [&copy](const std::string& key, auto value) {
    const std::vector<std::string> parts = SplitKey(key);
    toml::table* t = &copy;
    for (size_t i = 0; i + 1 < parts.size() && t != nullptr; ++i) {
      toml::node* child = t->get(parts[i]);
      t = child != nullptr ? child->as_table() : nullptr;
    }
    if (t != nullptr) t->insert_or_assign(parts.back(), std::move(value));
  };
  for (const auto& [key, path] : resolved_paths_) replace(key, path.string());
  for (const auto& [key, paths] : resolved_path_lists_) {
    toml::array a;
    for (const std::filesystem::path& p : paths) a.push_back(p.string());
    replace(key, std::move(a));
  }
  std::stringstream ss;
  ss << copy;
  return ss.str();
}

}  // namespace dynid::io
