#include "dynid/reproduce/study.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <toml++/toml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/core/process.h"
#include "dynid/core/table_number.h"
#include "dynid/io/atomic_file.h"
#include "dynid/sweep/report.h"
#include "dynid/sweep/results.h"
#include "dynid/sweep/runner.h"
#include "dynid/sweep/slurm.h"
#include "dynid/sweep/spec.h"

namespace dynid::reproduce {

const std::vector<std::string>& StudyNames() {
  static const std::vector<std::string> names = {"baxter-brnn", "lstm-hydraulic", "hexapod-leg",
                                                 "joint-module"};
  return names;
}

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// ---- the manifest --------------------------------------------------------------------------

struct Reader {
  std::string file;

  std::string At(const toml::node& n) const {
    const toml::source_region& r = n.source();
    if (r.begin.line == 0) return file;
    return fmt::format("{}:{}:{}", file, r.begin.line, r.begin.column);
  }

  void Keys(const toml::table& t, const std::set<std::string>& allowed,
            const std::string& what) const {
    for (const auto& [k, v] : t) {
      if (!allowed.contains(std::string(k.str()))) {
        std::string list;
        for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
        throw Error(
            fmt::format("{}: unknown key '{}' in {} (known: {})", At(v), k.str(), what, list));
      }
    }
  }

  std::string String(const toml::table& t, const std::string& key, bool required,
                     const std::string& what) const {
    const toml::node* n = t.get(key);
    if (n == nullptr) {
      if (required) throw Error(fmt::format("{}: {} needs '{}'", At(t), what, key));
      return "";
    }
    if (!n->is_string()) throw Error(fmt::format("{}: '{}' must be a string", At(*n), key));
    return n->as_string()->get();
  }

  std::vector<std::string> Strings(const toml::table& t, const std::string& key) const {
    std::vector<std::string> out;
    const toml::node* n = t.get(key);
    if (n == nullptr) return out;
    const toml::array* a = n->as_array();
    if (a == nullptr) {
      throw Error(fmt::format("{}: '{}' must be an array of strings", At(*n), key));
    }
    for (const toml::node& e : *a) {
      if (!e.is_string()) {
        throw Error(fmt::format("{}: '{}' must be an array of strings", At(e), key));
      }
      out.push_back(e.as_string()->get());
    }
    return out;
  }

