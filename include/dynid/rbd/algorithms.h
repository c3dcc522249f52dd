// Rigid-body algorithms on a serial chain, Pinocchio style: algorithm(model, data, q, ...)
// reads the immutable model, writes its results into the preallocated workspace `data` and
// returns a reference to them (valid until the next call that writes the same member).
// Templated on the scalar: the same code runs on double and on ceres::Jet.
//
// Dimensions: q, qd, qdd, tau have model.nq() entries; a wrong size throws dynid::Error
// ("q has 6 entries, the model has 7 joints"). Equation of motion:
//   τ = M(q) q̈ + C(q, q̇) q̇ + g(q).
#ifndef DYNID_RBD_ALGORITHMS_H_
#define DYNID_RBD_ALGORITHMS_H_

#include "dynid/rbd/eigen.h"

#include <type_traits>

#include "dynid/rbd/data.h"
#include "dynid/rbd/model.h"
#include "dynid/rbd/spatial.h"

namespace dynid::rbd {

// Vector arguments. std::type_identity_t keeps them out of template deduction: Scalar comes from
// the model, and any contiguous vector expression of that scalar binds without a copy.
template <typename Scalar>
using ConstVectorRef = Eigen::Ref<const VectorXT<std::type_identity_t<Scalar>>>;
template <typename Scalar>
using MatrixRef = Eigen::Ref<MatrixXT<std::type_identity_t<Scalar>>>;

// Recursive Newton–Euler inverse dynamics (Featherstone 2008, Table 5.1): τ (dim nq) into
// data.tau. Gravity enters as the base acceleration a_0 = −a_g.
//   \param[in] q   joint positions (dim model.nq())
//   \param[in] qd  joint velocities (dim model.nv())
//   \param[in] qdd joint accelerations (dim model.nv())
template <typename Scalar>
const VectorXT<Scalar>& Rnea(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                             const ConstVectorRef<Scalar>& q, const ConstVectorRef<Scalar>& qd,
                             const ConstVectorRef<Scalar>& qdd);

// The joint-space mass matrix M(q) (nq × nq, both triangles) into data.M, by the composite
// rigid-body algorithm (Featherstone 2008, Table 6.2).
template <typename Scalar>
const MatrixXT<Scalar>& MassMatrix(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                   const ConstVectorRef<Scalar>& q);

// g(q) = ∂U/∂q (dim nq) into data.g: RNEA with q̇ = q̈ = 0.
template <typename Scalar>
const VectorXT<Scalar>& GravityTorque(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                      const ConstVectorRef<Scalar>& q);

// C(q, q̇) q̇ + g(q) (dim nq) into data.nle: RNEA with q̈ = 0.
template <typename Scalar>
const VectorXT<Scalar>& NonLinearEffects(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                         const ConstVectorRef<Scalar>& q,
                                         const ConstVectorRef<Scalar>& qd);

// The Coriolis/centrifugal matrix C(q, q̇) (nq × nq) into data.C: the Christoffel-consistent
// factorisation, C_ij = Σ_k Γ_ijk q̇_k with Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i),
// so Ṁ = C + Cᵀ (Ṁ − 2C is skew-symmetric), as the momentum observer's Cᵀq̇ requires.
// Column j is a Newton–Euler pass with reference velocity e_j and the body-level factor
// B(v) v_r = ½[v ×* I v_r + v_r ×* I v − I (v × v_r)] (Echeandía & Wensing, "Numerical methods
// to compute the Coriolis matrix and Christoffel symbols for rigid-body systems", J. Comput.
// Nonlinear Dyn. 2021; Niemeyer & Slotine 1991). O(nq²). Gravity is not included.
template <typename Scalar>
const MatrixXT<Scalar>& CoriolisMatrix(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                       const ConstVectorRef<Scalar>& q,
                                       const ConstVectorRef<Scalar>& qd);

// Poses of every body (data.oMi) and of the tip frame (data.oMtip, returned) in the base frame.
template <typename Scalar>
const PoseTpl<Scalar>& ForwardKinematics(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                         const ConstVectorRef<Scalar>& q);

// q̈ = M⁻¹ (τ − C q̇ − g) (dim nq) into data.qdd, with M factorised by LDLT (data.ldlt);
// for simulation. Writes data.M and data.nle as well.
template <typename Scalar>
const VectorXT<Scalar>& ForwardDynamics(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                                        const ConstVectorRef<Scalar>& q,
                                        const ConstVectorRef<Scalar>& qd,
                                        const ConstVectorRef<Scalar>& tau);

// U(q) = −Σ_i m_i a_gᵀ c_i (c_i the COM of body i in the base frame; zero at the base origin).
// Writes data.oMi.
template <typename Scalar>
Scalar PotentialEnergy(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                       const ConstVectorRef<Scalar>& q);

// T = ½ q̇ᵀ M(q) q̇. Writes data.M.
template <typename Scalar>
Scalar KineticEnergy(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                     const ConstVectorRef<Scalar>& q, const ConstVectorRef<Scalar>& qd);

namespace internal {
// data.X[i] = ^iX_{λ(i)}(q_i) for every body.
template <typename Scalar>
void UpdateJointTransforms(const ModelTpl<Scalar>& model, DataTpl<Scalar>& data,
                           const ConstVectorRef<Scalar>& q);
}  // namespace internal

}  // namespace dynid::rbd

#include "dynid/rbd/algorithms-inl.h"

#endif  // DYNID_RBD_ALGORITHMS_H_
