// Shared pieces of the simulators (`dynid simulate`): the seeded random source, configuration
// keys that document themselves, recording output (text and HDF5, written atomically) with the
// true parameters beside it (truth.json), and progress reporting.
#ifndef DYNID_SIM_COMMON_H_
#define DYNID_SIM_COMMON_H_

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "dynid/data/trajectory.h"

namespace dynid::io {
class Config;
}

namespace dynid::sim {

// Deterministic random numbers: std::mt19937_64 (its output is fixed by the C++ standard) turned
// into doubles by the top 53 bits and into normals by Box–Muller, so a seed gives the same
// numbers with every standard library (std::normal_distribution's algorithm is left to each).
class Random {
 public:
  explicit Random(std::uint64_t seed) : rng_(seed) {}
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal (Box–Muller; both values of a pair are used).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = Uniform();
    while (u <= 0.0) u = Uniform();
    const double v = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u));
    spare_ = r * std::sin(2.0 * std::numbers::pi * v);
    has_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * v);
  }
  double Normal(double sigma) { return sigma * Normal(); }
  // A seed for an independent stream (e.g. one per recording).
  std::uint64_t Fork() { return rng_(); }

 private:
  std::mt19937_64 rng_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// Quantises x to the nearest multiple of `step` (step 0: unchanged).
inline double Quantize(double x, double step) {
  return step > 0.0 ? step * std::nearbyint(x / step) + 0.0 : x;  // + 0.0: no −0
}

// One configuration key of a simulator, for --help and docs/simulate.md.
struct KeyDoc {
  std::string key;
  std::string value;  // the default, as TOML
  std::string help;
};

// Reads the keys of a simulator from a configuration and records each key with its default and
// description (with config == nullptr only the documentation is collected, for --help). Values
// are checked as they are read; errors are one line "<file>: key '<key>' ...".
class Keys {
 public:
  Keys(io::Config* config, std::vector<KeyDoc>* docs) : config_(config), docs_(docs) {}
  bool reading() const { return config_ != nullptr; }
  const std::string& source() const;
  // Whether the configuration sets `key` (false when documenting).
  bool Has(const std::string& key) const;

  // Each reads `key` into *value (which holds the default). Bounds are inclusive.
  void Double(const std::string& key, double* value, const std::string& help, double lo = -HUGE_VAL,
              double hi = HUGE_VAL);
  void Positive(const std::string& key, double* value, const std::string& help);
  void Int(const std::string& key, int* value, const std::string& help, int lo, int hi);
  void Seed(const std::string& key, std::uint64_t* value, const std::string& help);
  void Bool(const std::string& key, bool* value, const std::string& help);
  void String(const std::string& key, std::string* value, const std::string& help);
  void Choice(const std::string& key, std::string* value, const std::vector<std::string>& choices,
              const std::string& help);
  // The same for an enum: `names` pairs each value with its spelling (the choices, in order);
  // the key's string is parsed here, once, and *value holds the enum after.
  template <typename Enum>
  void Choice(const std::string& key, Enum* value,
              const std::vector<std::pair<std::string, Enum>>& names, const std::string& help) {
    std::string name;
    std::vector<std::string> choices;
    for (const auto& [spelling, e] : names) {
      choices.push_back(spelling);
      if (e == *value) name = spelling;
    }
    Choice(key, &name, choices, help);
    for (const auto& [spelling, e] : names) {
      if (spelling == name) *value = e;
    }
  }
  void Doubles(const std::string& key, std::vector<double>* value, const std::string& help,
               double lo = -HUGE_VAL, double hi = HUGE_VAL);
  void Path(const std::string& key, std::string* value, const std::string& help);
  // Throws "<file>: key '<key>' <message>".
  [[noreturn]] void Fail(const std::string& key, const std::string& message) const;

 private:
  void Document(const std::string& key, const std::string& value, const std::string& help);
  io::Config* config_;
  std::vector<KeyDoc>* docs_;
};

enum class OutputFormat { kCsv, kHdf5, kBoth };

struct OutputOptions {
  OutputFormat format = OutputFormat::kCsv;
  // Reads output.format ("csv" | "h5" | "both").
  void Bind(Keys* keys);
};

// Writes the recordings under `dir`: text files `<dir>/<name>.csv` (one per trajectory) and/or
// one HDF5 file `<dir>/<h5_name>` with a group per trajectory; then `<dir>/truth.json`. Every file
// is written atomically. Returns the files written.
std::vector<std::string> WriteRecordings(const data::Dataset& dataset, const std::string& dir,
                                         const std::string& h5_name, const OutputOptions& options,
                                         const nlohmann::json& truth);

// Progress of a long run: fraction done in [0, 1] and a short label.
using ProgressCallback = std::function<void(double fraction, const std::string& label)>;

// A trajectory from named columns (all the same length).
data::Trajectory MakeTrajectory(const std::string& name, double dt,
                                const std::vector<std::string>& columns,
                                const Eigen::MatrixXd& values);

}  // namespace dynid::sim

#endif  // DYNID_SIM_COMMON_H_
