#include "dynid/rbd/parameter_file.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/core/read_file.h"

namespace dynid::rbd {

ParameterFile ParseParameterFile(const std::string& text, const std::string& source) {
  nlohmann::ordered_json root;
  try {
    root = nlohmann::ordered_json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not a parameter file ({})", source, e.what()));
  }
  if (!root.is_object() || !root.contains("parameters") || !root["parameters"].is_object()) {
    throw Error(source + ": not a parameter file (no \"parameters\" object; docs/rbd.md)");
  }
  ParameterFile file;
  file.source = source;
  for (const char* key : {"stribeck_velocity", "stribeck_exponent"}) {
    if (!root.contains(key)) continue;
    if (!root[key].is_number())
      throw Error(fmt::format("{}: \"{}\" must be a number", source, key));
    (std::string_view(key) == "stribeck_velocity" ? file.stribeck_velocity
                                                  : file.stribeck_exponent) =
        root[key].get<double>();
  }
  for (const auto& [name, entry] : root["parameters"].items()) {
    if (!entry.is_object() || !entry.contains("value") || !entry["value"].is_number()) {
      throw Error(fmt::format("{}: parameter '{}' has no numeric \"value\"", source, name));
    }
    const double v = entry["value"].get<double>();
    if (!std::isfinite(v))
      throw Error(fmt::format("{}: parameter '{}' is not finite", source, name));
    file.values.emplace_back(name, v);
  }
  return file;
}

ParameterFile ReadParameterFile(const std::string& path) {
  return ParseParameterFile(ReadFileText(path, "parameter file"), path);
}

ParameterSet ParametersOnModel(const ParameterFile& file, const Model& model) {
  RegressorOptions options;
  options.coulomb = options.viscous = options.offset = options.stribeck = true;
  if (file.stribeck_velocity) options.stribeck_velocity = *file.stribeck_velocity;
  if (file.stribeck_exponent) options.stribeck_exponent = *file.stribeck_exponent;
  constexpr std::string_view kSpring = ".k";
  for (const auto& [name, value] : file.values) {
    if (name.size() <= kSpring.size() || !name.ends_with(kSpring)) continue;
    const std::string joint = name.substr(0, name.size() - kSpring.size());
    if (model.JointIndex(joint) < 0) {
      throw Error(
          fmt::format("{}: unknown parameter '{}' (no joint '{}')", file.source, name, joint));
    }
    options.spring_joints.push_back(joint);
  }
  RegressorLayout layout(model, options);
  Eigen::VectorXd pi =
      ParametersFromNames(layout, DefaultParameters(model, layout), file.values, file.source);
  return {std::move(layout), std::move(pi), static_cast<int>(file.values.size())};
}

}  // namespace dynid::rbd
