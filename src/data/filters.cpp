// GCC 12 with -march=native (AVX-512) reports false -Wmaybe-uninitialized warnings inside
// Eigen's QR/LU kernels (avx512fintrin.h); they are not in this code.
// The pragma must precede the first Eigen include (the warnings point into that header).
#if defined(__GNUC__) && !defined(__clang__)  // clang has no -Wmaybe-uninitialized
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#pragma GCC diagnostic ignored "-Wuninitialized"  // the same, as the sanitizer build reports it

#include "dynid/data/filters.h"

#include <fmt/format.h>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

void CheckDt(double dt, const char* what) {
  if (!(std::isfinite(dt) && dt > 0.0))
    throw Error(fmt::format("{}: dt must be > 0, got {}", what, dt));
}

template <typename F>
Eigen::MatrixXd PerColumn(const Eigen::Ref<const Eigen::MatrixXd>& x, F&& f) {
  Eigen::MatrixXd y(x.rows(), x.cols());
  for (Eigen::Index j = 0; j < x.cols(); ++j) y.col(j) = f(Eigen::VectorXd(x.col(j)));
  return y;
}

// Factorials as double (small arguments only).
double Factorial(int n) {
  double f = 1.0;
  for (int i = 2; i <= n; ++i) f *= i;
  return f;
}

// Least-squares polynomial of degree `order` through (z_i, y_i); coefficients c_0..c_order of
// sum c_p z^p. QR of the Vandermonde matrix (well conditioned for the small windows used).
Eigen::VectorXd PolyFit(const Eigen::VectorXd& z, const Eigen::VectorXd& y, int order) {
  Eigen::MatrixXd A(z.size(), order + 1);
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    double p = 1.0;
    for (int k = 0; k <= order; ++k) {
      A(i, k) = p;
      p *= z[i];
    }
  }
  return A.colPivHouseholderQr().solve(y);
}

// deriv-th derivative of sum c_p z^p at z.
double PolyDerivAt(const Eigen::VectorXd& c, int deriv, double z) {
  double y = 0.0;
  for (Eigen::Index p = c.size() - 1; p >= deriv; --p) {
    y = y * z + c[p] * Factorial(static_cast<int>(p)) / Factorial(static_cast<int>(p) - deriv);
  }
  return y;
}

}  // namespace

static Eigen::VectorXd CentralDifference1(const Eigen::Ref<const Eigen::VectorXd>& x, double dt) {
  CheckDt(dt, "CentralDifference");
  const Eigen::Index n = x.size();
  if (n < 3) throw Error(fmt::format("CentralDifference: needs at least 3 samples, got {}", n));
  Eigen::VectorXd y(n);
  const double h = 0.5 / dt;
  y[0] = (-3.0 * x[0] + 4.0 * x[1] - x[2]) * h;
  for (Eigen::Index k = 1; k + 1 < n; ++k) y[k] = (x[k + 1] - x[k - 1]) * h;
  y[n - 1] = (3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3]) * h;
  return y;
}

Eigen::MatrixXd CentralDifference(const Eigen::Ref<const Eigen::MatrixXd>& x, double dt) {
  return PerColumn(x, [dt](const Eigen::VectorXd& c) { return CentralDifference1(c, dt); });
}

static Eigen::VectorXd SecondDifference1(const Eigen::Ref<const Eigen::VectorXd>& x, double dt) {
  CheckDt(dt, "SecondDifference");
  const Eigen::Index n = x.size();
  if (n < 4) throw Error(fmt::format("SecondDifference: needs at least 4 samples, got {}", n));
  Eigen::VectorXd y(n);
  const double h = 1.0 / (dt * dt);
  y[0] = (2.0 * x[0] - 5.0 * x[1] + 4.0 * x[2] - x[3]) * h;
  for (Eigen::Index k = 1; k + 1 < n; ++k) y[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) * h;
  y[n - 1] = (2.0 * x[n - 1] - 5.0 * x[n - 2] + 4.0 * x[n - 3] - x[n - 4]) * h;
  return y;
}

