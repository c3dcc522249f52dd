#include "dynid/physics/physics_options.h"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "dynid/core/error.h"
#include "dynid/core/read_file.h"

namespace dynid::physics {
namespace {

bool HasJoint(const std::string& pattern) { return pattern.find("{joint}") != std::string::npos; }

}  // namespace

bool PhysicsOptions::IsValid(std::string* error) const {
  auto fail = [error](std::string message) {
    if (error != nullptr) *error = std::move(message);
    return false;
  };
  if (urdf_text.empty()) return fail("physics: no URDF (urdf)");
  if (base.empty() || tip.empty()) return fail("physics: base and tip links must be named");
  if (!parameters.empty() && parameters_text.empty()) {
    return fail("physics: parameter file '" + parameters + "' not loaded");
  }
  for (const auto& [key, pattern] : {std::pair<const char*, const std::string*>{"q", &q},
                                     {"qd", &qd},
                                     {"tau", &tau},
                                     {"column", &column}}) {
    if (!HasJoint(*pattern)) {
      return fail(fmt::format("column pattern '{}' has no {{joint}} (physics {})", *pattern, key));
    }
  }
  if (!qdd.empty() && !HasJoint(qdd)) {
    return fail(fmt::format("column pattern '{}' has no {{joint}} (physics qdd)", qdd));
  }
  if (!(filter_hz >= 0.0)) return fail(fmt::format("physics: filter_hz = {} < 0", filter_hz));
  if (!(dt >= 0.0) || !std::isfinite(dt)) {
    return fail(fmt::format("physics: dt = {} must be finite and >= 0", dt));
  }
  if (!std::isfinite(kinematics_delay)) {
    return fail(fmt::format("physics: kinematics_delay = {} must be finite", kinematics_delay));
  }
  if (!qdd.empty() && filter_hz > 0.0) {
    return fail("physics: filter_hz applies to estimated q̈; with qdd columns leave it 0");
  }
  return true;
}

nlohmann::json PhysicsOptions::ToJson() const {
  return {
      {"urdf", urdf}, {"base", base}, {"tip", tip},       {"parameters", parameters},
      {"q", q},       {"qd", qd},     {"qdd", qdd},       {"filter_hz", filter_hz},
      {"dt", dt},     {"tau", tau},   {"column", column}, {"kinematics_delay", kinematics_delay}};
}

PhysicsOptions PhysicsOptions::FromJson(const nlohmann::json& j, const std::string& where) {
  PhysicsOptions o;
  try {
    o.urdf = j.at("urdf").get<std::string>();
    o.base = j.at("base").get<std::string>();
    o.tip = j.at("tip").get<std::string>();
    o.parameters = j.at("parameters").get<std::string>();
    o.q = j.at("q").get<std::string>();
    o.qd = j.at("qd").get<std::string>();
    o.qdd = j.at("qdd").get<std::string>();
    o.tau = j.value("tau", o.tau);
    o.filter_hz = j.at("filter_hz").get<double>();
    o.dt = j.at("dt").get<double>();
    o.column = j.at("column").get<std::string>();
    o.kinematics_delay = j.value("kinematics_delay", 0.0);  // models before it: none
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: damaged physics description ({})", where, e.what()));
  }
  return o;
}

PhysicsOptions LoadPhysicsFiles(PhysicsOptions o) {
  if (o.urdf.empty()) throw Error("physics: no URDF (urdf)");
  o.urdf_text = ReadFileText(o.urdf, "URDF file");
  if (o.urdf_text.empty()) throw Error(o.urdf + ": the URDF file is empty");
  if (!o.parameters.empty()) {
    o.parameters_text = ReadFileText(o.parameters, "parameter file");
    if (o.parameters_text.empty()) throw Error(o.parameters + ": the parameter file is empty");
  }
  return o;
}

}  // namespace dynid::physics
