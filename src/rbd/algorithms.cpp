#include "dynid/rbd/algorithms.h"

namespace dynid::rbd {

// The double instantiations, declared extern in algorithms-inl.h so that users compile them
// once; other scalars (ceres::Jet, dynid's autodiff) instantiate from the header.
template const VectorXT<double>& Rnea<double>(const Model&, Data&, const ConstVectorRef<double>&,
                                              const ConstVectorRef<double>&,
                                              const ConstVectorRef<double>&);
template const MatrixXT<double>& MassMatrix<double>(const Model&, Data&,
                                                    const ConstVectorRef<double>&);
template const VectorXT<double>& GravityTorque<double>(const Model&, Data&,
                                                       const ConstVectorRef<double>&);
template const VectorXT<double>& NonLinearEffects<double>(const Model&, Data&,
                                                          const ConstVectorRef<double>&,
                                                          const ConstVectorRef<double>&);
template const MatrixXT<double>& CoriolisMatrix<double>(const Model&, Data&,
                                                        const ConstVectorRef<double>&,
                                                        const ConstVectorRef<double>&);
template const PoseTpl<double>& ForwardKinematics<double>(const Model&, Data&,
                                                          const ConstVectorRef<double>&);
template const VectorXT<double>& ForwardDynamics<double>(const Model&, Data&,
                                                         const ConstVectorRef<double>&,
                                                         const ConstVectorRef<double>&,
                                                         const ConstVectorRef<double>&);
template double PotentialEnergy<double>(const Model&, Data&, const ConstVectorRef<double>&);
template double KineticEnergy<double>(const Model&, Data&, const ConstVectorRef<double>&,
                                      const ConstVectorRef<double>&);

}  // namespace dynid::rbd
