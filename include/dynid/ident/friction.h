// Joint friction models (algorithms.md section 6): Coulomb–viscous and Stribeck, with the sign
// of the velocity taken exactly, with a dead band, or smoothed by tanh(q̇/ε). Samples with q̇ ≈ 0
// dominate Coulomb errors, which is why the dead band and the smoothing exist.
#ifndef DYNID_IDENT_FRICTION_H_
#define DYNID_IDENT_FRICTION_H_

#include <cmath>
#include <string>

namespace dynid::ident {

enum class FrictionKind {
  kCoulombViscous,  // τ_f = f_c sgn(q̇) + f_v q̇
  kStribeck,        // τ_f = [f_c + (f_s − f_c) e^{−|q̇/v_s|^δ}] sgn(q̇) + f_v q̇
};

// Every kind, in the order of docs/identification.md: the one list of the names
// ("coulomb_viscous" / "stribeck") a configuration may give.
inline constexpr FrictionKind kAllFrictionKinds[] = {FrictionKind::kCoulombViscous,
                                                     FrictionKind::kStribeck};
const char* FrictionKindToString(FrictionKind kind);
// Returns false (and leaves *kind) for an unknown name.
bool StringToFrictionKind(const std::string& name, FrictionKind* kind);

enum class SignMode {
  kExact,     // sgn(q̇), sgn(0) = 0
  kDeadBand,  // 0 for |q̇| ≤ ε, else sgn(q̇)
  kTanh,      // tanh(q̇/ε)
};

// "exact" / "dead_band" / "tanh".
inline constexpr SignMode kAllSignModes[] = {SignMode::kExact, SignMode::kDeadBand,
                                             SignMode::kTanh};
const char* SignModeToString(SignMode mode);
bool StringToSignMode(const std::string& name, SignMode* mode);

struct SignOptions {
  SignMode mode = SignMode::kExact;
  // Dead-band half width or tanh velocity scale [rad/s]; unused by kExact.
  double epsilon = 1e-3;

  bool IsValid(std::string* error) const;
};

// The velocity sign as the options define it. Velocities are data, never parameters, so this
// is a plain double function.
inline double Sign(double qd, const SignOptions& options) {
  switch (options.mode) {
    case SignMode::kDeadBand:
      if (std::abs(qd) <= options.epsilon) return 0.0;
      break;
    case SignMode::kTanh:
      return std::tanh(qd / options.epsilon);
    case SignMode::kExact:
      break;
  }
  return qd > 0.0 ? 1.0 : (qd < 0.0 ? -1.0 : 0.0);
}

// Stribeck decay e^{−|q̇/v_s|^δ}; 1 at q̇ = 0.
inline double StribeckDecay(double qd, double v_s, double delta) {
  const double u = std::abs(qd) / v_s;
  return u == 0.0 ? 1.0 : std::exp(-std::pow(u, delta));
}

}  // namespace dynid::ident

#endif  // DYNID_IDENT_FRICTION_H_