  std::vector<const toml::table*> Tables(const toml::table& t, const std::string& key) const {
    std::vector<const toml::table*> out;
    const toml::node* n = t.get(key);
    if (n == nullptr) return out;
    const toml::array* a = n->as_array();
    if (a == nullptr || !a->is_array_of_tables()) {
      throw Error(fmt::format("{}: '{}' must be an array of tables ([[{}]])", At(*n), key, key));
    }
    for (const toml::node& e : *a) out.push_back(e.as_table());
    return out;
  }
};

Step ReadStep(const Reader& r, const toml::table& t) {
  r.Keys(t, {"args", "quick", "stdout"}, "[[item.step]]");
  Step s;
  s.where = r.At(t);
  s.args = r.Strings(t, "args");
  if (s.args.empty())
    throw Error(fmt::format("{}: a step needs 'args' (a dynid command)", s.where));
  s.quick = r.Strings(t, "quick");
  s.stdout_file = r.String(t, "stdout", false, "a step");
  return s;
}

SweepItem ReadSweep(const Reader& r, const toml::table& t) {
  r.Keys(t,
         {"spec", "quick", "set", "metric", "group", "columns", "also", "eval", "where",
          "quick_where", "paper_column", "paper"},
         "[item.sweep]");
  SweepItem s;
  s.where_in_manifest = r.At(t);
  s.spec = r.String(t, "spec", true, "[item.sweep]");
  s.quick = r.Strings(t, "quick");
  s.set = r.Strings(t, "set");
  if (t.get("metric") != nullptr) s.metric = r.String(t, "metric", true, "[item.sweep]");
  s.group = r.String(t, "group", true, "[item.sweep]");
  s.columns = r.String(t, "columns", false, "[item.sweep]");
  if (s.columns == s.group && !s.columns.empty()) {
    throw Error(
        fmt::format("{}: 'columns' must be another axis than 'group' ('{}')", r.At(t), s.group));
  }
  s.also = r.Strings(t, "also");
  s.eval = r.String(t, "eval", false, "[item.sweep]");
  s.where = r.Strings(t, "where");
  s.quick_where = r.Strings(t, "quick_where");
  if (t.get("quick_where") == nullptr) s.quick_where = s.where;
  s.paper_column = r.String(t, "paper_column", false, "[item.sweep]");
  if (const toml::node* p = t.get("paper")) {
    const toml::table* pt = p->as_table();
    if (pt == nullptr) {
      throw Error(
          fmt::format("{}: 'paper' must be a table (group value = \"paper's figure\")", r.At(*p)));
    }
    for (const auto& [k, v] : *pt) {
      if (!v.is_string()) throw Error(fmt::format("{}: paper values are strings", r.At(v)));
      s.paper[std::string(k.str())] = v.as_string()->get();
    }
  }
  return s;
}

Value ReadValue(const Reader& r, const toml::table& t) {
  r.Keys(t,
         {"name", "paper", "json", "pointer", "sweep_metric", "where", "scale", "truth_json",
          "truth_pointer", "missing", "quick_where"},
         "[[item.value]]");
  Value v;
  v.where_in_manifest = r.At(t);
  v.name = r.String(t, "name", true, "[[item.value]]");
  v.paper = r.String(t, "paper", true, "[[item.value]]");
  v.json = r.String(t, "json", false, "");
  v.pointer = r.String(t, "pointer", false, "");
  v.sweep_metric = r.String(t, "sweep_metric", false, "");
  v.where = r.Strings(t, "where");
  v.quick_where = r.Strings(t, "quick_where");
  if (t.get("quick_where") == nullptr) v.quick_where = v.where;
  v.truth_json = r.String(t, "truth_json", false, "");
  v.truth_pointer = r.String(t, "truth_pointer", false, "");
  v.missing = r.String(t, "missing", false, "");
  if (const toml::node* s = t.get("scale")) {
    if (!s->is_number()) throw Error(fmt::format("{}: 'scale' must be a number", r.At(*s)));
    v.scale = s->value<double>().value_or(1.0);
  }
  if ((v.json.empty() ? 0 : 1) + (v.sweep_metric.empty() ? 0 : 1) + (v.missing.empty() ? 0 : 1) !=
      1) {
    throw Error(
        fmt::format("{}: value '{}' needs one of json + pointer, sweep_metric, or "
                    "missing (why ours is not there)",
                    v.where_in_manifest, v.name));
  }
  if (!v.json.empty() && v.pointer.empty()) {
    throw Error(fmt::format("{}: value '{}' needs a JSON 'pointer' (\"/key/0\")",
                            v.where_in_manifest, v.name));
  }
  if (v.truth_json.empty() != v.truth_pointer.empty()) {
    throw Error(fmt::format("{}: value '{}' needs both truth_json and truth_pointer",
                            v.where_in_manifest, v.name));
  }
  return v;
}

Item ReadItem(const Reader& r, const toml::table& t) {
  r.Keys(
      t,
      {"id", "title", "when", "unless", "step", "sweep", "value", "deviations", "note", "figures"},
      "[[item]]");
  Item item;
  item.id = r.String(t, "id", true, "[[item]]");
  for (const char c : item.id) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '-' && c != '_') {
      throw Error(fmt::format("{}: item id '{}' may hold letters, digits, '-' and '_' only",
                              r.At(t), item.id));
    }
  }
  item.title = r.String(t, "title", true, "[[item]]");
  const auto condition = [&](const char* key) {
    const std::string c = r.String(t, key, false, "");
    if (c.empty()) return ItemCondition::kNone;
    if (c == "baxter_test") return ItemCondition::kBaxterTest;
    throw Error(fmt::format("{}: item '{}': when/unless take \"baxter_test\" only, not '{}'",
                            r.At(t), item.id, c));
  };
  item.when = condition("when");
  item.unless = condition("unless");
  for (const toml::table* s : r.Tables(t, "step")) item.steps.push_back(ReadStep(r, *s));
  if (const toml::node* s = t.get("sweep")) {
    if (!s->is_table()) throw Error(fmt::format("{}: 'sweep' must be a table", r.At(*s)));
    item.sweep = ReadSweep(r, *s->as_table());
  }
  for (const toml::table* v : r.Tables(t, "value")) item.values.push_back(ReadValue(r, *v));
  item.deviations = r.Strings(t, "deviations");
  item.note = r.String(t, "note", false, "");
  item.figures = r.Strings(t, "figures");
  if (item.steps.empty() && !item.sweep) {
    throw Error(fmt::format("{}: item '{}' has neither steps nor a sweep", r.At(t), item.id));
  }
  return item;
}

// ---- running -------------------------------------------------------------------------------

struct Context {
  const Study* study = nullptr;
  const ReproduceOptions* options = nullptr;
  fs::path program;
  fs::path shared;
};

std::string Expand(const std::string& text, const Context& c, const fs::path& item_dir) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    if (text[i] == '{') {
      const size_t close = text.find('}', i);
      if (close != std::string::npos) {
        const std::string name = text.substr(i + 1, close - i - 1);
        std::string value;
        bool known = true;
        if (name == "study") {
          value = c.study->dir.string();
        } else if (name == "item") {
          value = item_dir.string();
        } else if (name == "shared") {
          value = c.shared.string();
        } else if (name == "baxter_test") {
          if (c.options->baxter_test.empty()) {
            throw Error("this item needs the Baxter test trajectories: --baxter-test DIR");
          }
          value = c.options->baxter_test.string();
        } else {
          known = false;
        }
        if (known) {
          out += value;
          i = close + 1;
          continue;
        }
      }
    }
    out += text[i++];
  }
  // "{study}/../baxter/x.toml" reads better as ".../experiments/baxter/x.toml".
  if (!out.empty() && out.front() == '/') return fs::path(out).lexically_normal().string();
  return out;
}

std::string ShellQuote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789-_./=:,+@%") == std::string::npos) {
    return s;
  }
  std::string out = "'";
  for (const char ch : s) out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return out + "'";
}

std::string CommandLine(const std::vector<std::string>& args) {
  std::string out = "dynid";
  for (const std::string& a : args) out += " " + ShellQuote(a);
  return out;
}

