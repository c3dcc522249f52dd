#include "dynid/stats/distributions.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>  // also ::lgamma_r (POSIX; glibc declares it with _GNU_SOURCE)
#include <numbers>
#include <utility>

#include "dynid/core/error.h"

namespace dynid::stats {
namespace {

// log Γ(x) without std::lgamma's write to the global signgam (not thread safe): glibc's
// lgamma is lgamma_r with &signgam, so the values are the same bits.
double LogGamma(double x) {
  int sign = 0;
  return ::lgamma_r(x, &sign);
}

// Continued fraction of I_x(a, b) (Numerical Recipes eq. 6.4.5), modified Lentz method.
double BetaContinuedFraction(double x, double a, double b) {
  constexpr int kMaxIterations = 100000;
  constexpr double kEpsilon = 1e-16;
  constexpr double kTiny = 1e-300;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0;
  double d = 1.0 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= kMaxIterations; ++m) {
    const double dm = m, m2 = 2.0 * m;
    // Even step.
    double aa = dm * (b - dm) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    // Odd step.
    aa = -(a + dm) * (qab + dm) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEpsilon) return h;
  }
  throw Error(fmt::format(
      "incomplete beta: continued fraction did not converge for x = {}, a = {}, b = {}", x, a, b));
}

// Gauss–Legendre nodes and weights on [-1, 1] (positive half; the rules are symmetric).
// 12-node rule of R's wprob and 16-node rule of R's ptukey (Copenhaver & Holland 1988).
constexpr double kX12[6] = {0.981560634246719250690549090149, 0.904117256370474856678465866119,
                            0.769902674194304687036893833213, 0.587317954286617447296702418941,
                            0.367831498998180193752691536644, 0.125233408511468915472441369464};
constexpr double kW12[6] = {0.047175336386511827194615961485, 0.106939325995318430960254718194,
                            0.160078328543346226334652529543, 0.203167426723065921749064455810,
                            0.233492536538354808760849898925, 0.249147045813402785000562436043};
constexpr double kX16[8] = {0.989400934991649932596154173450, 0.944575023073232576077988415535,
                            0.865631202387831743880467897712, 0.755404408355003033895101194847,
                            0.617876244402643748446671764049, 0.458016777657227386342419442984,
                            0.281603550779258913230460501460, 0.950125098376374401853193354250e-1};
constexpr double kW16[8] = {
    0.271524594117540948517805724560e-1, 0.622535239386478928628438369944e-1,
    0.951585116824927848099251076022e-1, 0.124628971255533872052476282192,
    0.149595988816576732081501730547,    0.169156519395002538189312079030,
    0.182603415044923588866763667969,    0.189450610455068496285396723208};

// W(w; k): probability that the range of k independent standard normals is below w, from
// Hartley's form  W = (2Φ(w/2) − 1)^k + 2k ∫_{w/2}^{∞} φ(z) [Φ(z) − Φ(z − w)]^{k−1} dz, the
// integral truncated at z = 8 (R's wprob; its negligible-term cut-offs kept).
double RangeProbability(double w, double k, int interval_factor) {
  constexpr double kUpper = 8.0;
  const double half_w = 0.5 * w;
  if (half_w >= kUpper) return 1.0;
  double pr_w = 2.0 * NormalCdf(half_w) - 1.0;
  pr_w = pr_w >= std::exp(-50.0 / k) ? std::pow(pr_w, k) : 0.0;
  const int intervals = (w > 3.0 ? 2 : 3) * interval_factor;
  const double width = (kUpper - half_w) / intervals;
  const double k1 = k - 1.0;
  const double min_term = std::exp(-30.0 / k1);
  long double integral = 0.0L;
  for (int i = 0; i < intervals; ++i) {
    const double lower = half_w + i * width;
    const double center = lower + 0.5 * width, half = 0.5 * width;
    long double sum = 0.0L;
    for (int node = 0; node < 12; ++node) {
      // Nodes in increasing z, as R, so the cut-off exp(−z²/2) < 9e-14 can stop the loop.
      const int j = node < 6 ? node : 11 - node;
      const double z = center + (node < 6 ? -kX12[j] : kX12[j]) * half;
      const double z2 = z * z;
      if (z2 > 60.0) break;
      const double inner = NormalCdf(z) - NormalCdf(z - w);
      if (inner >= min_term) sum += kW12[j] * std::exp(-0.5 * z2) * std::pow(inner, k1);
    }
    integral += sum * (2.0 * half * k / std::sqrt(2.0 * std::numbers::pi));
  }
  pr_w += static_cast<double>(integral);
  if (pr_w <= std::exp(-30.0)) return 0.0;
  return std::min(pr_w, 1.0);
}

