#include "dynid/rbd/regressor.h"

#include <fmt/format.h>

#include <set>
#include <string>
#include <utility>

#include "dynid/core/error.h"

namespace dynid::rbd {

bool RegressorOptions::IsValid(std::string* error) const {
  if (stribeck && !(stribeck_velocity > 0.0 && stribeck_exponent > 0.0)) {
    if (error != nullptr) *error = "stribeck_velocity and stribeck_exponent must be positive";
    return false;
  }
  return true;
}

RegressorLayout::RegressorLayout(std::vector<std::string> joint_names, RegressorOptions options)
    : joint_names_(std::move(joint_names)), options_(std::move(options)) {
  std::string error;
  if (!options_.IsValid(&error)) throw Error("RegressorOptions: " + error);
  friction_per_joint_ = static_cast<int>(options_.coulomb) + static_cast<int>(options_.viscous) +
                        static_cast<int>(options_.offset) + static_cast<int>(options_.stribeck);
  for (const auto& joint : joint_names_) {
    for (const char* suffix : kInertialParameterSuffixes) names_.push_back(joint + "." + suffix);
  }
  for (const auto& joint : joint_names_) {
    if (options_.coulomb) names_.push_back(joint + ".fc");
    if (options_.viscous) names_.push_back(joint + ".fv");
    if (options_.offset) names_.push_back(joint + ".offset");
    if (options_.stribeck) names_.push_back(joint + ".fs");
  }
  std::set<std::string> springs(options_.spring_joints.begin(), options_.spring_joints.end());
  for (const auto& spring : springs) {
    bool found = false;
    for (const auto& joint : joint_names_) found = found || joint == spring;
    if (!found) throw Error("RegressorOptions: spring joint '" + spring + "' is not in the model");
  }
  for (size_t j = 0; j < joint_names_.size(); ++j) {
    if (!springs.contains(joint_names_[j])) continue;
    spring_joints_.push_back(static_cast<int>(j));
    names_.push_back(joint_names_[j] + ".k");
  }
}

int RegressorLayout::Find(const std::string& name) const {
  for (size_t k = 0; k < names_.size(); ++k) {
    if (names_[k] == name) return static_cast<int>(k);
  }
  return -1;
}

Eigen::VectorXd DefaultParameters(const Model& model, const RegressorLayout& layout) {
  if (layout.num_joints() != model.nq()) {
    throw Error("regressor layout has " + std::to_string(layout.num_joints()) +
                " joints, the model has " + std::to_string(model.nq()) + " joints");
  }
  Eigen::VectorXd pi = Eigen::VectorXd::Zero(layout.num_parameters());
  pi.head(layout.num_inertial()) = model.InertialParameters();
  return pi;
}

Eigen::VectorXd ParametersFromNames(const RegressorLayout& layout, const Eigen::VectorXd& defaults,
                                    const std::vector<std::pair<std::string, double>>& values,
                                    const std::string& source) {
  if (defaults.size() != layout.num_parameters()) {
    throw Error(source + ": default parameter vector has " + std::to_string(defaults.size()) +
                " entries, the layout has " + std::to_string(layout.num_parameters()));
  }
  Eigen::VectorXd pi = defaults;
  std::set<std::string> seen;
  for (const auto& [name, value] : values) {
    const int k = layout.Find(name);
    if (k < 0) {
      throw Error(fmt::format("{}: unknown parameter '{}' (the model's are like '{}')", source,
                              name, layout.names().front()));
    }
    if (!seen.insert(name).second) {
      throw Error(fmt::format("{}: parameter '{}' given twice", source, name));
    }
    pi[k] = value;
  }
  return pi;
}

template const MatrixXT<double>& InertialRegressor<double>(const Model&, Data&,
                                                           const ConstVectorRef<double>&,
                                                           const ConstVectorRef<double>&,
                                                           const ConstVectorRef<double>&);
template void Regressor<double>(const Model&, Data&, const RegressorLayout&,
                                const ConstVectorRef<double>&, const ConstVectorRef<double>&,
                                const ConstVectorRef<double>&, MatrixRef<double>);

}  // namespace dynid::rbd
