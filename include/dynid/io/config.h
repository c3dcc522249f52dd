// Strict TOML configuration files for dynid's commands (train, identify, excite).
// Keys are addressed with dots ("model.units"). Every key a command reads is marked as used;
// CheckAllUsed() then rejects keys nobody read, so a misspelt key is an error, not a silent
// default. `--set key=value` overrides are applied on top of the file: the value is parsed as
// a TOML value (1e-3, true, [64, 64], "text") and taken as a plain string when it is not one,
// so `--set data.dir=../shared/x` works without quotes.
#ifndef DYNID_IO_CONFIG_H_
#define DYNID_IO_CONFIG_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace dynid::io {

// One "key=value" override with where it came from: errors about the key name `origin`
// instead of the file, and a relative path in the value resolves against `directory`.
struct ConfigOverride {
  std::string assignment;           // "key=value"
  std::string origin;               // e.g. "--set 'a.b=1'" or "sweep.toml:12:3"
  std::filesystem::path directory;  // for relative paths; empty = the working directory
};

// `--set` arguments as overrides: origin "--set '<arg>'", paths relative to the working
// directory.
std::vector<ConfigOverride> CommandLineOverrides(const std::vector<std::string>& assignments);

// The TOML `text` without the dotted `key` (as toml++ writes it back), and in *value (may be
// null) the key's value as TOML ("" when absent). Two configurations that differ only in `key`
// give the same text. Throws dynid::Error naming `source` if the text does not parse.
std::string TomlWithout(std::string_view text, const std::string& key, const std::string& source,
                        std::string* value);

class Config {
 public:
  // Parses `path` and applies `overrides` ("key=value", from the command line). Errors name the
  // file, line and column.
  static Config FromFile(const std::filesystem::path& path,
                         const std::vector<std::string>& overrides = {});
  static Config FromFile(const std::filesystem::path& path,
                         const std::vector<ConfigOverride>& overrides);
  // As FromFile, for text held in memory; `source` names it in messages, relative paths
  // resolve against `directory`.
  static Config FromString(std::string_view text, const std::string& source,
                           const std::filesystem::path& directory,
                           const std::vector<std::string>& overrides = {});
  static Config FromString(std::string_view text, const std::string& source,
                           const std::filesystem::path& directory,
                           const std::vector<ConfigOverride>& overrides);

  Config(Config&& other) noexcept;
  Config& operator=(Config&& other) noexcept;
  ~Config();

  const std::string& source() const { return source_; }
  // Folder relative paths in the file are resolved against.
  const std::filesystem::path& directory() const { return directory_; }

  bool Has(std::string_view key) const;
  std::string GetString(std::string_view key, const std::string& fallback);
  std::string RequireString(std::string_view key);
  // A finite number (integers are accepted; inf and nan are refused, naming the key).
  double GetDouble(std::string_view key, double fallback);
  std::int64_t GetInt(std::string_view key, std::int64_t fallback);
  // As GetInt, refusing a value outside [lo, hi] with "<where>: key 'k' must be in [lo, hi],
  // found v" (<where> is file:line:column or the --set argument). The fallback is not checked.
  std::int64_t GetInt(std::string_view key, std::int64_t fallback, std::int64_t lo,
                      std::int64_t hi);
  bool GetBool(std::string_view key, bool fallback);
  // A string or an array of strings.
  std::vector<std::string> GetStrings(std::string_view key,
                                      const std::vector<std::string>& fallback);
  // An integer or an array of integers.
  std::vector<std::int64_t> GetInts(std::string_view key,
                                    const std::vector<std::int64_t>& fallback);
  // As GetInts, every element in [lo, hi].
  std::vector<std::int64_t> GetInts(std::string_view key, const std::vector<std::int64_t>& fallback,
                                    std::int64_t lo, std::int64_t hi);
  // A number or an array of numbers (integers are accepted).
  std::vector<double> GetDoubles(std::string_view key, const std::vector<double>& fallback);
  // A path value resolved against directory(), or against the working directory when it came
  // from an override (absolute paths are kept).
  std::filesystem::path GetPath(std::string_view key, const std::filesystem::path& fallback);
  // A string or an array of strings, each resolved as GetPath does.
  std::vector<std::filesystem::path> GetPaths(std::string_view key,
                                              const std::vector<std::filesystem::path>& fallback);
  // One of `choices`; the error lists them.
  std::string GetChoice(std::string_view key, const std::string& fallback,
                        const std::vector<std::string>& choices);

  // Throws dynid::Error "<source>: unknown key 'a.b' (known in [a]: x, y)" for the first key
  // that no getter asked for.
  void CheckAllUsed() const;
  // The whole configuration as TOML text after overrides (for provenance in outputs).
  std::string ToToml() const;
  // As ToToml, with every path value that GetPath has read replaced by the absolute path it
  // resolved to: a copy that runs the same from any folder (sweep run folders).
  std::string ToResolvedToml() const;
  // Where `key`'s value came from: the override's origin ("--set 'k=v'"), or the file with the
  // line and column of the value ("train.toml:12:8"), or the file alone for a missing key.
  std::string OriginOf(std::string_view key) const;

 private:
  std::filesystem::path PathBase(std::string_view key) const;
  Config() = default;
  const void* Find(std::string_view key) const;  // toml::node*
  [[noreturn]] void TypeError(std::string_view key, const char* expected) const;
  double Finite(std::string_view key, double v) const;
  void CheckRange(std::string_view key, std::int64_t v, std::int64_t lo, std::int64_t hi) const;

  std::string source_;
  std::filesystem::path directory_;
  struct Table;  // holds the toml::table
  std::unique_ptr<Table> table_;
  std::set<std::string> used_;
  std::map<std::string, ConfigOverride, std::less<>> overridden_;  // key → its override
  std::map<std::string, std::filesystem::path> resolved_paths_;    // GetPath results
  std::map<std::string, std::vector<std::filesystem::path>> resolved_path_lists_;  // GetPaths
};

}  // namespace dynid::io

#endif  // DYNID_IO_CONFIG_H_
