#include "dynid/stats/anova.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dynid/core/error.h"
#include "stats/test_paths.h"
#include "stats/temp_file.h"

namespace dynid::stats {
namespace {

using testing::UnequalExample;  // algorithms.md §2

TEST(AnovaTest, UnequalGroupsMatchReference) {
  const AnovaTable t = OneWayAnova(UnequalExample());
  EXPECT_EQ(t.df_between, 3);
  EXPECT_EQ(t.df_within, 15);
  EXPECT_NEAR(t.f, 35.6783035773545, 1e-12);
  EXPECT_NEAR(t.p / 4.548788705251582e-07, 1.0, 1e-12);
  EXPECT_NEAR(t.ms_within, 0.0528666666666667, 1e-15);
  EXPECT_NEAR(t.ss_between, 5.658578947368421, 1e-14);
  EXPECT_NEAR(t.ss_within, 0.793, 1e-14);
  EXPECT_NEAR(t.means[2], 5.55, 1e-15);
  EXPECT_EQ(t.n[2], 6u);
}

TEST(AnovaTest, BadInputThrows) {
  const auto expect_message = [](const auto& groups, const char* message) {
    try {
      OneWayAnova(groups);
      FAIL() << "expected an error";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), message);
    }
  };
  expect_message(std::vector<std::vector<double>>{{1.0, 2.0}},
                 "ANOVA: needs at least 2 groups, got 1");
  expect_message(std::vector<std::vector<double>>{{1.0, 2.0}, {}}, "ANOVA: group 2 is empty");
  expect_message(std::vector<std::vector<double>>{{1.0}, {2.0}},
                 "ANOVA: needs more values (2) than groups (2) for a within-group variance");
  expect_message(std::vector<Group>{{"x", {1.0, 2.0}}, {"y", {}}}, "ANOVA: group 'y' is empty");
}

// ---- NIST StRD one-way ANOVA sets (nist/anova/*.dat, certified values inside each file) ----

struct NistAnova {
  int df_between = 0, df_within = 0;
  long double ss_between = 0, ms_between = 0, f = 0, ss_within = 0, ms_within = 0, r2 = 0,
              residual_sd = 0;
  std::map<long, std::vector<long double>> data;  // treatment → responses, as long double text
  // The same responses minus the integer part of the first one, subtracted exactly in decimal
  // text (integer parts as integers), then rounded once to double: a shift leaves every
  // certified value unchanged, and isolates the algorithm's error from the input's rounding.
  std::map<long, std::vector<double>> shifted;
};

std::vector<std::string> Tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> tokens;
  for (std::string t; in >> t;) tokens.push_back(t);
  return tokens;
}

// Reads the certified table (lines "Between …" and "Within …", "Certified R-Squared",
// "Standard Deviation") and the data block whose line range the header states
// ("Data   (lines 61 to 249)").
NistAnova ReadNist(const std::string& name) {
  const std::string path = testing::SharedDir() + "/reference/nist/anova/" + name + ".dat";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  NistAnova set;
  int first = 0, last = 0;
  for (const std::string& line : lines) {
    const auto t = Tokens(line);
    if (t.empty()) continue;
    if (first == 0 && t.size() >= 5 && t[0] == "Data" && t[1] == "(lines") {
      first = std::stoi(t[2]);
      last = std::stoi(t[4].substr(0, t[4].find(')')));
    } else if (t[0] == "Between" && t.size() >= 6) {
      const std::size_t n = t.size();
      set.df_between = std::stoi(t[n - 4]);
      set.ss_between = std::strtold(t[n - 3].c_str(), nullptr);
      set.ms_between = std::strtold(t[n - 2].c_str(), nullptr);
      set.f = std::strtold(t[n - 1].c_str(), nullptr);
    } else if (t[0] == "Within" && t.size() >= 5) {
      const std::size_t n = t.size();
      set.df_within = std::stoi(t[n - 3]);
      set.ss_within = std::strtold(t[n - 2].c_str(), nullptr);
      set.ms_within = std::strtold(t[n - 1].c_str(), nullptr);
    } else if (t.size() == 3 && t[0] == "Certified" && t[1] == "R-Squared") {
      set.r2 = std::strtold(t[2].c_str(), nullptr);
    } else if (t.size() == 3 && t[0] == "Standard" && t[1] == "Deviation") {
      set.residual_sd = std::strtold(t[2].c_str(), nullptr);
    }
  }
  if (first == 0 || set.df_within == 0 || set.r2 == 0 || set.residual_sd == 0) {
    throw std::runtime_error(path + ": certified values or data range not found");
  }
  long long offset = 0;
  for (int i = first; i <= last; ++i) {
    const auto t = Tokens(lines.at(i - 1));
    if (t.size() != 2) throw std::runtime_error(path + ": bad data line " + std::to_string(i));
    set.data[std::stol(t[0])].push_back(std::strtold(t[1].c_str(), nullptr));
    const std::string& text = t[1];
    const std::size_t dot = text.find('.');
    const long long integer = std::stoll(text.substr(0, dot));
    if (i == first) offset = integer;
    const double fraction =
        dot == std::string::npos ? 0.0 : std::strtod(text.substr(dot).c_str(), nullptr);
    if (integer < 0) throw std::runtime_error(path + ": negative data not handled by the shift");
    set.shifted[std::stol(t[0])].push_back(static_cast<double>(integer - offset) + fraction);
  }
  return set;
}