Eigen::MatrixXd SecondDifference(const Eigen::Ref<const Eigen::MatrixXd>& x, double dt) {
  return PerColumn(x, [dt](const Eigen::VectorXd& c) { return SecondDifference1(c, dt); });
}

bool SavgolOptions::IsValid(std::string* error) const {
  auto fail = [error](std::string m) {
    if (error != nullptr) *error = std::move(m);
    return false;
  };
  if (window < 1 || window % 2 == 0)
    return fail(fmt::format("savgol window must be odd and >= 1, got {}", window));
  if (order < 0 || order >= window) {
    return fail(
        fmt::format("savgol order must be in [0, window), got {} for window {}", order, window));
  }
  if (deriv < 0) return fail(fmt::format("savgol deriv must be >= 0, got {}", deriv));
  if (!(std::isfinite(delta) && delta > 0.0))
    return fail(fmt::format("savgol delta must be > 0, got {}", delta));
  return true;
}

Eigen::VectorXd SavgolCoefficients(const SavgolOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw Error(error);
  const int half = o.window / 2;
  Eigen::VectorXd w = Eigen::VectorXd::Zero(o.window);
  if (o.deriv > o.order) return w;
  // Row `deriv` of the pseudo-inverse of the Vandermonde matrix on z = -half..half gives the
  // polynomial coefficient c_deriv as a linear function of the samples; y = deriv! c_deriv.
  Eigen::MatrixXd A(o.window, o.order + 1);
  for (int i = 0; i < o.window; ++i) {
    double p = 1.0;
    for (int k = 0; k <= o.order; ++k) {
      A(i, k) = p;
      p *= static_cast<double>(i - half);
    }
  }
  const Eigen::MatrixXd pinv = A.completeOrthogonalDecomposition().pseudoInverse();
  w = pinv.row(o.deriv).transpose() * (Factorial(o.deriv) / std::pow(o.delta, o.deriv));
  return w;
}

// Mode interp: the first and last half windows of *y from a polynomial fit to the first and
// last `window` samples (positions 0..window-1), evaluated there.
static void InterpolateEdges(const Eigen::Ref<const Eigen::VectorXd>& x, const SavgolOptions& o,
                             Eigen::VectorXd* y) {
  const Eigen::Index n = x.size();
  const int half = o.window / 2;
  Eigen::VectorXd z(o.window);
  for (int i = 0; i < o.window; ++i) z[i] = i;
  const double scale = 1.0 / std::pow(o.delta, o.deriv);
  const Eigen::VectorXd c0 = PolyFit(z, x.head(o.window), o.order);
  const Eigen::VectorXd c1 = PolyFit(z, x.tail(o.window), o.order);
  for (int i = 0; i < half; ++i) {
    (*y)[i] = o.deriv > o.order ? 0.0 : PolyDerivAt(c0, o.deriv, i) * scale;
    const int zi = o.window - half + i;
    (*y)[n - half + i] = o.deriv > o.order ? 0.0 : PolyDerivAt(c1, o.deriv, zi) * scale;
  }
}

static Eigen::VectorXd SavitzkyGolay1(const Eigen::Ref<const Eigen::VectorXd>& x,
                                      const SavgolOptions& o) {
  const Eigen::VectorXd w = SavgolCoefficients(o);
  const Eigen::Index n = x.size();
  const int half = o.window / 2;
  if (o.mode == SavgolMode::kInterp && n < o.window) {
    throw Error(
        fmt::format("savgol mode interp needs at least window = {} samples, got {}", o.window, n));
  }
  if (n == 0) throw Error("savgol: empty signal");
  auto at = [&](Eigen::Index k) { return x[std::clamp<Eigen::Index>(k, 0, n - 1)]; };
  Eigen::VectorXd y(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    double s = 0.0;
    if (k >= half && k + half < n) {
      for (int i = 0; i < o.window; ++i) s += w[i] * x[k - half + i];
    } else {
      for (int i = 0; i < o.window; ++i) s += w[i] * at(k - half + i);  // nearest extension
    }
    y[k] = s;
  }
  if (o.mode == SavgolMode::kInterp && half > 0) InterpolateEdges(x, o, &y);
  return y;
}