// Runs `program args` in `cwd`, stdout to `out_path` (or the log), stderr appended to `log`.
// Returns the exit status (128 + signal for a signal).
int RunProgram(const fs::path& program, const std::vector<std::string>& args, const fs::path& cwd,
               const fs::path& out_path, const fs::path& log) {
  std::vector<std::string> argv = {program.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  ProcessOptions o;
  o.log = log;
  o.cwd = cwd;
  o.search_path = false;  // a program without a '/' is one in `cwd`
  if (!out_path.empty()) {
    o.stdout_fd = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (o.stdout_fd < 0) {
      throw Error(fmt::format("{}: cannot write: {}", out_path.string(), ErrnoMessage(errno)));
    }
  }
  pid_t pid = -1;
  try {
    pid = StartProcess(argv, o);
  } catch (...) {
    if (o.stdout_fd >= 0) ::close(o.stdout_fd);
    throw;
  }
  if (o.stdout_fd >= 0) ::close(o.stdout_fd);
  return WaitForExit(pid, argv.front());
}

// Seconds recorded as text ("12.345\n"); empty: none recorded (a run that crashed).
double RecordedSeconds(const std::string& text, const std::string& context) {
  const size_t last = text.find_last_not_of(" \t\r\n");
  if (last == std::string::npos) return 0.0;
  const std::string number = text.substr(0, last + 1);
  char* end = nullptr;
  const double v = std::strtod(number.c_str(), &end);
  if (end != number.c_str() + number.size()) {
    throw Error(fmt::format("{}: '{}' is not a number of seconds", context, number));
  }
  return v;
}

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string LastLines(const fs::path& p, int n) {
  const std::string text = ReadText(p);
  size_t pos = text.size();
  while (pos > 0 && (text[pos - 1] == '\n')) --pos;
  for (int i = 0; i < n && pos > 0; ++i) {
    const size_t nl = text.rfind('\n', pos - 1);
    pos = nl == std::string::npos ? 0 : nl;
    if (pos == 0) break;
  }
  std::string out = text.substr(pos);
  while (!out.empty() && out.front() == '\n') out.erase(out.begin());
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

// A step's arguments, {placeholders} expanded; --quick adds the step's quick ones.
std::vector<std::string> StepArgs(const Step& s, const Context& c, const fs::path& dir) {
  std::vector<std::string> args;
  for (const std::string& a : s.args) args.push_back(Expand(a, c, dir));
  if (c.options->quick) {
    for (const std::string& a : s.quick) args.push_back(Expand(a, c, dir));
  }
  return args;
}

// Runs step i (its command `line` in the log), its stdout to its file; returns its seconds.
double RunStep(size_t i, const Step& s, const std::vector<std::string>& args,
               const std::string& line, const Context& c, const fs::path& dir,
               const fs::path& log) {
  {
    std::ofstream l(log, std::ios::app);
    l << "$ " << line << "\n";
  }
  const fs::path out = s.stdout_file.empty() ? fs::path() : dir / s.stdout_file;
  const fs::path tmp = out.empty() ? fs::path() : io::TemporaryPathFor(out);
  const auto step_start = Clock::now();
  const int code = RunProgram(c.program, args, dir, tmp, log);
  const double step_seconds = Seconds(step_start);
  if (code != 0) {
    if (!tmp.empty()) fs::remove(tmp);
    throw Error(fmt::format("step {} ({}) exited {}: {}", i + 1, s.where, code, LastLines(log, 1)));
  }
  if (!tmp.empty()) fs::rename(tmp, out);
  return step_seconds;
}

// The steps of an item, each run once: a finished step leaves its command line in
// .steps/<n>.done and is skipped while that line is unchanged (a changed step reruns it and
// those after it).
// `seconds` gets the steps' wall time, as recorded when each ran (a skipped step keeps its own).
std::vector<std::string> RunSteps(const Item& item, const Context& c, const fs::path& dir,
                                  const fs::path& log, double* seconds) {
  std::vector<std::string> commands;
  *seconds = 0.0;
  bool rerun_rest = false;
  fs::create_directories(dir / ".steps");
  for (size_t i = 0; i < item.steps.size(); ++i) {
    const Step& s = item.steps[i];
    const std::vector<std::string> args = StepArgs(s, c, dir);
    const std::string line =
        CommandLine(args) + (s.stdout_file.empty() ? "" : " > " + ShellQuote(s.stdout_file));
    commands.push_back(line);
    const fs::path done = dir / ".steps" / fmt::format("{}.done", i);
    const fs::path timing = dir / ".steps" / fmt::format("{}.seconds", i);
    if (!rerun_rest && fs::exists(done) && ReadText(done) == line + "\n") {
      *seconds += RecordedSeconds(ReadText(timing), timing.string());
      continue;
    }
    rerun_rest = true;
    fs::remove(done);
    if (c.options->stop != nullptr && c.options->stop->load()) throw Error("interrupted");
    const double step_seconds = RunStep(i, s, args, line, c, dir, log);
    io::WriteFileAtomic(timing, fmt::format("{:.3f}\n", step_seconds));
    io::WriteFileAtomic(done, line + "\n");
    *seconds += step_seconds;
  }
  return commands;
}

struct SweepOutcome {
  fs::path dir;
  sweep::ReportSummary report;
  std::vector<sweep::ReportSummary> also;  // one per SweepItem::also metric
  std::string command;
};

SweepOutcome RunSweep(const SweepItem& s, const Context& c, const fs::path& item_dir) {
  std::vector<std::string> overrides;
  for (const std::string& o : s.set) overrides.push_back(Expand(o, c, item_dir));
  if (c.options->quick) {
    for (const std::string& o : s.quick) overrides.push_back(Expand(o, c, item_dir));
  }
  const fs::path spec_path = Expand(s.spec, c, item_dir);
  SweepOutcome outcome;
  outcome.dir = item_dir / (c.options->quick ? "sweep-quick" : "sweep");
  std::vector<std::string> args = {
      "sweep", "run", "--spec", spec_path.string(), "--out", outcome.dir.string()};
  for (const std::string& o : overrides) {
    args.emplace_back("--set");
    args.push_back(o);
  }
  outcome.command = CommandLine(args);
  const sweep::SweepSpec spec = sweep::SweepSpec::FromFile(spec_path, overrides);
  const std::vector<sweep::RunSpec> runs = sweep::ExpandRuns(spec);
  sweep::PrepareFolder(spec, runs, outcome.dir, /*retry_failed=*/true);
  sweep::SweepCounts counts;
  if (c.options->backend == SweepBackend::kSlurm) {
    sweep::SlurmOptions so;
    so.program = c.program;
    sweep::SubmitSlurm(outcome.dir, so);
    sweep::WaitOptions w;
    w.progress = c.options->progress;
    counts = sweep::WaitSlurm(outcome.dir, w);
  } else {
    sweep::LocalOptions lo;
    lo.jobs = c.options->jobs;
    lo.program = c.program;
    lo.progress = c.options->progress;
    lo.stop = c.options->stop;
    const sweep::LocalSummary summary = sweep::RunLocal(outcome.dir, lo);
    if (summary.interrupted) throw Error("interrupted");
    counts = summary.counts;
  }
  if (counts.failed > 0 || counts.left() > 0) {
    throw Error(fmt::format("sweep {}: {} runs failed, {} left (dynid sweep status {})",
                            spec_path.string(), counts.failed, counts.left(),
                            outcome.dir.string()));
  }
  sweep::ReportOptions ro;
  ro.metric = s.metric;
  // A table over every evaluation set (eval = "*", group = "eval"): the report, which compares
  // within one set, takes the first set after validation and the columns' axis.
  ro.group = s.group == "eval" ? s.columns : s.group;
  ro.eval = s.eval == "*" ? "" : s.eval;
  ro.out_dir = item_dir / "report";
  outcome.report = sweep::WriteReport(outcome.dir, ro);
  for (const std::string& metric : s.also) {
    ro.metric = metric;
    ro.out_dir = item_dir / ("report-" + metric);
    outcome.also.push_back(sweep::WriteReport(outcome.dir, ro));
  }
  return outcome;
}

// A command line as the README shows it: the item's folder as $ITEM, the source tree as
// $DYNID_SOURCE, the shared folder as $DYNID_SHARED_DIR (no machine's paths in a committed file).
std::string Display(std::string line, const Context& c, const fs::path& item_dir) {
  const std::vector<std::pair<std::string, std::string>> names = {
      {item_dir.string(), "$ITEM"},
      {c.study->dir.parent_path().parent_path().string(), "$DYNID_SOURCE"},
      {c.shared.string(), "$DYNID_SHARED_DIR"}};
  for (const auto& [path, name] : names) {
    if (path.size() < 2) continue;
    for (size_t pos = line.find(path); pos != std::string::npos; pos = line.find(path, pos)) {
      line.replace(pos, path.size(), name);
      pos += name.size();
    }
  }
  return line;
}

// ---- numbers -------------------------------------------------------------------------------

std::string JsonText(const nlohmann::json& j, double scale) {
  if (j.is_number()) return TableNumber(j.get<double>() * scale);
  if (j.is_string()) return j.get<std::string>();
  if (j.is_array()) {
    std::string out;
    for (const nlohmann::json& e : j) out += (out.empty() ? "" : ", ") + JsonText(e, scale);
    return "[" + out + "]";
  }
  return j.dump();
}

std::string JsonValue(const fs::path& file, const std::string& pointer, double scale) {
  if (!fs::exists(file)) throw Error(fmt::format("{}: no such file", file.string()));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadText(file));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not JSON: {}", file.string(), e.what()));
  }
  try {
    return JsonText(j.at(nlohmann::json::json_pointer(pointer)), scale);
  } catch (const nlohmann::json::exception&) {
    std::string keys;
    if (j.is_object()) {
      for (const auto& [k, v] : j.items()) keys += (keys.empty() ? "" : ", ") + k;
    }
    throw Error(
        fmt::format("{}: no value at '{}' (top-level keys: {})", file.string(), pointer, keys));
  }
}

