// Reads the JSON that `dynid export --format json` writes (docs/export.md) into a ModelData.
// Header-only (nlohmann-json), so a program that only runs models needs no dynid library;
// loading is not real-time work: construct the runtime model once, then step it.
#ifndef DYNID_RUNTIME_JSON_H_
#define DYNID_RUNTIME_JSON_H_

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "dynid/core/error.h"
#include "dynid/runtime/model_data.h"

namespace dynid::runtime {
namespace internal {

// Errors name the source and the key: "<where>: layers[0].W: row 3 has 13 values, expected 14".
class JsonReader {
 public:
  explicit JsonReader(std::string where) : where_(std::move(where)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw Error(where_ + ": " + key + ": " + what);
  }
  const nlohmann::json& At(const nlohmann::json& j, const char* key,
                           const std::string& path) const {
    if (!j.is_object() || !j.contains(key)) Fail(path + key, "missing");
    return j.at(key);
  }
  template <typename T>
  T Get(const nlohmann::json& j, const char* key, const std::string& path) const {
    const nlohmann::json& v = At(j, key, path);
    try {
      return v.get<T>();
    } catch (const nlohmann::json::exception&) {
      Fail(path + key, "has the wrong type");
    }
  }
  // A name of E (model_data.h's tables), parsed here once: the rest of the runtime compares
  // enums. Another name fails with the allowed ones: "kind: is 'cnn', expected one of: ...".
  template <typename E>
  E Enum(const nlohmann::json& j, const char* key, const std::string& path) const {
    const auto name = Get<std::string>(j, key, path);
    E value{};
    if (!FromName(name, &value)) {
      Fail(path + key, "is '" + name + "', expected one of: " + AllowedNames<E>());
    }
    return value;
  }
  std::vector<double> Vector(const nlohmann::json& j, const std::string& key) const {
    if (!j.is_array()) Fail(key, "is not an array");
    std::vector<double> v;
    v.reserve(j.size());
    for (const auto& x : j) {
      if (!x.is_number()) Fail(key, "holds a value that is not a number");
      v.push_back(x.get<double>());
    }
    return v;
  }
  // Rows of equal length → column-major Matrix.
  Matrix Rows(const nlohmann::json& j, const std::string& key) const {
    if (!j.is_array()) Fail(key, "is not an array of rows");
    Matrix m;
    m.rows = static_cast<int>(j.size());
    m.cols = m.rows > 0 && j[0].is_array() ? static_cast<int>(j[0].size()) : 0;
    m.data.assign(static_cast<std::size_t>(m.rows) * static_cast<std::size_t>(m.cols), 0.0);
    for (int r = 0; r < m.rows; ++r) {
      const std::vector<double> row = Vector(j[static_cast<std::size_t>(r)], key);
      if (static_cast<int>(row.size()) != m.cols) {
        Fail(key, "row " + std::to_string(r) + " has " + std::to_string(row.size()) +
                      " values, expected " + std::to_string(m.cols));
      }
      for (int c = 0; c < m.cols; ++c) {
        m.data[static_cast<std::size_t>(c) * static_cast<std::size_t>(m.rows) +
               static_cast<std::size_t>(r)] = row[static_cast<std::size_t>(c)];
      }
    }
    return m;
  }
  Scaling ReadScaling(const nlohmann::json& j, const std::string& path) const {
    Scaling s;
    s.kind = Enum<ScalingKind>(j, "kind", path);
    if (s.kind != ScalingKind::kNone) {
      s.offset = Vector(At(j, "offset", path), path + "offset");
      s.scale = Vector(At(j, "scale", path), path + "scale");
    }
    return s;
  }

 private:
  std::string where_;
};

}  // namespace internal

// Parses and validates (ModelData::IsValid) one exported model; throws dynid::Error with one
// line naming `where` and the key.
inline ModelData ParseModelJson(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  const internal::JsonReader r(where);
  if (!j.is_object() || !j.contains("format") || j["format"] != kJsonFormat) {
    r.Fail("format", std::string("missing or not '") + kJsonFormat + "'");
  }
  ModelData d;
  d.format_version = r.Get<int>(j, "format_version", "");
  if (d.format_version > kFormatVersion) {
    r.Fail("format_version", std::to_string(d.format_version) + " is newer than this reader (" +
                                 std::to_string(kFormatVersion) + ")");
  }
  d.kind = r.Enum<ModelKind>(j, "kind", "");
  d.configuration = r.Enum<Configuration>(j, "configuration", "");
  d.num_inputs = r.Get<int>(j, "num_inputs", "");
  d.num_outputs = r.Get<int>(j, "num_outputs", "");
  const nlohmann::json& w = r.At(j, "window", "");
  d.past = r.Get<int>(w, "past", "window.");
  d.future = r.Get<int>(w, "future", "window.");
  d.target_offset = r.Get<int>(w, "target_offset", "window.");
  const nlohmann::json& c = r.At(j, "columns", "");
  d.input_columns = r.Get<std::vector<std::string>>(c, "inputs", "columns.");
  d.output_columns = r.Get<std::vector<std::string>>(c, "outputs", "columns.");
  const nlohmann::json& n = r.At(j, "normalization", "");
  d.input_scaling = r.ReadScaling(r.At(n, "inputs", "normalization."), "normalization.inputs.");
  d.output_scaling = r.ReadScaling(r.At(n, "outputs", "normalization."), "normalization.outputs.");
  d.rbd_inputs = r.Get<std::vector<int>>(j, "rbd_inputs", "");
  const nlohmann::json& layers = r.At(j, "layers", "");
  if (!layers.is_array()) r.Fail("layers", "is not an array");
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const std::string p = "layers[" + std::to_string(i) + "].";
    const nlohmann::json& lj = layers[i];
    Layer l;
    l.name = r.Get<std::string>(lj, "name", p);
    l.type = r.Enum<LayerType>(lj, "type", p);
    l.inputs = r.Get<int>(lj, "inputs", p);
    l.units = r.Get<int>(lj, "units", p);
    l.reverse = r.Get<bool>(lj, "reverse", p);
    l.activation = r.Enum<Activation>(lj, "activation", p);
    l.leaky_slope = r.Get<double>(lj, "leaky_slope", p);
    l.W = r.Rows(r.At(lj, "W", p), p + "W");
    const std::vector<double> b = r.Vector(r.At(lj, "b", p), p + "b");
    l.b.rows = static_cast<int>(b.size());
    l.b.cols = 1;
    l.b.data = b;
    if (lj.contains("U")) l.U = r.Rows(lj["U"], p + "U");
    d.layers.push_back(std::move(l));
  }
  if (j.contains("stability") && j["stability"].is_array()) {
    for (const auto& s : j["stability"]) {
      d.stability.push_back({r.Get<std::string>(s, "layer", "stability."),
                             r.Get<double>(s, "nu_iss", "stability."),
                             r.Get<double>(s, "nu_diss", "stability.")});
    }
  }
  if (j.contains("provenance")) d.provenance_json = j["provenance"].dump();
  if (j.contains("dynid_version") && j["dynid_version"].is_string()) {
    d.dynid_version = j["dynid_version"].get<std::string>();
  }
  std::string error;
  if (!d.IsValid(&error)) throw Error(where + ": " + error);
  return d;
}

inline ModelData ReadModelJson(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return ParseModelJson(s.str(), path.string());
}

}  // namespace dynid::runtime

#endif  // DYNID_RUNTIME_JSON_H_