// NIST's log relative error: the number of correct significant digits (15 when exact).
double Digits(double value, long double certified) {
  const long double error = std::fabs(static_cast<long double>(value) - certified);
  if (error == 0) return 15.0;
  const double lre = -std::log10(static_cast<double>(error / std::fabs(certified)));
  return std::min(lre, 15.0);
}

struct Reached {
  double f, ss_between, ss_within, ms_between, ms_within, r2, residual_sd;
  double Min() const {
    return std::min({f, ss_between, ss_within, ms_between, ms_within, r2, residual_sd});
  }
};

template <typename Scalar, typename Values>
Reached RunNist(const NistAnova& set, const Values& data) {
  std::vector<std::vector<Scalar>> groups;
  for (const auto& [treatment, values] : data) {
    groups.emplace_back(values.begin(), values.end());  // long double → Scalar
  }
  const AnovaTable t = OneWayAnova(groups);
  EXPECT_EQ(t.df_between, set.df_between);
  EXPECT_EQ(t.df_within, set.df_within);
  return {Digits(t.f, set.f),
          Digits(t.ss_between, set.ss_between),
          Digits(t.ss_within, set.ss_within),
          Digits(t.ms_between, set.ms_between),
          Digits(t.ms_within, set.ms_within),
          Digits(t.r2, set.r2),
          Digits(t.residual_sd, set.residual_sd)};
}

struct NistCase {
  const char* name;
  double min_f_digits_double;     // F, data parsed as double
  double min_digits_double;       // every certified value, data parsed as double
  double min_digits_long_double;  // every certified value, data parsed as long double
  double min_digits_shifted;      // every certified value, data shifted exactly, in double
};

class NistAnovaTest : public ::testing::TestWithParam<NistCase> {};

// Lower and average difficulty sets: at least 9 digits on F (and on every other certified
// value). SmLs07–09 (higher difficulty, 13 constant leading digits): double input cannot hold
// the data (spacing 1.2e-4 at 1e12 against deviations of 0.1), so the digits asserted there are
// those measured, with a margin of ~0.5 digit; long double input restores most of them.
TEST_P(NistAnovaTest, ReachesCertifiedDigits) {
  const NistCase c = GetParam();
  const NistAnova set = ReadNist(c.name);
  const Reached d = RunNist<double>(set, set.data);
  const Reached l = RunNist<long double>(set, set.data);
  const Reached s = RunNist<double>(set, set.shifted);
  std::printf(
      "%-8s double: F %.1f SSB %.1f SSW %.1f MSB %.1f MSW %.1f R2 %.1f SD %.1f | "
      "long double: F %.1f SSB %.1f SSW %.1f R2 %.1f SD %.1f | shifted: F %.1f min %.1f\n",
      c.name, d.f, d.ss_between, d.ss_within, d.ms_between, d.ms_within, d.r2, d.residual_sd, l.f,
      l.ss_between, l.ss_within, l.r2, l.residual_sd, s.f, s.Min());
  EXPECT_GE(d.f, c.min_f_digits_double);
  EXPECT_GE(d.Min(), c.min_digits_double);
  EXPECT_GE(l.Min(), c.min_digits_long_double);
  EXPECT_GE(s.Min(), c.min_digits_shifted);
}

// Digits measured (release build, x86-64 80-bit long double), min over F, SSB, SSW, MSB, MSW,
// R², residual SD — double / long double / shifted double:
//   SiRstv 13.1/14.7/14.7, SmLs01–03 15/15/15, AtmWtAg 10.2/12.7/11.6 (F 10.2),
//   SmLs04 10.1/12.6/15 (F 10.4), SmLs05–06 9.9/12.6/15 (F 10.2),
//   SmLs07 4.0/6.6/15 (F 4.4), SmLs08–09 3.9/6.6/15 (F 4.2).
// Thresholds: those, ~0.5 digit lower; F >= 9 on every lower/average-difficulty set.
INSTANTIATE_TEST_SUITE_P(
    Nist, NistAnovaTest,
    ::testing::Values(NistCase{"SiRstv", 9, 12.5, 14, 14}, NistCase{"SmLs01", 9, 14, 14, 14},
                      NistCase{"SmLs02", 9, 14, 14, 14}, NistCase{"SmLs03", 9, 14, 14, 14},
                      NistCase{"AtmWtAg", 9, 9.5, 12, 11}, NistCase{"SmLs04", 9, 9.5, 12, 14},
                      NistCase{"SmLs05", 9, 9.4, 12, 14}, NistCase{"SmLs06", 9, 9.4, 12, 14},
                      NistCase{"SmLs07", 3.9, 3.5, 6, 14}, NistCase{"SmLs08", 3.7, 3.4, 6, 14},
                      NistCase{"SmLs09", 3.7, 3.4, 6, 14}),
    [](const ::testing::TestParamInfo<NistCase>& param_info) {
      return std::string(param_info.param.name);
    });

}  // namespace
}  // namespace dynid::stats