struct Stats {
  int n = 0;
  double mean = 0.0, std = 0.0;
};

Stats Summarise(const std::vector<double>& v) {
  Stats s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  for (const double x : v) s.mean += x;
  s.mean /= s.n;
  if (s.n > 1) {
    double ss = 0.0;
    for (const double x : v) ss += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(ss / (s.n - 1));
  }
  return s;
}

std::string StatsText(const Stats& s) {
  if (s.n == 0) return "–";
  if (s.n == 1) return TableNumber(s.mean);
  return fmt::format("{} ± {} (n = {})", TableNumber(s.mean), TableNumber(s.std), s.n);
}

// The sweep's rows of the reported evaluation set that pass `where`.
std::vector<const std::vector<std::string>*> SweepRows(const sweep::Table& t,
                                                       const std::string& eval,
                                                       const std::vector<std::string>& where,
                                                       const std::string& context) {
  std::vector<std::pair<int, std::string>> filters;
  for (const std::string& w : where) {
    const size_t eq = w.find('=');
    if (eq == std::string::npos) {
      throw Error(fmt::format("{}: where '{}': expected column=value", context, w));
    }
    const int col = t.Find(w.substr(0, eq));
    if (col < 0) {
      throw Error(fmt::format("{}: where '{}': results.csv has no column '{}'", context, w,
                              w.substr(0, eq)));
    }
    filters.emplace_back(col, w.substr(eq + 1));
  }
  const int e = t.Find("eval"), st = t.Find("status");
  std::vector<const std::vector<std::string>*> rows;
  for (const auto& row : t.rows) {
    // "*": every evaluation set but the training run's own validation part.
    if (e >= 0 && (eval == "*" ? row[static_cast<size_t>(e)] == "validation"
                               : row[static_cast<size_t>(e)] != eval)) {
      continue;
    }
    if (st >= 0 && row[static_cast<size_t>(st)] != "ok") continue;
    bool pass = true;
    for (const auto& [col, value] : filters) pass = pass && row[static_cast<size_t>(col)] == value;
    if (pass) rows.push_back(&row);
  }
  return rows;
}