// One 16-node Gauss–Legendre rule of the outer integral over [lo, hi] in R's variable u = 2 s²
// (s² = χ²_ν/ν), whose density is exp(log_c + (ν/2 − 1) log u − ν u/4); the integrand is that
// density times W(q s) = W(q sqrt(u/2)). Nodes whose log weight is below −30 are skipped (R's
// eps1: they add less than 1e-13).
double OuterRule(double q, double k, double df, double log_c, double lo, double hi,
                 int interval_factor) {
  const double f21 = 0.5 * df - 1.0, ff4 = 0.25 * df;
  const double center = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  const double log_half = std::log(half);
  double sum = 0.0;
  for (int j = 0; j < 8; ++j) {
    for (double sign : {-1.0, 1.0}) {
      const double u = center + sign * kX16[j] * half;
      const double t = log_c + log_half + f21 * std::log(u) - u * ff4;
      if (t < -30.0) continue;
      sum += kW16[j] * std::exp(t) * RangeProbability(q * std::sqrt(0.5 * u), k, interval_factor);
    }
  }
  return sum;
}

void CheckTukeyArguments(double k, double df, const StudentizedRangeOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error("studentized range: " + error);
  if (!(k >= 2.0) || !(df >= 2.0)) {
    throw Error(fmt::format(
        "studentized range: needs k >= 2 groups and df >= 2, got k = {}, df = {}", k, df));
  }
}

}  // namespace

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

double RegularizedIncompleteBeta(double x, double a, double b) {
  if (!(a > 0.0) || !(b > 0.0) || !(x >= 0.0 && x <= 1.0)) {
    throw Error(
        fmt::format("incomplete beta: needs a, b > 0 and 0 <= x <= 1, got x = {}, a = {}, "
                    "b = {}",
                    x, a, b));
  }
  if (x == 0.0) return 0.0;
  if (x == 1.0) return 1.0;
  const bool swap = x > (a + 1.0) / (a + b + 2.0);
  if (swap) {
    std::swap(a, b);
    x = 1.0 - x;
  }
  const double log_front =
      LogGamma(a + b) - LogGamma(a) - LogGamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double value = std::exp(log_front) * BetaContinuedFraction(x, a, b) / a;
  return swap ? 1.0 - value : value;
}

double FDistributionSf(double f, double d1, double d2) {
  if (!(d1 > 0.0) || !(d2 > 0.0)) {
    throw Error(fmt::format("F distribution: needs d1, d2 > 0, got d1 = {}, d2 = {}", d1, d2));
  }
  if (std::isnan(f)) return f;
  if (f <= 0.0) return 1.0;
  if (std::isinf(f)) return 0.0;
  return RegularizedIncompleteBeta(d2 / (d2 + d1 * f), 0.5 * d2, 0.5 * d1);
}

bool StudentizedRangeOptions::IsValid(std::string* error) const {
  if (first_interval_splits < 0 || first_interval_splits > 60) {
    if (error != nullptr)
      *error =
          fmt::format("first_interval_splits must be in [0, 60], got {}", first_interval_splits);
    return false;
  }
  if (inner_interval_factor < 1 || inner_interval_factor > 100) {
    if (error != nullptr)
      *error =
          fmt::format("inner_interval_factor must be in [1, 100], got {}", inner_interval_factor);
    return false;
  }
  return true;
}