Eigen::MatrixXd SavitzkyGolay(const Eigen::Ref<const Eigen::MatrixXd>& x, const SavgolOptions& o) {
  return PerColumn(x, [&o](const Eigen::VectorXd& c) { return SavitzkyGolay1(c, o); });
}

Filter ButterworthLowPass2(double cutoff_hz, double sample_hz) {
  if (!(std::isfinite(cutoff_hz) && std::isfinite(sample_hz) && cutoff_hz > 0.0 &&
        cutoff_hz < 0.5 * sample_hz)) {
    throw Error(fmt::format("Butterworth: need 0 < cut-off < sample rate / 2, got {} Hz at {} Hz",
                            cutoff_hz, sample_hz));
  }
  // algorithms.md §7: W_n = f_c/(f_s/2), K = tan(π W_n/2), n = 1/(1 + √2 K + K²).
  const double wn = cutoff_hz / (0.5 * sample_hz);
  const double k = std::tan(std::numbers::pi * wn / 2.0);
  const double k2 = k * k;
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k2);
  Filter f;
  f.b = Eigen::Vector3d(k2 * norm, 2.0 * k2 * norm, k2 * norm);
  f.a = Eigen::Vector3d(1.0, 2.0 * (k2 - 1.0) * norm, (1.0 - std::numbers::sqrt2 * k + k2) * norm);
  return f;
}

namespace {

// b and a padded to the same length and divided by a[0].
void Normalized(const Filter& f, Eigen::VectorXd* b, Eigen::VectorXd* a) {
  if (f.a.size() == 0 || f.b.size() == 0 || f.a[0] == 0.0) {
    throw Error("filter: b must be non-empty and a[0] non-zero");
  }
  const Eigen::Index n = std::max(f.a.size(), f.b.size());
  *b = Eigen::VectorXd::Zero(n);
  *a = Eigen::VectorXd::Zero(n);
  b->head(f.b.size()) = f.b / f.a[0];
  a->head(f.a.size()) = f.a / f.a[0];
}

}  // namespace

Eigen::VectorXd LFilter(const Filter& f, const Eigen::Ref<const Eigen::VectorXd>& x,
                        const Eigen::VectorXd& zi) {
  Eigen::VectorXd b, a;
  Normalized(f, &b, &a);
  const Eigen::Index m = b.size() - 1;  // state size
  Eigen::VectorXd z = Eigen::VectorXd::Zero(m);
  if (zi.size() != 0) {
    if (zi.size() != m)
      throw Error(fmt::format("lfilter: zi has size {}, expected {}", zi.size(), m));
    z = zi;
  }
  Eigen::VectorXd y(x.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    const double xk = x[k];
    const double yk = (m > 0 ? z[0] : 0.0) + b[0] * xk;
    for (Eigen::Index i = 0; i + 1 < m; ++i) z[i] = z[i + 1] + b[i + 1] * xk - a[i + 1] * yk;
    if (m > 0) z[m - 1] = b[m] * xk - a[m] * yk;
    y[k] = yk;
  }
  return y;
}

Eigen::VectorXd LFilterZi(const Filter& f) {
  Eigen::VectorXd b, a;
  Normalized(f, &b, &a);
  const Eigen::Index m = b.size() - 1;
  if (m == 0) return {};
  // scipy: (I - companion(a).T) zi = b[1:] - a[1:] b[0], companion's first row = -a[1:].
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(m, m);
  companion.row(0) = -a.tail(m).transpose();
  for (Eigen::Index i = 1; i < m; ++i) companion(i, i - 1) = 1.0;
  const Eigen::MatrixXd lhs = Eigen::MatrixXd::Identity(m, m) - companion.transpose();
  const Eigen::VectorXd rhs = b.tail(m) - a.tail(m) * b[0];
  return lhs.fullPivLu().solve(rhs);
}

