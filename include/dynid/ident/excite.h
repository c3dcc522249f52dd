// The `dynid excite` workflow as a library call: a TOML configuration (docs/identification.md)
// gives the Fourier series (harmonics, period), the joints and their limits, the model whose
// regressor is to be well conditioned, and the optimiser; RunExcite designs the trajectory and
// samples it at the output rate (columns t, q_<joint>, qd_<joint>, qdd_<joint>).
#ifndef DYNID_IDENT_EXCITE_H_
#define DYNID_IDENT_EXCITE_H_

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dynid/data/trajectory.h"
#include "dynid/ident/chain_identification.h"
#include "dynid/ident/excitation.h"
#include "dynid/ident/joint_module.h"
#include "dynid/plot/figure.h"

namespace dynid::ident {

struct ExciteConfig {
  std::string source;
  ExcitationOptions optimizer;  // [trajectory] harmonics, period; [optimizer] …
  double rate = 100.0;          // [trajectory] rate: output samples per second
  std::vector<std::string> joint_names;
  JointLimits limits;
  Eigen::VectorXd q_start;  // [trajectory] start; default the middle of each range
  // [model] kind = "single_joint": each joint an independent joint module (friction, offset);
  // the regressor is block diagonal.
  ModelKind kind = ModelKind::kSingleJoint;
  JointModuleOptions joint;
  // [model] kind = "chain": urdf, base, tip, coulomb, viscous, offset, spring_joints; the
  // regressor is the chain's base regressor (rbd). The joints and, unless [joints] gives them,
  // the position and velocity limits come from the URDF; [joints] qdd_max is required.
  std::shared_ptr<const ChainModel> chain;
  // [optimizer] coulomb_smoothing = ε [rad/s] (chain, formulation "linear"): the optimiser's
  // stages see tanh(q̇/ε) for sgn q̇ in the Coulomb columns (BaseRegressorJacobianFunction);
  // the criteria reported and compared are always those of the exact model. 0: exact.
  double coulomb_smoothing = 0.0;
  // [optimizer] polish_smoothing: the same for the polish run (polish_evaluations); default
  // coulomb_smoothing. Less smoothing there moves the smoothed optimum toward the exact one.
  double polish_smoothing = 0.0;
};

// Reads and checks the configuration. Throws dynid::Error naming the file, line and key for
// unknown keys, wrong types and bad values.
ExciteConfig LoadExciteConfig(const std::string& path);

struct ExciteResult {
  ExcitationSummary summary;
  data::Trajectory samples;  // t, q_<joint>…, qd_<joint>…, qdd_<joint>…
  std::string report;
};

// The regressor the optimiser conditions for the configured model.
RegressorFunction MakeExciteRegressor(const ExciteConfig& config);

// Two report lines: the smallest and the largest eigenvalue of the scaled information matrix
// and the three largest entries of their eigenvectors, named by `names` (base_<j> beyond).
std::string SpectrumReport(const InformationSpectrum& spectrum,
                           const std::vector<std::string>& names);

ExciteResult RunExcite(const ExciteConfig& config);

// The design as JSON (`dynid excite --json`): the criterion before and after optimisation, the
// series (period, ω_f, harmonics) and per joint its limits, the peaks reached at the output rate,
// the coefficients as dynid writes them (q0, a, b of fourier_trajectory.h) and in the position
// form q(t) = a + Σ_n [b_n sin(n ω_f t) + c_n cos(n ω_f t)] of the joint-module study's Eq. (7)
// (its Table II): a = q0, b_n = a_n/(n ω_f), c_n = −b_n/(n ω_f) in dynid's coefficients.
nlohmann::json ExciteJson(const ExciteConfig& config, const ExciteResult& result);

// The figure "excitation" (the joint-module study's Fig. 9): q, q̇ and q̈ against t of each
// `dynid excite` CSV, one series per file and joint, labelled by the pair's first member.
// Throws dynid::Error naming the file for one without a t or q_* column.
std::vector<plot::Figure> ExcitationFigures(
    const std::vector<std::pair<std::string, std::string>>& labelled_csvs);

// The trajectory sampled at `rate` over one period, as named columns.
data::Trajectory TrajectoryTable(const FourierTrajectory& trajectory,
                                 const std::vector<std::string>& joint_names, double rate);

}  // namespace dynid::ident

#endif  // DYNID_IDENT_EXCITE_H_