double StudentizedRangeCdf(double q, double k, double df, const StudentizedRangeOptions& options) {
  CheckTukeyArguments(k, df, options);
  if (std::isnan(q)) return q;
  if (q <= 0.0) return 0.0;
  if (std::isinf(q)) return 1.0;
  // R switches to the infinite-df limit above 25000 (the chi density is then a spike at 1).
  if (df > 25000.0) return RangeProbability(q, k, options.inner_interval_factor);

  // log of the chi-square-type density's constant: (ν/2) log ν − ν log 2 − log Γ(ν/2).
  const double f2 = 0.5 * df;
  const double log_c = f2 * std::log(df) - df * std::numbers::ln2 - LogGamma(f2);
  const double ulen = df <= 100.0 ? 1.0 : df <= 800.0 ? 0.5 : df <= 5000.0 ? 0.25 : 0.125;
  double total = 0.0;
  for (int i = 1; i <= 50; ++i) {
    const double lo = 2.0 * (i - 1) * ulen, hi = 2.0 * i * ulen;
    double interval = 0.0;
    if (i == 1 && options.first_interval_splits > 0) {
      // Geometric pieces [0, hi/2^s], …, [hi/4, hi/2], [hi/2, hi].
      double right = hi;
      for (int s = 0; s < options.first_interval_splits; ++s) {
        interval += OuterRule(q, k, df, log_c, 0.5 * right, right, options.inner_interval_factor);
        right *= 0.5;
      }
      interval += OuterRule(q, k, df, log_c, 0.0, right, options.inner_interval_factor);
    } else {
      interval = OuterRule(q, k, df, log_c, lo, hi, options.inner_interval_factor);
    }
    // Stop once an interval adds < 1e-14, but not before u = 1 (R: at least 1/ulen intervals).
    if (i * ulen >= 1.0 && interval <= 1e-14) break;
    total += interval;
  }
  return std::min(total, 1.0);
}

double StudentizedRangeSf(double q, double k, double df, const StudentizedRangeOptions& options) {
  return 1.0 - StudentizedRangeCdf(q, k, df, options);
}

// Cognitive complexity: Brent's zero (Brent 1973, as in R's zeroin.c) is one published
// iteration whose steps share the state a, b, c, d, e; it reads best whole, next to its source.
// NOLINTNEXTLINE(readability-function-cognitive-complexity)
double StudentizedRangeQuantile(double p, double k, double df,
                                const StudentizedRangeOptions& options) {
  CheckTukeyArguments(k, df, options);
  if (!(p > 0.0 && p < 1.0)) {
    throw Error(fmt::format("studentized range quantile: needs 0 < p < 1, got {}", p));
  }
  const auto f = [&](double q) { return StudentizedRangeCdf(q, k, df, options) - p; };
  // Bracket: the CDF is increasing from 0 at q = 0; double the upper end until it passes p.
  double a = 0.0, fa = -p;
  double b = 4.0, fb = f(b);
  while (fb < 0.0) {
    a = b;
    fa = fb;
    b *= 2.0;
    if (b > 1e6) throw Error(fmt::format("studentized range quantile: no bracket for p = {}", p));
    fb = f(b);
  }
  // Brent's method (Brent 1973, "zero"), absolute tolerance 1e-12 in q.
  constexpr double kTolerance = 1e-12;
  double c = a, fc = fa, d = b - a, e = d;
  for (int iteration = 0; iteration < 200; ++iteration) {
    if ((fb > 0.0) == (fc > 0.0)) {
      c = a;
      fc = fa;
      d = e = b - a;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double tol =
        2.0 * std::numeric_limits<double>::epsilon() * std::abs(b) + 0.5 * kTolerance;
    const double m = 0.5 * (c - b);
    if (std::abs(m) <= tol || fb == 0.0) return b;
    if (std::abs(e) >= tol && std::abs(fa) > std::abs(fb)) {
      double s = fb / fa, pp, qq;
      if (a == c) {
        pp = 2.0 * m * s;  // secant
        qq = 1.0 - s;
      } else {
        const double r = fb / fc, t = fa / fc;  // inverse quadratic interpolation
        pp = s * (2.0 * m * t * (t - r) - (b - a) * (r - 1.0));
        qq = (t - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (pp > 0.0) {
        qq = -qq;
      } else {
        pp = -pp;
      }
      s = e;
      e = d;
      if (2.0 * pp < 3.0 * m * qq - std::abs(tol * qq) && pp < std::abs(0.5 * s * qq)) {
        d = pp / qq;
      } else {
        d = e = m;
      }
    } else {
      d = e = m;
    }
    a = b;
    fa = fb;
    b += std::abs(d) > tol ? d : (m > 0.0 ? tol : -tol);
    fb = f(b);
  }
  throw Error(
      fmt::format("studentized range quantile: Brent's method did not converge for p = {}", p));
}

}  // namespace dynid::stats
