// Distribution functions the tests of this module need: the regularized incomplete beta
// (F distribution) and the studentized range distribution (Tukey's HSD).
#ifndef DYNID_STATS_DISTRIBUTIONS_H_
#define DYNID_STATS_DISTRIBUTIONS_H_

#include <limits>
#include <string>

namespace dynid::stats {

// Standard normal CDF Φ(x) through erfc (accurate in both tails).
double NormalCdf(double x);

// Regularized incomplete beta I_x(a, b), a, b > 0, 0 <= x <= 1: the continued fraction of
// Numerical Recipes (§6.4) evaluated by the modified Lentz method, with the symmetry
// I_x(a, b) = 1 − I_{1−x}(b, a) for x > (a + 1)/(a + b + 2), where the fraction converges
// fast. Relative accuracy ~1e-14 for moderate a, b. Throws dynid::Error on invalid arguments.
double RegularizedIncompleteBeta(double x, double a, double b);

// Upper tail P(F > f) of Fisher's F(d1, d2) distribution: I_x(d2/2, d1/2), x = d2/(d2 + d1 f),
// computed directly (not as 1 − CDF) so small p-values keep their relative accuracy.
double FDistributionSf(double f, double d1, double d2);

// Numerical integration settings of the studentized range CDF.
//
// The integration is Copenhaver & Holland (1988), the algorithm of R's ptukey: the CDF
// P(q; k, ν) = ∫ f_ν(s) W(q s) ds, with f_ν the density of s = sqrt(χ²_ν/ν) and W(w) the
// probability that the range of k standard normals is below w (Hartley's form). The outer
// integral uses 16-node Gauss–Legendre rules on up to 50 consecutive intervals of width
// 1, 0.5, 0.25 or 0.125 (in the variable u = s², scaled by ν); the inner W uses 12-node rules on
// 2 or 3 intervals over (w/2, 8).
//
// R's rule sizes leave errors up to 4.4e-6 against mpmath for small ν (the integrand
// u^{ν/2−1}·… is not smooth at u = 0, so the first interval converges slowly) and ~1e-8 for
// k = 20 (the inner integrand [Φ(z) − Φ(z − w)]^{k−1} is sharply peaked). Two refinements of the
// same rules remove both (worst error 1.2e-13 on scipy's mpmath reference set):
//   - the first outer interval is split geometrically at 2^{-1}, …, 2^{-first_interval_splits}
//     of its width, each piece integrated with the same 16-node rule;
//   - each inner interval is split into inner_interval_factor equal pieces.
// RCompatible() gives R's exact rule layout (0 splits, factor 1).
struct StudentizedRangeOptions {
  int first_interval_splits = 10;  // geometric splits of the first outer interval (0 = R)
  int inner_interval_factor = 2;   // pieces per inner wprob interval (1 = R)

  static StudentizedRangeOptions RCompatible() { return {0, 1}; }
  bool IsValid(std::string* error) const;
};

// Lower tail P(Q <= q) of the studentized range of k groups with ν = df error degrees of
// freedom (df = +infinity allowed: the range of k standard normals). Requires k >= 2, df >= 2
// (as R); throws dynid::Error otherwise.
double StudentizedRangeCdf(double q, double k, double df,
                           const StudentizedRangeOptions& options = {});

// Upper tail 1 − P(q; k, ν), the p-value of Tukey's test.
double StudentizedRangeSf(double q, double k, double df,
                          const StudentizedRangeOptions& options = {});

// Quantile: the q with P(q; k, ν) = p, 0 < p < 1, by Brent's bracketing method to an absolute
// tolerance of 1e-12 in q (R's qtukey stops its secant iteration at 1e-4: too coarse for
// confidence limits printed to 6 digits).
double StudentizedRangeQuantile(double p, double k, double df,
                                const StudentizedRangeOptions& options = {});

}  // namespace dynid::stats

#endif  // DYNID_STATS_DISTRIBUTIONS_H_