static Eigen::VectorXd FiltFilt1(const Filter& f, const Eigen::Ref<const Eigen::VectorXd>& x,
                                 int pad) {
  const Eigen::Index order_len = std::max(f.a.size(), f.b.size());
  const Eigen::Index p = pad < 0 ? 3 * order_len : pad;
  const Eigen::Index n = x.size();
  if (n <= p) {
    throw Error(fmt::format("filtfilt: the signal needs more than pad = {} samples, got {}", p, n));
  }
  // Odd extension: 2 x[0] - x[p..1] and 2 x[n-1] - x[n-2..n-1-p].
  Eigen::VectorXd ext(n + 2 * p);
  for (Eigen::Index i = 0; i < p; ++i) {
    ext[i] = 2.0 * x[0] - x[p - i];
    ext[n + p + i] = 2.0 * x[n - 1] - x[n - 2 - i];
  }
  ext.segment(p, n) = x;
  const Eigen::VectorXd zi = LFilterZi(f);
  Eigen::VectorXd y = LFilter(f, ext, zi * ext[0]);
  Eigen::VectorXd r = y.reverse();
  y = LFilter(f, r, zi * r[0]);
  return y.reverse().segment(p, n);
}

Eigen::MatrixXd FiltFilt(const Filter& f, const Eigen::Ref<const Eigen::MatrixXd>& x, int pad) {
  return PerColumn(x, [&f, pad](const Eigen::VectorXd& c) { return FiltFilt1(f, c, pad); });
}

Eigen::MatrixXd EstimateAcceleration(const Eigen::Ref<const Eigen::MatrixXd>& qd, double dt,
                                     double filter_hz) {
  if (!(filter_hz > 0.0)) return CentralDifference(qd, dt);
  CheckDt(dt, "EstimateAcceleration");
  return CentralDifference(FiltFilt(ButterworthLowPass2(filter_hz, 1.0 / dt), qd), dt);
}

Eigen::MatrixXd ReadAhead(const Eigen::Ref<const Eigen::MatrixXd>& x, double samples) {
  if (!std::isfinite(samples)) {
    throw Error(fmt::format("ReadAhead: the shift must be finite, got {}", samples));
  }
  const Eigen::Index n = x.rows();
  Eigen::MatrixXd out(n, x.cols());
  if (n == 0) return out;
  const auto last = static_cast<double>(n - 1);
  for (Eigen::Index s = 0; s < n; ++s) {
    const double at = std::clamp(static_cast<double>(s) + samples, 0.0, last);
    const auto lo = static_cast<Eigen::Index>(std::floor(at));
    const Eigen::Index hi = std::min(lo + 1, n - 1);
    const double w = at - static_cast<double>(lo);
    out.row(s) = (1.0 - w) * x.row(lo) + w * x.row(hi);
  }
  return out;
}

std::string DescribeAccelerationEstimate(std::string_view qd_pattern, double filter_hz) {
  return filter_hz > 0.0 ? fmt::format(
                               "central differences of {} after a zero-phase 2nd-order "
                               "Butterworth low-pass at {:g} Hz (filtfilt)",
                               qd_pattern, filter_hz)
                         : fmt::format("central differences of {} (unfiltered)", qd_pattern);
}

Eigen::VectorXd CentralDifferenceAtTimes(const Eigen::VectorXd& x, const Eigen::VectorXd& t) {
  const Eigen::Index n = x.size();
  if (t.size() != n || n < 2) {
    throw Error(
        fmt::format("differentiation needs at least 2 samples and as many times ({} "
                    "and {})",
                    n, t.size()));
  }
  for (Eigen::Index i = 1; i < n; ++i) {
    if (!(t(i) > t(i - 1))) {
      throw Error(fmt::format("time is not strictly increasing at sample {} ({} after {})", i, t(i),
                              t(i - 1)));
    }
  }
  Eigen::VectorXd d(n);
  d(0) = (x(1) - x(0)) / (t(1) - t(0));
  d(n - 1) = (x(n - 1) - x(n - 2)) / (t(n - 1) - t(n - 2));
  for (Eigen::Index i = 1; i + 1 < n; ++i) d(i) = (x(i + 1) - x(i - 1)) / (t(i + 1) - t(i - 1));
  return d;
}

}  // namespace dynid::data