double Number(const std::string& text, const std::string& context) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) {
    throw Error(fmt::format("{}: '{}' is not a number", context, text));
  }
  return v;
}

Stats MetricOf(const sweep::Table& t, const std::vector<const std::vector<std::string>*>& rows,
               const std::string& metric, const std::string& context) {
  const int m = t.Find(metric);
  if (m < 0) throw Error(fmt::format("{}: results.csv has no column '{}'", context, metric));
  std::vector<double> v;
  v.reserve(rows.size());
  for (const auto* row : rows) v.push_back(Number((*row)[static_cast<size_t>(m)], context));
  return Summarise(v);
}

std::string Cell(std::string s) {
  for (char& ch : s) {
    if (ch == '|' || ch == '\n') ch = ' ';
  }
  return s;
}

// The rows of one table cell: group column g holds `label` and (with a column axis k) k holds
// `col`.
std::vector<const std::vector<std::string>*> CellRows(
    const std::vector<const std::vector<std::string>*>& rows, size_t g, const std::string& label,
    const std::optional<size_t>& k, const std::string& col) {
  std::vector<const std::vector<std::string>*> in;
  for (const auto* row : rows) {
    if ((*row)[g] == label && (!k || (*row)[*k] == col)) in.push_back(row);
  }
  return in;
}

// The header and rule lines of SweepTableMarkdown's table.
std::string SweepTableHeader(const SweepItem& s, const std::string& metric,
                             const std::vector<std::string>& columns, bool with_paper) {
  std::string header = fmt::format("| `{}` |", s.group), rule = "|---|";
  if (with_paper) {
    header +=
        fmt::format(" paper{} |", s.paper_column.empty() ? "" : " (" + Cell(s.paper_column) + ")");
    rule += "---|";
  }
  for (const std::string& col : columns) {
    header += col.empty() ? fmt::format(" ours: {} |", metric)
                          : fmt::format(" ours: {}, {} |", metric, Cell(col));
    rule += "---|";
  }
  return header + "\n" + rule + "\n";
}

// The item's table of one sweep metric: a row per value of `group`, the paper's figure (for the
// item's own metric) and ours, in one column or, with `columns`, one per value of that axis.
std::string SweepTableMarkdown(const sweep::Table& table, const SweepItem& s,
                               const std::string& metric, const std::string& eval,
                               const std::vector<std::string>& where, bool with_paper) {
  const auto column_of = [&](const std::string& name) {
    const int col = table.Find(name);
    if (col < 0) {
      throw Error(fmt::format("{}: results.csv has no column '{}'", s.where_in_manifest, name));
    }
    return static_cast<size_t>(col);
  };
  const size_t g = column_of(s.group);
  const std::optional<size_t> k =
      s.columns.empty() ? std::nullopt : std::optional<size_t>(column_of(s.columns));
  const auto rows = SweepRows(table, eval, where, s.where_in_manifest);
  std::vector<std::string> groups, columns;
  const auto add = [](std::vector<std::string>* v, const std::string& x) {
    if (std::find(v->begin(), v->end(), x) == v->end()) v->push_back(x);
  };
  for (const auto* row : rows) {
    add(&groups, (*row)[g]);
    if (k) add(&columns, (*row)[*k]);
  }
  if (!k) columns.emplace_back();
  std::string filters;
  for (const std::string& w : where) filters += (filters.empty() ? "" : ", ") + w;
  std::string md = fmt::format("`{}` on {}{}, per `{}`{}:\n\n", metric,
                               eval == "*" ? "every evaluation set" : eval,
                               filters.empty() ? "" : " (" + filters + ")", s.group,
                               k ? fmt::format(" and `{}`", s.columns) : "");
  md += SweepTableHeader(s, metric, columns, with_paper);
  for (const std::string& label : groups) {
    std::string line = fmt::format("| {} |", Cell(label));
    if (with_paper) {
      const auto p = s.paper.find(label);
      line += fmt::format(" {} |", p == s.paper.end() ? "–" : Cell(p->second));
    }
    for (const std::string& col : columns) {
      const auto in = CellRows(rows, g, label, k, col);
      line += fmt::format(" {} |", StatsText(MetricOf(table, in, metric, s.where_in_manifest)));
    }
    md += line + "\n";
  }
  return md + "\n";
}

// The report's PNG figures and a link to its full tables; `metric_only` leaves out the figures
// that do not depend on the report's metric (training curves, predictions), shown once already.
std::string FiguresMarkdown(const sweep::ReportSummary& report, const fs::path& study_out,
                            bool metric_only = false) {
  std::string md;
  for (const fs::path& f : report.figures) {
    if (f.extension() != ".png") continue;
    const std::string stem = f.stem().string();
    if (metric_only && (stem == "curves" || stem == "predicted")) continue;
    md += fmt::format("![{}]({})\n", f.stem().string(), fs::relative(f, study_out).string());
  }
  const std::string link = fs::relative(report.markdown, study_out).string();
  return md + fmt::format("\nFull tables, ANOVA and letters: [{}]({}).\n\n", link, link);
}

// ---- one item ------------------------------------------------------------------------------

struct ItemResult {
  ItemSummary summary;
  std::string markdown;
};

