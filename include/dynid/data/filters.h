// Derived signals: finite differences, Savitzky–Golay smoothing/derivatives, Butterworth
// low-pass and zero-phase (forward–backward) filtering as scipy.signal.filtfilt.
// Every function treats each column of its argument as one signal (the layout of
// Trajectory::values); a VectorXd is one signal and the result assigns back to a VectorXd.
//
//   // q̈ from q̇ at 100 Hz: low-pass at 10 Hz without phase lag, then differentiate.
//   auto [b, a] = dynid::data::ButterworthLowPass2(10.0, 100.0);
//   Eigen::MatrixXd qdd = dynid::data::CentralDifference(dynid::data::FiltFilt(b, a, qd), dt);
#ifndef DYNID_DATA_FILTERS_H_
#define DYNID_DATA_FILTERS_H_

#include <Eigen/Core>

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace dynid::data {

// First derivative: (x[k+1] - x[k-1]) / (2 dt) inside; second-order one-sided differences at
// the ends, (-3 x0 + 4 x1 - x2) / (2 dt) and (3 x[n-1] - 4 x[n-2] + x[n-3]) / (2 dt) (as
// numpy.gradient with edge_order=2), so the result is exact for quadratics everywhere.
// Needs n >= 3 and dt > 0 (throws dynid::Error).
Eigen::MatrixXd CentralDifference(const Eigen::Ref<const Eigen::MatrixXd>& x, double dt);

// First derivative of x sampled at the times t (strictly increasing, not necessarily evenly
// spaced, e.g. a recording's time column): (x[k+1] − x[k−1]) / (t[k+1] − t[k−1]) inside,
// first-order one-sided differences at the two ends. Needs n >= 2 (throws dynid::Error, which
// also names the first sample where t does not increase).
Eigen::VectorXd CentralDifferenceAtTimes(const Eigen::VectorXd& x, const Eigen::VectorXd& t);

// Joint accelerations q̈ from velocities (samples in rows): the central difference above of q̇,
// after a zero-phase 2nd-order Butterworth low-pass at `filter_hz` (FiltFilt) when it is > 0.
// The one estimate `dynid rbd`, `dynid identify` and [physics] models use. Throws dynid::Error
// for dt <= 0, a cut-off at or above Nyquist, or fewer than 3 samples.
Eigen::MatrixXd EstimateAcceleration(const Eigen::Ref<const Eigen::MatrixXd>& qd, double dt,
                                     double filter_hz);

// x read `samples` rows later: row s of the result is x at row s + samples, linearly
// interpolated between rows (samples may be fractional or negative); rows that would read past
// either end hold that end's row. Aligns signals recorded with a lag between them (the
// kinematics delay of `dynid identify` and [physics] models, docs/identification.md).
Eigen::MatrixXd ReadAhead(const Eigen::Ref<const Eigen::MatrixXd>& x, double samples);

// How EstimateAcceleration computes q̈ from the columns `qd_pattern`, in words (for logs and
// result files).
std::string DescribeAccelerationEstimate(std::string_view qd_pattern, double filter_hz);

// Second derivative: (x[k+1] - 2 x[k] + x[k-1]) / dt² inside; second-order one-sided
// (2 x0 - 5 x1 + 4 x2 - x3) / dt² at the ends (exact for cubics). Needs n >= 4.
Eigen::MatrixXd SecondDifference(const Eigen::Ref<const Eigen::MatrixXd>& x, double dt);

// Savitzky–Golay filter as scipy.signal.savgol_filter(x, window, order, deriv, delta, mode):
// a least-squares polynomial of degree `order` over `window` (odd) samples, evaluated (or
// its deriv-th derivative, divided by delta^deriv) at the centre. Edges:
//   kInterp  (scipy's default mode='interp'): the first and last window/2 outputs come from
//            the polynomial fitted to the first/last `window` samples;
//   kNearest (mode='nearest'): the signal is extended by repeating its end values.
enum class SavgolMode { kInterp, kNearest };
struct SavgolOptions {
  int window = 5;      // odd, > order
  int order = 2;       // polynomial degree
  int deriv = 0;       // derivative order (0 = smoothing)
  double delta = 1.0;  // sample spacing (dt) for derivatives
  SavgolMode mode = SavgolMode::kInterp;
  bool IsValid(std::string* error) const;
};
// The `window` weights w with y[k] = Σ_i w[i] x[k - window/2 + i] (correlation order; scipy's
// savgol_coeffs(..., use='dot')).
Eigen::VectorXd SavgolCoefficients(const SavgolOptions& options);
// Throws dynid::Error if options are invalid or (kInterp) x is shorter than the window.
Eigen::MatrixXd SavitzkyGolay(const Eigen::Ref<const Eigen::MatrixXd>& x,
                              const SavgolOptions& options);

// A transfer function b(z)/a(z) (a[0] != 0).
struct Filter {
  Eigen::VectorXd b;
  Eigen::VectorXd a;
};

// Second-order Butterworth low-pass, cut-off `cutoff_hz` at `sample_hz` (bilinear transform
// with pre-warping; algorithms.md §7; equals scipy.signal.butter(2, fc / (fs / 2))).
// Throws unless 0 < cutoff_hz < sample_hz / 2.
Filter ButterworthLowPass2(double cutoff_hz, double sample_hz);

// Causal filtering of one signal as scipy.signal.lfilter (direct form II transposed), with
// initial state zi (size max(len a, len b) - 1; empty = zeros).
Eigen::VectorXd LFilter(const Filter& f, const Eigen::Ref<const Eigen::VectorXd>& x,
                        const Eigen::VectorXd& zi = Eigen::VectorXd());
// The initial state for a unit-step steady state, as scipy.signal.lfilter_zi.
Eigen::VectorXd LFilterZi(const Filter& f);

// Zero-phase filtering as scipy.signal.filtfilt(b, a, x, padtype='odd', padlen=pad): odd
// extension by `pad` samples at each end, forward pass with zi·(first sample), backward pass
// with zi·(last output), extension removed. pad < 0 uses scipy's default
// 3 * max(len a, len b) (9 for second order; MATLAB's filtfilt uses 3 * order = 6).
// Throws unless x.size() > pad.
Eigen::MatrixXd FiltFilt(const Filter& f, const Eigen::Ref<const Eigen::MatrixXd>& x, int pad = -1);

}  // namespace dynid::data

#endif  // DYNID_DATA_FILTERS_H_
