#include "dynid/data/filters.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dynid/core/error.h"

namespace dynid::data {
namespace {

// Reference values: Debian /usr/bin/python3, scipy 1.10.1, numpy 1.24.2:
//   import numpy as np, scipy.signal as s
//   n = np.arange(20); x = np.sin(.5*n) + .1*n + .3*np.cos(2.1*n)
//   s.savgol_filter(x, 7, 2)                          -> kSg7x2Interp
//   s.savgol_filter(x, 5, 3, deriv=1, delta=0.01)     -> kSg5x3D1Interp
//   s.savgol_filter(x, 7, 2, mode='nearest')          -> kSg7x2Nearest
//   s.savgol_filter(x, 9, 4, deriv=2, delta=0.5)      -> kSg9x4D2Interp
//   s.savgol_coeffs(7, 2, use='dot')                  -> kCoeffs7x2
//   b, a = s.butter(2, 10/50); s.lfilter_zi(b, a); s.lfilter(b, a, x)   -> kLFilter
//   s.filtfilt(b, a, x); s.filtfilt(b, a, x, padlen=6); s.filtfilt(b, a, x, padlen=0)
//   b4, a4 = s.butter(4, 0.3); s.filtfilt(b4, a4, x)  -> kFf4
// printed with repr(float(v)). The P = 9 and P = 6 filtfilt values are those of
// algorithms.md §7.
Eigen::VectorXd X() {
  Eigen::VectorXd x(20);
  for (int n = 0; n < 20; ++n) x[n] = std::sin(.5 * n) + .1 * n + .3 * std::cos(2.1 * n);
  return x;
}

const std::vector<double> kSg7x2Interp = {
    0.1840285059856108,  0.6573236175737635,   0.9918385125306171,  1.1875731908561726,
    1.3317124148910462,  1.124688262550032,    0.6520381140632365,  0.40346754887273006,
    0.10106335167935925, -0.13937655266581758, 0.11131206487903039, 0.449795676332737,
    0.8418638181816225,  1.5580347355923356,   2.0779279493203306,  2.329814061309369,
    2.6146501117113203,  2.556257345092442,    2.2591547536619903,  1.7233423374199623};
const std::vector<double> kSg5x3D1Interp = {
    -51.7726298911651,   46.676358353425314,  70.85280109806668,   12.875878158325051,
    -43.9974144984654,   4.231896217844792,   -40.706999773750894, -69.6160737394571,
    11.89806638195883,   -2.4792255629609965, -8.37997544535759,   80.17231715645963,
    55.29796015167576,   26.55895478161287,   82.71585202335578,   24.031265181935197,
    -29.060155897951546, 15.333803878440932,  -29.511332398473943, -138.18931786262004};
const std::vector<double> kSg7x2Nearest = {
    0.2979096811202087,  0.6165473548752256,   0.9648669160791182,  1.1875731908561726,
    1.3317124148910462,  1.124688262550032,    0.6520381140632365,  0.40346754887273006,
    0.10106335167935925, -0.13937655266581758, 0.11131206487903039, 0.449795676332737,
    0.8418638181816225,  1.5580347355923356,   2.0779279493203306,  2.329814061309369,
    2.6146501117113203,  2.48496146372661,     2.149059258072277,   1.9249996552917303};
const std::vector<double> kSg9x4D2Interp = {
    1.6699411621752833,  0.4596744164785471,   -0.40473688977143074, -0.9232927565746494,
    -1.0959931839311503, -0.7744541152739317,  0.2587002085313353,   0.13142586297063502,
    0.5576950648520955,  1.3531127858282048,   0.7209271318218868,   0.5134815313392027,
    0.6695563357031584,  -0.43352815590828486, -0.8138646894805839,  -0.5222916208580677,
    -0.7295298746898793, -1.053598251172988,   -1.4944967503073003,  -2.052225372092817};
const std::vector<double> kCoeffs7x2 = {
    -0.09523809523809523, 0.14285714285714307, 0.285714285714286,   0.33333333333333365,
    0.2857142857142859,   0.142857142857143,   -0.09523809523809527};
const std::vector<double> kLFilter = {
    0.020236582166721577, 0.09247213191563777, 0.23564613710488883, 0.4884548605116393,
    0.8146743783813233,   1.0573738597793212,  1.1492357969955973,  1.0947367621251516,
    0.866182511076941,    0.5530429297398822,  0.2897957569907217,  0.11887727530459327,
    0.12540025509291763,  0.3672602290836923,  0.7620072929073971,  1.254892925146378,
    1.7820623546944783,   2.1896302612061893,  2.419700121551341,   2.471795661343375};
const std::vector<double> kFf9 = {
    0.30453736967389217, 0.6181194826229467,  0.8791281145985063,  1.031916627417132,
    1.0398115941459165,  0.9081208242770422,  0.6812737088421255,  0.43159409365096685,
    0.24426164823378613, 0.19004094144149378, 0.30684330361131773, 0.5940068738993982,
    1.0072684064426656,  1.4693731680621978,  1.892555067282879,   2.1942244249080356,
    2.3163599836413225,  2.243365331047367,   2.0024250551392977,  1.6624691506669131};
const std::vector<double> kFf6 = {
    0.330671334875183,   0.6340888370422288,  0.8866014922893679, 1.0338868453402803,
    1.0390137030069155,  0.9064434501036458,  0.6797332294074523, 0.430540840901266,
    0.24362070070483272, 0.18950448706923922, 0.3060108234442889, 0.5925150720471278,
    1.0049700659689091,  1.4666132333237625,  1.8905455709908403, 2.195424362220203,
    2.3246128760112836,  2.2633486704472014,  2.037782318234226,  1.7119641637250644};
const std::vector<double> kFf0 = {
    0.5298083572212454,  0.709307241216031,   0.8904076072218939,  1.0073784792676135,
    1.0075847900193848,  0.882219886486201,   0.6660465217368051,  0.4259064962183443,
    0.24428297747032277, 0.19058491683211085, 0.30182160252266815, 0.5768700748705682,
    0.9724691792185266,  1.4158777666759887,  1.8300718258164466,  2.1517823298741807,
    2.350768643886893,   2.4416906532819405,  2.468243133605799,   2.4717552228456894};
const std::vector<double> kB4 = {0.018563010626897174, 0.0742520425075887, 0.11137806376138304,
                                 0.0742520425075887, 0.018563010626897174};
const std::vector<double> kA4 = {1.0, -1.570398851228172, 1.27561332498328, -0.4844033683350857,
                                 0.07619706461033242};
const std::vector<double> kFf4 = {
    0.2999447166450147,  0.6892294717905004,   1.0240777647170702,  1.237309535976035,
    1.2662483389416257,  1.090237025156864,    0.7554507646704771,  0.3671817121513666,
    0.05451667338249538, -0.07329641478659618, 0.04092938763776075, 0.3906637937833369,
    0.9127370331946799,  1.506478838273551,    2.0566192627996616,  2.454315296085611,
    2.6167770515516473,  2.507425271112381,    2.1537017068828543,  1.652062606207511};

// |y - ref| <= tol * max(1, |ref|) for every sample.
void ExpectClose(const Eigen::VectorXd& y, const std::vector<double>& ref, double tol) {
  ASSERT_EQ(y.size(), static_cast<Eigen::Index>(ref.size()));
  for (std::size_t i = 0; i < ref.size(); ++i) {
    EXPECT_NEAR(y[static_cast<Eigen::Index>(i)], ref[i], tol * std::max(1.0, std::abs(ref[i])))
        << "sample " << i;
  }
}

Eigen::VectorXd Vec(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

TEST(FiltersTest, CentralDifferenceExactForQuadratics) {
  const double dt = 0.1;
  Eigen::VectorXd x(6), v(6);
  for (int k = 0; k < 6; ++k) {
    const double t = k * dt;
    x[k] = 3 * t * t - 2 * t + 1;
    v[k] = 6 * t - 2;
  }
  Eigen::VectorXd d = CentralDifference(x, dt);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(d[k], v[k], 1e-12);
  // Cubic for the second difference: x = t^3, x'' = 6t.
  for (int k = 0; k < 6; ++k) x[k] = std::pow(k * dt, 3);
  Eigen::VectorXd a = SecondDifference(x, dt);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(a[k], 6 * k * dt, 1e-10);
}

TEST(FiltersTest, CentralDifferenceOfSineConverges) {
  // Interior error of the central difference is h²/6 |x'''|; at the ends h²/3 |x'''|.
  const double dt = 1e-3;
  const int n = 2000;
  Eigen::MatrixXd x(n, 2);
  for (int k = 0; k < n; ++k) {
    x(k, 0) = std::sin(k * dt);
    x(k, 1) = std::cos(3 * k * dt);
  }
  Eigen::MatrixXd d = CentralDifference(x, dt);
  Eigen::MatrixXd dd = SecondDifference(x, dt);
  for (int k = 0; k < n; ++k) {
    EXPECT_NEAR(d(k, 0), std::cos(k * dt), dt * dt / 3 * 1.01);
    EXPECT_NEAR(d(k, 1), -3 * std::sin(3 * k * dt), 27 * dt * dt / 3 * 1.01);
    // Second difference: interior error h²/12 |x''''|, one-sided ends 11/12 h² |x''''|; the
    // 1e-6 allows for rounding (x / h² amplifies an ulp of x by 1e6).
    EXPECT_NEAR(dd(k, 0), -std::sin(k * dt), 11.0 / 12 * dt * dt * 1.01 + 1e-6);
  }
}

// The formula by hand on x = t² at uneven times.
TEST(FiltersTest, CentralDifferenceAtTimesFollowsTheFormula) {
  Eigen::VectorXd t(5), x(5);
  t << 0.0, 0.1, 0.3, 0.4, 0.6;
  x = t.array().square();
  const Eigen::VectorXd d = CentralDifferenceAtTimes(x, t);
  // t = 0.3: neighbours 0.1 and 0.4 give (0.16 − 0.01)/0.3 = 0.5.
  EXPECT_NEAR(d(2), 0.5, 1e-14);
  EXPECT_NEAR(d(0), 0.1, 1e-14);  // forward difference (0.01 − 0)/0.1
  t(3) = 0.3;
  try {
    CentralDifferenceAtTimes(x, t);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "time is not strictly increasing at sample 3 (0.3 after 0.3)");
  }
}

// Row s of ReadAhead(x, d) is x at s + d: whole rows for integer d, the linear interpolation
// between neighbours for a fractional one, the end rows held past either end.
TEST(FiltersTest, ReadAheadInterpolatesAndHoldsTheEnds) {
  Eigen::MatrixXd x(5, 2);
  x << 0, 10, 1, 20, 4, 30, 9, 40, 16, 50;
  Eigen::MatrixXd two(5, 2);
  two << 4, 30, 9, 40, 16, 50, 16, 50, 16, 50;
  EXPECT_EQ(ReadAhead(x, 2.0), two);
  Eigen::MatrixXd back(5, 2);
  back << 0, 10, 0, 10, 0, 10, 1, 20, 4, 30;
  EXPECT_EQ(ReadAhead(x, -2.0), back);
  Eigen::MatrixXd half(5, 2);
  half << 0.5, 15, 2.5, 25, 6.5, 35, 12.5, 45, 16, 50;
  EXPECT_EQ(ReadAhead(x, 0.5), half);
  Eigen::MatrixXd quarter_back(5, 2);
  quarter_back << 0, 10, 0.75, 17.5, 3.25, 27.5, 7.75, 37.5, 14.25, 47.5;
  EXPECT_EQ(ReadAhead(x, -1.25),
            (Eigen::MatrixXd(5, 2) << 0, 10, 0, 10, 0.75, 17.5, 3.25, 27.5, 7.75, 37.5).finished());
  EXPECT_EQ(ReadAhead(x, -0.25), quarter_back);
  EXPECT_EQ(ReadAhead(x, 0.0), x);
  EXPECT_EQ(ReadAhead(x, 99.0).row(0), x.row(4));
  EXPECT_THROW(ReadAhead(x, std::nan("")), Error);
}

TEST(FiltersTest, DifferenceErrors) {
  try {
    CentralDifference(Eigen::Vector2d(1, 2), 0.1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "CentralDifference: needs at least 3 samples, got 2");
  }
  try {
    CentralDifference(Eigen::Vector3d(1, 2, 3), 0.0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "CentralDifference: dt must be > 0, got 0");
  }
  EXPECT_THROW(SecondDifference(Eigen::Vector3d(1, 2, 3), 0.1), Error);
}

TEST(FiltersTest, SavgolMatchesScipy) {
  const Eigen::VectorXd x = X();
  SavgolOptions o;
  o.window = 7;
  o.order = 2;
  ExpectClose(SavgolCoefficients(o), kCoeffs7x2, 1e-13);
  ExpectClose(SavitzkyGolay(x, o), kSg7x2Interp, 1e-12);
  o.mode = SavgolMode::kNearest;
  ExpectClose(SavitzkyGolay(x, o), kSg7x2Nearest, 1e-12);
  o = SavgolOptions{5, 3, 1, 0.01, SavgolMode::kInterp};
  ExpectClose(SavitzkyGolay(x, o), kSg5x3D1Interp, 1e-12);
  o = SavgolOptions{9, 4, 2, 0.5, SavgolMode::kInterp};
  ExpectClose(SavitzkyGolay(x, o), kSg9x4D2Interp, 1e-12);
}

TEST(FiltersTest, SavgolErrors) {
  SavgolOptions o;
  o.window = 4;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "savgol window must be odd and >= 1, got 4");
  o.window = 5;
  o.order = 5;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "savgol order must be in [0, window), got 5 for window 5");
  o.order = 2;
  try {
    SavitzkyGolay(Eigen::Vector3d(1, 2, 3), o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "savgol mode interp needs at least window = 5 samples, got 3");
  }
}

