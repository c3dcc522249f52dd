#include "dynid/ident/friction.h"

#include <fmt/format.h>

#include "dynid/core/enum_names.h"

namespace dynid::ident {

const char* FrictionKindToString(FrictionKind kind) {
  switch (kind) {
    case FrictionKind::kCoulombViscous:
      return "coulomb_viscous";
    case FrictionKind::kStribeck:
      return "stribeck";
  }
  return "unknown";
}

bool StringToFrictionKind(const std::string& name, FrictionKind* kind) {
  return FromName(name, kAllFrictionKinds, FrictionKindToString, kind);
}

const char* SignModeToString(SignMode mode) {
  switch (mode) {
    case SignMode::kExact:
      return "exact";
    case SignMode::kDeadBand:
      return "dead_band";
    case SignMode::kTanh:
      return "tanh";
  }
  return "unknown";
}

bool StringToSignMode(const std::string& name, SignMode* mode) {
  return FromName(name, kAllSignModes, SignModeToString, mode);
}

bool SignOptions::IsValid(std::string* error) const {
  if (mode != SignMode::kExact && !(epsilon > 0.0 && std::isfinite(epsilon))) {
    *error = fmt::format("sign epsilon must be positive and finite, got {}", epsilon);
    return false;
  }
  return true;
}

}  // namespace dynid::ident