// What an item's run has made so far: a failure keeps what came before it.
struct ItemProgress {
  std::vector<std::string> commands;  // as run, for the section's "Commands:"
  std::string body;                   // tables and figures
  double step_seconds = 0.0;
  double run_seconds = 0.0;  // the sweep's runs, summed
  int runs = 0;
};

// The report commands that re-make a sweep item's reports.
void AddReportCommands(const SweepItem& s, const SweepOutcome& sw, const fs::path& dir,
                       std::vector<std::string>* commands) {
  commands->push_back(fmt::format("dynid sweep report {} --metric {} --group {}",
                                  ShellQuote(sw.dir.string()), s.metric, s.group));
  for (const std::string& metric : s.also) {
    commands->push_back(fmt::format("dynid sweep report {} --metric {} --group {} --out {}",
                                    ShellQuote(sw.dir.string()), metric, s.group,
                                    ShellQuote((dir / ("report-" + metric)).string())));
  }
}

// Each run's wall time once (a run has a row per evaluation set).
void SumRunWallTimes(const sweep::Table& table, ItemProgress* p) {
  const int run = table.Find("run"), wall = table.Find("wall_seconds");
  std::set<std::string> seen;
  for (const auto& row : table.rows) {
    if (run < 0 || wall < 0 || !seen.insert(row[static_cast<size_t>(run)]).second) continue;
    p->run_seconds += RecordedSeconds(row[static_cast<size_t>(wall)], "results.csv wall_seconds");
    ++p->runs;
  }
}

// The sweep's tables (the paper's metric, then the others) and report figures.
void AppendSweepTables(const SweepItem& s, const SweepOutcome& sw, const sweep::Table& table,
                       const Context& c, const fs::path& study_out, std::string* body) {
  const std::vector<std::string>& where = c.options->quick ? s.quick_where : s.where;
  const std::string eval = s.eval == "*" ? "*" : sw.report.eval;
  *body += SweepTableMarkdown(table, s, s.metric, eval, where, /*with_paper=*/true);
  *body += FiguresMarkdown(sw.report, study_out);
  for (size_t k = 0; k < s.also.size(); ++k) {
    *body += SweepTableMarkdown(table, s, s.also[k], eval, where, /*with_paper=*/false);
    *body += FiguresMarkdown(sw.also[k], study_out, /*metric_only=*/true);
  }
}

// The figures the item's steps wrote.
void AppendItemFigures(const Item& item, const Context& c, const fs::path& dir,
                       const fs::path& study_out, std::string* body) {
  for (const std::string& f : item.figures) {
    const fs::path path = dir / Expand(f, c, dir);
    if (!fs::exists(path)) {
      throw Error(
          fmt::format("item '{}': figure {} was not written by its steps", item.id, path.string()));
    }
    *body +=
        fmt::format("![{}]({})\n", path.stem().string(), fs::relative(path, study_out).string());
  }
  if (!item.figures.empty()) *body += "\n";
}

// Our number for a value: missing, read from a JSON file, or a sweep metric's mean ± std.
std::string OurValue(const Value& v, const Item& item, const SweepOutcome* sw,
                     const sweep::Table& table, const Context& c, const fs::path& dir) {
  if (!v.missing.empty()) return "– (" + v.missing + ")";
  if (!v.json.empty()) return JsonValue(dir / Expand(v.json, c, dir), v.pointer, v.scale);
  if (sw == nullptr) {
    throw Error(
        fmt::format("{}: value '{}' reads a sweep metric but the item has no "
                    "sweep",
                    v.where_in_manifest, v.name));
  }
  Stats st = MetricOf(table,
                      SweepRows(table, item.sweep->eval == "*" ? "*" : sw->report.eval,
                                c.options->quick ? v.quick_where : v.where, v.where_in_manifest),
                      v.sweep_metric, v.where_in_manifest);
  st.mean *= v.scale;
  st.std *= v.scale;
  return StatsText(st);
}

// The table of the item's values: the paper's, ours and (for simulated robots) the truth.
void AppendValuesTable(const Item& item, const SweepOutcome* sw, const sweep::Table& table,
                       const Context& c, const fs::path& dir, std::string* body) {
  if (item.values.empty()) return;
  const bool truth = std::any_of(item.values.begin(), item.values.end(),
                                 [](const Value& v) { return !v.truth_json.empty(); });
  *body += truth ? "| quantity | paper | ours | truth (simulator) |\n|---|---|---|---|\n"
                 : "| quantity | paper | ours |\n|---|---|---|\n";
  for (const Value& v : item.values) {
    const std::string ours = OurValue(v, item, sw, table, c, dir);
    std::string line = fmt::format("| {} | {} | {} |", Cell(v.name), Cell(v.paper), Cell(ours));
    if (truth) {
      line += fmt::format(
          " {} |", v.truth_json.empty()
                       ? "–"
                       : Cell(JsonValue(dir / Expand(v.truth_json, c, dir), v.truth_pointer, 1.0)));
    }
    *body += line + "\n";
  }
  *body += "\n";
}

// Runs the item's steps and sweep and writes its tables and figures into *p.
void RunItemParts(const Item& item, const Context& c, const fs::path& study_out,
                  const fs::path& dir, const fs::path& log, ItemProgress* p) {
  fs::create_directories(dir);
  p->commands = RunSteps(item, c, dir, log, &p->step_seconds);
  std::optional<SweepOutcome> sw;
  sweep::Table table;
  if (item.sweep) {
    sw = RunSweep(*item.sweep, c, dir);
    p->commands.push_back(sw->command);
    AddReportCommands(*item.sweep, *sw, dir, &p->commands);
    table = sweep::ReadCsvFile(sw->dir / "results.csv", false);
    SumRunWallTimes(table, p);
    AppendSweepTables(*item.sweep, *sw, table, c, study_out, &p->body);
  }
  AppendItemFigures(item, c, dir, study_out, &p->body);
  AppendValuesTable(item, sw ? &*sw : nullptr, table, c, dir, &p->body);
}

