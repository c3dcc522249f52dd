// Periodic excitation trajectories as finite Fourier series (Swevers, Ganseman, Tükel,
// De Schutter & Van Brussel 1997; Park 2006), algorithms.md section 4:
//   q_i(t)  = q_i0 + Σ_{l=1..N} [ a_il/(ω_f l) sin(ω_f l t) − b_il/(ω_f l) cos(ω_f l t) ]
//   q̇_i(t)  = Σ a_il cos(ω_f l t) + b_il sin(ω_f l t)
//   q̈_i(t)  = Σ ω_f l (−a_il sin(ω_f l t) + b_il cos(ω_f l t)),      ω_f = 2π/T_f.
// Zero velocity and acceleration at t = 0 and T_f hold exactly when Σ_l a_il = 0 and
// Σ_l l b_il = 0; the free coefficients therefore leave out a_i1 and b_i1, which are
// a_i1 = −Σ_{l≥2} a_il and b_i1 = −Σ_{l≥2} l b_il. Starting at q_s: q_i0 = q_s,i + Σ_l b_il/(ω_f
// l).
#ifndef DYNID_IDENT_FOURIER_TRAJECTORY_H_
#define DYNID_IDENT_FOURIER_TRAJECTORY_H_

#include <Eigen/Core>

namespace dynid::ident {

struct TrajectorySamples {
  Eigen::VectorXd t;           // samples
  Eigen::MatrixXd q, qd, qdd;  // samples × joints
};

class FourierTrajectory {
 public:
  FourierTrajectory() = default;
  // Coefficients a, b (joints × N) as given; q0 from the start position q_s (joints).
  // Throws dynid::Error for inconsistent sizes or a non-positive period.
  FourierTrajectory(double period, const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                    const Eigen::VectorXd& q_start);

  // From the 2(N − 1) free coefficients per joint, laid out joint by joint as
  // [a_i2 … a_iN, b_i2 … b_iN]; N ≥ 2. The boundary conditions then hold exactly.
  static FourierTrajectory FromFreeCoefficients(double period, int harmonics,
                                                const Eigen::VectorXd& q_start,
                                                const Eigen::VectorXd& x);
  // Number of free coefficients for `dof` joints and N harmonics: 2 (N − 1) dof.
  static int NumFreeCoefficients(int dof, int harmonics) { return 2 * (harmonics - 1) * dof; }
  Eigen::VectorXd FreeCoefficients() const;

  int dof() const { return static_cast<int>(a_.rows()); }
  int harmonics() const { return static_cast<int>(a_.cols()); }
  double period() const { return period_; }
  double omega() const;
  const Eigen::MatrixXd& a() const { return a_; }
  const Eigen::MatrixXd& b() const { return b_; }
  const Eigen::VectorXd& q0() const { return q0_; }
  // The rest position at t = 0 and T_f: q_s = q0 − Σ_l b_il/(ω_f l).
  Eigen::VectorXd StartPosition() const;

  // Position, velocity and acceleration at time t (each sized dof()).
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd) const;
  // `count` samples at t_k = k · duration / count (k = 0..count−1); duration defaults to one
  // period (then the samples cover the period once, without repeating t = T_f).
  TrajectorySamples Sample(int count, double duration = 0.0) const;
  // Samples at t_k = k / rate for k = 0..floor(duration · rate), both ends included.
  TrajectorySamples SampleAtRate(double rate, double duration = 0.0) const;
  TrajectorySamples SampleTimes(const Eigen::VectorXd& t) const;

 private:
  double period_ = 1.0;
  Eigen::MatrixXd a_, b_;
  Eigen::VectorXd q0_;
};

}  // namespace dynid::ident

#endif  // DYNID_IDENT_FOURIER_TRAJECTORY_H_
