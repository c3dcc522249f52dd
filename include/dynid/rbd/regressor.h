// The dynamics are linear in the parameters: τ = Y(q, q̇, q̈) π. The inertial part has 10
// parameters per body in Pinocchio's order, about the body origin, in the body frame:
//   [m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]
// (Atkeson, An & Hollerbach 1986; Khalil & Dombre 2002, ch. 14). Optional columns follow, per
// joint in chain order: Coulomb sgn(q̇), viscous q̇, offset 1, Stribeck sgn(q̇) e^{−|q̇/v_s|^δ}
// (v_s, δ fixed, so the model stays linear), then a linear spring q for selected joints (the
// passive spring of Baxter's s1). Parameter names are "<joint>.<suffix>": "left_s0.m",
// "left_s0.mc_x", ..., "left_s0.fc", "left_s0.fv", "left_s0.offset", "left_s0.fs", "left_s1.k".
#ifndef DYNID_RBD_REGRESSOR_H_
#define DYNID_RBD_REGRESSOR_H_

#include "dynid/rbd/eigen.h"

#include <string>
#include <utility>
#include <vector>

#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"
#include "dynid/rbd/model.h"

namespace dynid::rbd {

// Suffixes of the 10 inertial parameters of a body, in regressor order.
inline constexpr const char* kInertialParameterSuffixes[10] = {
    "m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz"};

// Which columns follow the 10 nq inertial ones.
struct RegressorOptions {
  bool coulomb = false;  // sgn(q̇_j), parameter "<joint>.fc" [Nm]
  bool viscous = false;  // q̇_j, "<joint>.fv" [Nm s/rad]
  bool offset = false;   // 1, "<joint>.offset" [Nm]
  bool stribeck = false;  // sgn(q̇_j) e^{−|q̇_j/v_s|^δ}, "<joint>.fs" (= f_s − f_c with coulomb)
  double stribeck_velocity = 0.01;  // v_s [rad/s] (> 0)
  double stribeck_exponent = 2.0;   // δ (> 0)
  // Joints with a linear spring column q_j, "<joint>.k" [Nm/rad]; its rest position is absorbed
  // by the offset column when that is on.
  std::vector<std::string> spring_joints;

  bool IsValid(std::string* error) const;
};

// The column layout of the full regressor for one model: names, counts, lookups.
class RegressorLayout {
 public:
  // Throws dynid::Error on invalid options or a spring joint that is not in `joint_names`.
  RegressorLayout(std::vector<std::string> joint_names, RegressorOptions options);
  template <typename Scalar>
  explicit RegressorLayout(const ModelTpl<Scalar>& model, RegressorOptions options = {})
      : RegressorLayout(model.JointNames(), std::move(options)) {}

  int num_joints() const { return static_cast<int>(joint_names_.size()); }
  int num_inertial() const { return 10 * num_joints(); }
  // Friction columns per joint (0 to 4), at num_inertial() + joint * this + k.
  int friction_columns_per_joint() const { return friction_per_joint_; }
  int num_parameters() const { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& names() const { return names_; }
  const RegressorOptions& options() const { return options_; }
  // Joint index of each spring column, in column order (the last ones).
  const std::vector<int>& spring_joints() const { return spring_joints_; }
  // Column of the parameter called `name`, or −1.
  int Find(const std::string& name) const;

 private:
  std::vector<std::string> joint_names_;
  RegressorOptions options_;
  int friction_per_joint_ = 0;
  std::vector<int> spring_joints_;
  std::vector<std::string> names_;
};

// The inertial regressor Y (nq × 10 nq) into data.Y, with τ = Y π for
// π = model.InertialParameters() (gravity included). Y is block upper-triangular: torque j
// depends on bodies i ≥ j only.
template <typename Scalar>
const MatrixXT<Scalar>& InertialRegressor(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                          const ConstVectorRef<Scalar>& q,
                                          const ConstVectorRef<Scalar>& qd,
                                          const ConstVectorRef<Scalar>& qdd);

// The full regressor (nq × layout.num_parameters()) into Y: inertial columns, then friction and
// spring columns. Y may be a block of a larger matrix (a stacked regressor); allocates nothing.
// Throws dynid::Error if Y or the layout do not fit the model.
template <typename Scalar>
void Regressor(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data, const RegressorLayout& layout,
               const ConstVectorRef<Scalar>& q, const ConstVectorRef<Scalar>& qd,
               const ConstVectorRef<Scalar>& qdd, MatrixRef<Scalar> Y);

// The body regressor A(v, a) (6 × 10) with I a + v ×* I v = A π_body (Featherstone notation,
// v and a in body coordinates).
template <typename Scalar>
Eigen::Matrix<Scalar, 6, 10> BodyRegressor(const Vector6T<Scalar>& v, const Vector6T<Scalar>& a);

// The full parameter vector of a model (dim layout.num_parameters()): its inertial parameters,
// then zeros for friction and springs.
Eigen::VectorXd DefaultParameters(const Model& model, const RegressorLayout& layout);

// `defaults` with the named entries replaced. Throws dynid::Error "<source>: unknown parameter
// 'x' (the model's are like 'left_s0.m')" for a name not in the layout, or on a repeated name.
Eigen::VectorXd ParametersFromNames(const RegressorLayout& layout, const Eigen::VectorXd& defaults,
                                    const std::vector<std::pair<std::string, double>>& values,
                                    const std::string& source);

}  // namespace dynid::rbd

#include "dynid/rbd/regressor-inl.h"

#endif  // DYNID_RBD_REGRESSOR_H_