// The end of an item's section: its note, deviations, commands and wall times.
std::string ItemFooter(const Item& item, const Context& c, const fs::path& dir,
                       const ItemProgress& p, double seconds) {
  std::string md;
  if (!item.note.empty()) md += item.note + "\n\n";
  if (!item.deviations.empty()) {
    md += "Deviations from the paper:\n\n";
    for (const std::string& d : item.deviations) md += "- " + d + "\n";
    md += "\n";
  }
  if (!p.commands.empty()) {
    md += "Commands:\n\n";
    md += fmt::format("    cd $ITEM    # DIR/{}/{}\n", c.study->name, item.id);
    for (const std::string& cmd : p.commands) md += "    " + Display(cmd, c, dir) + "\n";
    md += "\n";
  }
  md += fmt::format("Wall time: steps {:.1f} s", p.step_seconds);
  if (p.runs > 0)
    md += fmt::format(", sweep {} runs {:.1f} s summed (run side by side)", p.runs, p.run_seconds);
  md += fmt::format("; this invocation {:.1f} s.\n\n", seconds);
  return md;
}

ItemResult RunItem(const Item& item, const Context& c, const fs::path& study_out) {
  ItemResult result;
  result.summary.id = item.id;
  const auto start = Clock::now();
  const fs::path dir = study_out / item.id;
  const fs::path log = dir / "log.txt";
  ItemProgress p;
  try {
    RunItemParts(item, c, study_out, dir, log, &p);
    result.summary.ok = true;
  } catch (const Error& e) {
    result.summary.error = e.what();
    p.body += fmt::format("**Failed:** {}\n\n", Cell(e.what()));
    if (fs::exists(log)) {
      p.body += fmt::format("Last lines of {}:\n\n```\n{}\n```\n\n",
                            fs::relative(log, study_out).string(), LastLines(log, 8));
    }
  } catch (const std::exception& e) {
    result.summary.error = e.what();
    p.body += fmt::format("**Failed:** {}\n\n", Cell(e.what()));
  }
  result.summary.ran = true;
  result.summary.seconds = Seconds(start);
  result.summary.recorded_seconds = p.step_seconds + p.run_seconds;
  result.markdown = fmt::format("## {}\n\n", item.title) + p.body +
                    ItemFooter(item, c, dir, p, result.summary.seconds);
  return result;
}

}  // namespace

// ---- public --------------------------------------------------------------------------------

Study Study::FromFile(const fs::path& path) {
  std::error_code ec;
  const fs::path abs = fs::weakly_canonical(fs::absolute(path), ec);
  if (!fs::is_regular_file(abs)) {
    throw Error(fmt::format("{}: no such study manifest", path.string()));
  }
  Reader r{path.string()};
  toml::table root;
  try {
    root = toml::parse_file(abs.string());
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: {}", path.string(), e.source().begin.line,
                            e.source().begin.column, e.description()));
  }
  r.Keys(root, {"study", "title", "paper", "note", "item"}, "the study");
  Study s;
  s.file = abs;
  s.dir = abs.parent_path();
  s.name = r.String(root, "study", true, "the study");
  s.title = r.String(root, "title", true, "the study");
  s.paper = r.String(root, "paper", false, "");
  s.note = r.String(root, "note", false, "");
  std::set<std::string> ids;
  for (const toml::table* t : r.Tables(root, "item")) {
    Item item = ReadItem(r, *t);
    if (!ids.insert(item.id).second) {
      throw Error(fmt::format("{}: a second item '{}'", r.At(*t), item.id));
    }
    s.items.push_back(std::move(item));
  }
  if (s.items.empty()) throw Error(fmt::format("{}: the study has no [[item]]", path.string()));
  return s;
}

fs::path FindStudy(const std::string& name_or_path, const fs::path& experiments_dir) {
  fs::path as_path(name_or_path);
  if (fs::is_regular_file(as_path)) return as_path;
  if (fs::is_directory(as_path) && fs::is_regular_file(as_path / "reproduce.toml")) {
    return as_path / "reproduce.toml";
  }
  fs::path file = experiments_dir / name_or_path / "reproduce.toml";
  if (fs::is_regular_file(file)) return file;
  std::string known;
  for (const std::string& n : StudyNames()) known += (known.empty() ? "" : ", ") + n;
  throw Error(fmt::format("no study '{}' (no {}); the studies are: {}, all", name_or_path,
                          file.string(), known));
}

bool ReproduceOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& e) {
    if (error != nullptr) *error = e;
    return false;
  };
  if (out.empty()) return fail("--out must name a folder");
  if (jobs < 0) return fail("--jobs must be >= 0 (0: automatic)");
  if (!baxter_test.empty() && !fs::is_directory(baxter_test)) {
    return fail(
        fmt::format("--baxter-test {}: no such folder (datasets/fetch_baxter.sh lays "
                    "the test trajectories out)",
                    baxter_test.string()));
  }
  return true;
}

int ReproduceSummary::failed() const {
  return static_cast<int>(std::count_if(items.begin(), items.end(),
                                        [](const ItemSummary& i) { return i.ran && !i.ok; }));
}