TEST(FiltersTest, ButterworthAndZiMatchAlgorithmsMd) {
  const Filter f = ButterworthLowPass2(10.0, 100.0);
  ExpectClose(f.b, {0.06745527388907192, 0.13491054777814385, 0.06745527388907192}, 1e-15);
  ExpectClose(f.a, {1.0, -1.1429805025399011, 0.41280159809618877}, 1e-15);
  ExpectClose(LFilterZi(f), {0.9325447261109282, -0.3453463242071169}, 1e-14);
  ExpectClose(LFilter(f, X()), kLFilter, 1e-14);
  try {
    ButterworthLowPass2(50.0, 100.0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "Butterworth: need 0 < cut-off < sample rate / 2, got 50 Hz at 100 Hz");
  }
}

TEST(FiltersTest, FiltFiltMatchesScipy) {
  const Filter f = ButterworthLowPass2(10.0, 100.0);
  const Eigen::VectorXd x = X();
  Eigen::VectorXd y = FiltFilt(f, x);
  ExpectClose(y, kFf9, 1e-12);
  // The four values printed in algorithms.md §7.
  EXPECT_NEAR(y[0], 0.30453736967389217, 1e-12);
  EXPECT_NEAR(y[1], 0.6181194826229467, 1e-12);
  EXPECT_NEAR(y[9], 0.19004094144149378, 1e-12);
  EXPECT_NEAR(y[19], 1.6624691506669131, 1e-12);
  ExpectClose(FiltFilt(f, x, 6), kFf6, 1e-12);
  ExpectClose(FiltFilt(f, x, 0), kFf0, 1e-12);
  ExpectClose(FiltFilt(Filter{Vec(kB4), Vec(kA4)}, x), kFf4, 1e-12);
  // Columns are filtered independently.
  Eigen::MatrixXd two(20, 2);
  two.col(0) = x;
  two.col(1) = 2 * x;
  Eigen::MatrixXd y2 = FiltFilt(f, two);
  ExpectClose(y2.col(0), kFf9, 1e-12);
  ExpectClose(y2.col(1) / 2, kFf9, 1e-12);
  try {
    FiltFilt(f, x.head(9));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "filtfilt: the signal needs more than pad = 9 samples, got 9");
  }
}

}  // namespace
}  // namespace dynid::data