namespace {

void CheckOnlyItem(const Study& study, const std::string& only) {
  if (only.empty() || std::any_of(study.items.begin(), study.items.end(),
                                  [&](const Item& i) { return i.id == only; })) {
    return;
  }
  std::string ids;
  for (const Item& i : study.items) ids += (ids.empty() ? "" : ", ") + i.id;
  throw Error(fmt::format("--only {}: {} has no such item (its items: {})", only, study.name, ids));
}

// The program to run and the shared folder: --shared, else $DYNID_SHARED_DIR, else the
// checkout's sibling.
Context MakeContext(const Study& study, const ReproduceOptions& options) {
  Context c;
  c.study = &study;
  c.options = &options;
  c.program = options.program.empty() ? sweep::SelfExecutable() : options.program;
  // NOLINTNEXTLINE(concurrency-mt-unsafe): read before the study starts any thread or child
  const char* env = std::getenv("DYNID_SHARED_DIR");
  if (!options.shared.empty()) {
    c.shared = fs::absolute(options.shared);
  } else if (env != nullptr && *env != 0) {
    c.shared = fs::absolute(env);
  } else {
    c.shared = fs::weakly_canonical(study.dir / "../../../shared");
  }
  return c;
}

// Not this invocation's: another --only, or the other one of a --baxter-test pair.
bool SkipsItem(const Item& item, const ReproduceOptions& options) {
  const bool has_test = !options.baxter_test.empty();
  return (!options.only.empty() && item.id != options.only) ||
         (item.when == ItemCondition::kBaxterTest && !has_test) ||
         (item.unless == ItemCondition::kBaxterTest && has_test);
}

// Runs the study's items in order, each finished one's section written to items/ID.md; stops
// after the item during which options.stop became true.
void RunItems(const Study& study, const ReproduceOptions& options, const Context& c,
              const fs::path& study_out, ReproduceSummary* summary) {
  for (const Item& item : study.items) {
    if (SkipsItem(item, options)) {
      ItemSummary skipped;
      skipped.id = item.id;
      summary->items.push_back(skipped);
      continue;
    }
    if (options.stop != nullptr && options.stop->load()) {
      summary->interrupted = true;
      break;
    }
    if (options.progress) {
      // Progress is best-effort: a terminal that went away must not stop the study.
      (void)std::fprintf(stderr, "reproduce %s: %s ...\n", study.name.c_str(), item.id.c_str());
    }
    ItemResult r = RunItem(item, c, study_out);
    if (!r.summary.ok && options.stop != nullptr && options.stop->load()) {
      summary->interrupted = true;
    }
    if (options.progress) {
      (void)std::fprintf(stderr, "reproduce %s: %s %s (%.1f s)%s%s\n", study.name.c_str(),
                         item.id.c_str(), r.summary.ok ? "done" : "FAILED", r.summary.seconds,
                         r.summary.ok ? "" : ": ", r.summary.error.c_str());
    }
    summary->items.push_back(r.summary);
    // Each finished item keeps its section, so an interrupted run's README shows what is done.
    io::WriteFileAtomic(study_out / "items" / (item.id + ".md"), r.markdown);
    if (summary->interrupted) break;
  }
}

std::string ItemStatus(const Item& item, const ReproduceSummary& summary, const fs::path& section) {
  const auto it = std::find_if(summary.items.begin(), summary.items.end(),
                               [&](const ItemSummary& s) { return s.id == item.id; });
  if (it != summary.items.end() && it->ran) {
    return it->ok ? fmt::format("done ({:.1f} s)", it->recorded_seconds) : "**failed**";
  }
  if (fs::exists(section)) return "from an earlier run";
  if (item.when == ItemCondition::kBaxterTest) return "needs --baxter-test";
  if (item.unless == ItemCondition::kBaxterTest) return "replaced by the --baxter-test item";
  return "not run";
}

// The README holds every item that has a section, in manifest order (earlier runs' too).
std::string ReadmeMarkdown(const Study& study, const ReproduceOptions& options,
                           const ReproduceSummary& summary, const fs::path& study_out) {
  std::string md = fmt::format("# {}\n\n", study.title);
  if (!study.paper.empty())
    md += fmt::format("Paper: `{}` (in the shared papers folder).\n\n", study.paper);
  if (!study.note.empty()) md += study.note + "\n\n";
  md += fmt::format(
      "Written by `dynid reproduce {}{}` ({}; {} cores; each item's wall time is under "
      "it).\n\n",
      study.name, options.quick ? " --quick" : "",
      options.quick ? "quick: reduced sizes, not the paper's settings" : "full size",
      sweep::AvailableCores());
  md += "| item | status |\n|---|---|\n";
  std::string sections_md;
  for (const Item& item : study.items) {
    const fs::path section = study_out / "items" / (item.id + ".md");
    md += fmt::format("| {} | {} |\n", Cell(item.title), ItemStatus(item, summary, section));
    if (fs::exists(section)) sections_md += ReadText(section);
  }
  return md + "\n" + sections_md;
}

}  // namespace
ReproduceSummary Reproduce(const Study& study, const ReproduceOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  CheckOnlyItem(study, options.only);
  const auto start = Clock::now();
  const Context c = MakeContext(study, options);
  const fs::path study_out = fs::absolute(options.out) / study.name;
  fs::create_directories(study_out);
  ReproduceSummary summary;
  RunItems(study, options, c, study_out, &summary);
  summary.seconds = Seconds(start);
  summary.readme = study_out / "README.md";
  io::WriteFileAtomic(summary.readme, ReadmeMarkdown(study, options, summary, study_out));
  return summary;
}

}  // namespace dynid::reproduce
