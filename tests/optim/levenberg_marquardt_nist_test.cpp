// Before any Eigen include (see the header).
#include "optim/avx512_warnings_internal.h"

// NIST StRD nonlinear least-squares problems (certified values: NIST ITL, files in
// shared/reference/nist/nonlinear/) solved with the scaled Levenberg–Marquardt mode, and with
// Ceres Solver 2.1 (Debian) on the very same residuals and analytic Jacobians as a peer check.
// Success criterion of Ceres's examples/nist.cc: every parameter matches the certified value in
// at least 4 significant digits, LRE = −log10(|x − c| / |c|) ≥ 4.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include "dynid/optim/levenberg_marquardt.h"

namespace dynid::optim {
namespace {

struct NistProblem {
  std::string name;
  std::vector<std::vector<double>> x;  // predictors per observation
  std::vector<double> y;
  std::vector<double> start1, start2, certified, certified_sd;
  double residual_ss = 0.0;
};

// Reads a StRD .dat file: dataset name, the "b<k> = start1 start2 certified sd" lines, the
// residual sum of squares, and the observations after the last "Data:" line (y first).
NistProblem ParseNist(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  NistProblem p;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  const std::regex name_re(R"(^Dataset Name:\s+(\S+))");
  const std::regex param_re(R"(^\s*b(\d+)\s*=\s*(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$)");
  const std::regex ss_re(R"(^Residual Sum of Squares:\s+(\S+))");
  const std::regex nobs_re(R"(^Number of Observations:\s+(\d+))");
  size_t data_line = 0;
  int num_observations = -1;
  std::smatch m;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (std::regex_search(line, m, name_re)) p.name = m[1];
    if (std::regex_match(line, m, param_re)) {
      if (std::stoi(m[1]) != static_cast<int>(p.start1.size()) + 1)
        throw std::runtime_error(path + ": parameters out of order");
      p.start1.push_back(std::stod(m[2]));
      p.start2.push_back(std::stod(m[3]));
      p.certified.push_back(std::stod(m[4]));
      p.certified_sd.push_back(std::stod(m[5]));
    }
    if (std::regex_search(line, m, ss_re)) p.residual_ss = std::stod(m[1]);
    if (std::regex_search(line, m, nobs_re)) num_observations = std::stoi(m[1]);
    if (line.rfind("Data:", 0) == 0) data_line = i;
  }
  for (size_t i = data_line + 1; i < lines.size(); ++i) {
    std::istringstream row(lines[i]);
    std::vector<double> v;
    for (double value; row >> value;) v.push_back(value);
    if (v.empty()) continue;
    p.y.push_back(v[0]);
    p.x.emplace_back(v.begin() + 1, v.end());
  }
  if (p.name.empty() || p.start1.empty() || p.residual_ss <= 0 ||
      static_cast<int>(p.y.size()) != num_observations) {
    throw std::runtime_error(path + ": not a StRD nonlinear file");
  }
  return p;
}

// f(x, b) and its gradient ∂f/∂b for one observation.
using ModelFunction =
    std::function<double(const std::vector<double>& x, const double* b, double* grad)>;
struct NistModel {
  int num_parameters;
  ModelFunction f;
  bool log_response = false;  // Nelson: the model is for log(y)
};

constexpr double kPi = 3.141592653589793238462643383279;  // the value Roszman1.dat prescribes

// Model formulas copied from each file's "Model:" header; derivatives by hand, checked against
// central differences below.
const std::map<std::string, NistModel>& Models() {
  // y = b1*(1-exp[-b2*x])
  static const ModelFunction kExpRise = [](const std::vector<double>& xs, const double* b,
                                           double* g) {
    const double x = xs[0], E = std::exp(-b[1] * x);
    g[0] = 1 - E;
    g[1] = b[0] * x * E;
    return b[0] * (1 - E);
  };
  // y = exp(-b1*x)/(b2+b3*x)
  static const ModelFunction kChwirut = [](const std::vector<double>& xs, const double* b,
                                           double* g) {
    const double x = xs[0], E = std::exp(-b[0] * x), D = b[1] + b[2] * x;
    g[0] = -x * E / D;
    g[1] = -E / (D * D);
    g[2] = -x * E / (D * D);
    return E / D;
  };
  // y = b1*exp(-b2*x) + b3*exp(-(x-b4)**2/b5**2) + b6*exp(-(x-b7)**2/b8**2)
  static const ModelFunction kGauss = [](const std::vector<double>& xs, const double* b,
                                         double* g) {
    const double x = xs[0], E = std::exp(-b[1] * x);
    const double u = x - b[3], G1 = std::exp(-u * u / (b[4] * b[4]));
    const double v = x - b[6], G2 = std::exp(-v * v / (b[7] * b[7]));
    g[0] = E;
    g[1] = -b[0] * x * E;
    g[2] = G1;
    g[3] = b[2] * G1 * 2 * u / (b[4] * b[4]);
    g[4] = b[2] * G1 * 2 * u * u / (b[4] * b[4] * b[4]);
    g[5] = G2;
    g[6] = b[5] * G2 * 2 * v / (b[7] * b[7]);
    g[7] = b[5] * G2 * 2 * v * v / (b[7] * b[7] * b[7]);
    return b[0] * E + b[2] * G1 + b[5] * G2;
  };
  // y = b1*exp(-b2*x) + b3*exp(-b4*x) + b5*exp(-b6*x)
  static const ModelFunction kLanczos = [](const std::vector<double>& xs, const double* b,
                                           double* g) {
    const double x = xs[0];
    double y = 0;
    for (int k = 0; k < 3; ++k) {
      const double E = std::exp(-b[2 * k + 1] * x);
      g[2 * k] = E;
      g[2 * k + 1] = -b[2 * k] * x * E;
      y += b[2 * k] * E;
    }
    return y;
  };
  // y = (b1 + b2*x + ... + b_{d+1}*x**d) / (1 + b_{d+2}*x + ... + b_{2d+1}*x**d)
  static const auto kRational = [](int d) {
    return [d](const std::vector<double>& xs, const double* b, double* g) {
      const double x = xs[0];
      double N = 0, D = 1, xk = 1;
      for (int k = 0; k <= d; ++k, xk *= x) N += b[k] * xk;
      xk = x;
      for (int k = 1; k <= d; ++k, xk *= x) D += b[d + k] * xk;
      xk = 1;
      for (int k = 0; k <= d; ++k, xk *= x) g[k] = xk / D;
      xk = x;
      for (int k = 1; k <= d; ++k, xk *= x) g[d + k] = -N * xk / (D * D);
      return N / D;
    };
  };

  static const std::map<std::string, NistModel> models = {
      {"Misra1a", {2, kExpRise}},
      {"BoxBOD", {2, kExpRise}},
      {"Chwirut1", {3, kChwirut}},
      {"Chwirut2", {3, kChwirut}},
      {"Gauss1", {8, kGauss}},
      {"Gauss2", {8, kGauss}},
      {"Gauss3", {8, kGauss}},
      {"Lanczos1", {6, kLanczos}},
      {"Lanczos2", {6, kLanczos}},
      {"Lanczos3", {6, kLanczos}},
      {"Hahn1", {7, kRational(3)}},
      {"Thurber", {7, kRational(3)}},
      {"Kirby2", {5, kRational(2)}},
      // y = b1*x**b2
      {"DanWood",
       {2,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], P = std::pow(x, b[1]);
          g[0] = P;
          g[1] = b[0] * P * std::log(x);
          return b[0] * P;
        }}},
      // y = b1 * (1-(1+b2*x/2)**(-2))
      {"Misra1b",
       {2,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], u = 1 + b[1] * x / 2;
          g[0] = 1 - 1 / (u * u);
          g[1] = b[0] * x / (u * u * u);
          return b[0] * (1 - 1 / (u * u));
        }}},
      // y = b1 * (1-(1+2*b2*x)**(-.5))
      {"Misra1c",
       {2,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], u = 1 + 2 * b[1] * x, s = std::sqrt(u);
          g[0] = 1 - 1 / s;
          g[1] = b[0] * x / (u * s);
          return b[0] * (1 - 1 / s);
        }}},
      // y = b1*b2*x*((1+b2*x)**(-1))
      {"Misra1d",
       {2,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], u = 1 + b[1] * x;
          g[0] = b[1] * x / u;
          g[1] = b[0] * x / (u * u);
          return b[0] * b[1] * x / u;
        }}},
      // y = b1 * (b2+x)**(-1/b3)
      {"Bennett5",
       {3,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], u = b[1] + x, P = std::pow(u, -1 / b[2]);
          g[0] = P;
          g[1] = -b[0] * P / (b[2] * u);
          g[2] = b[0] * P * std::log(u) / (b[2] * b[2]);
          return b[0] * P;
        }}},
      // y = b1 + b2*cos(2*pi*x/12) + b3*sin(2*pi*x/12) + b5*cos(2*pi*x/b4) + b6*sin(2*pi*x/b4)
      //        + b8*cos(2*pi*x/b7) + b9*sin(2*pi*x/b7)
      {"ENSO",
       {9,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], t1 = 2 * kPi * x / 12, t4 = 2 * kPi * x / b[3],
                       t7 = 2 * kPi * x / b[6];
          g[0] = 1;
          g[1] = std::cos(t1);
          g[2] = std::sin(t1);
          g[4] = std::cos(t4);
          g[5] = std::sin(t4);
          g[3] = (-b[4] * std::sin(t4) + b[5] * std::cos(t4)) * (-t4 / b[3]);
          g[7] = std::cos(t7);
          g[8] = std::sin(t7);
          g[6] = (-b[7] * std::sin(t7) + b[8] * std::cos(t7)) * (-t7 / b[6]);
          return b[0] + b[1] * g[1] + b[2] * g[2] + b[4] * g[4] + b[5] * g[5] + b[7] * g[7] +
                 b[8] * g[8];
        }}},
      // y = (b1/b2) * exp[-0.5*((x-b3)/b2)**2]
      {"Eckerle4",
       {3,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], z = (x - b[2]) / b[1], E = std::exp(-0.5 * z * z);
          g[0] = E / b[1];
          g[1] = b[0] * E * (z * z - 1) / (b[1] * b[1]);
          g[2] = b[0] * E * z / (b[1] * b[1]);
          return b[0] / b[1] * E;
        }}},
      // y = b1*(x**2+x*b2) / (x**2+x*b3+b4)
      {"MGH09",
       {4,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], N = x * x + x * b[1], D = x * x + x * b[2] + b[3];
          g[0] = N / D;
          g[1] = b[0] * x / D;
          g[2] = -b[0] * N * x / (D * D);
          g[3] = -b[0] * N / (D * D);
          return b[0] * N / D;
        }}},
      // y = b1 * exp[b2/(x+b3)]
      {"MGH10",
       {3,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], u = x + b[2], E = std::exp(b[1] / u);
          g[0] = E;
          g[1] = b[0] * E / u;
          g[2] = -b[0] * E * b[1] / (u * u);
          return b[0] * E;
        }}},
      // y = b1 + b2*exp[-x*b4] + b3*exp[-x*b5]
      {"MGH17",
       {5,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], E4 = std::exp(-x * b[3]), E5 = std::exp(-x * b[4]);
          g[0] = 1;
          g[1] = E4;
          g[2] = E5;
          g[3] = -b[1] * x * E4;
          g[4] = -b[2] * x * E5;
          return b[0] + b[1] * E4 + b[2] * E5;
        }}},
      // log[y] = b1 - b2*x1 * exp[-b3*x2]
      {"Nelson",
       {3,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double E = std::exp(-b[2] * xs[1]);
          g[0] = 1;
          g[1] = -xs[0] * E;
          g[2] = b[1] * xs[0] * xs[1] * E;
          return b[0] - b[1] * xs[0] * E;
        },
        true}},
      // y = b1 / (1+exp[b2-b3*x])
      {"Rat42",
       {3,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], E = std::exp(b[1] - b[2] * x), u = 1 + E;
          g[0] = 1 / u;
          g[1] = -b[0] * E / (u * u);
          g[2] = b[0] * x * E / (u * u);
          return b[0] / u;
        }}},
      // y = b1 / ((1+exp[b2-b3*x])**(1/b4))
      {"Rat43",
       {4,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], E = std::exp(b[1] - b[2] * x), u = 1 + E;
          const double P = std::pow(u, -1 / b[3]);
          g[0] = P;
          g[1] = -b[0] * P * E / (b[3] * u);
          g[2] = b[0] * P * E * x / (b[3] * u);
          g[3] = b[0] * P * std::log(u) / (b[3] * b[3]);
          return b[0] * P;
        }}},
      // y = b1 - b2*x - arctan[b3/(x-b4)]/pi. NIST's certified values need the two-argument
      // arctan atan2(b3, x-b4) (as Ceres's nist.cc has it): every x < b4 here, and the
      // one-argument atan gives residuals off by exactly 1 (residual SS 25.0005 instead of
      // 4.95e-4 at the certified parameters).
      {"Roszman1",
       {4,
        [](const std::vector<double>& xs, const double* b, double* g) {
          const double x = xs[0], d = x - b[3], q = d * d + b[2] * b[2];
          g[0] = 1;
          g[1] = -x;
          g[2] = -d / (kPi * q);
          g[3] = -b[2] / (kPi * q);
          return b[0] - b[1] * x - std::atan2(b[2], d) / kPi;
        }}},
  };
  return models;
}

// e_i = y_i − f(x_i, b) (or log y_i − f for Nelson), J = −∂f/∂b.
class NistResiduals : public ResidualFunction {
 public:
  NistResiduals(const NistProblem& problem, const NistModel& model)
      : problem_(problem), model_(model) {}
  int NumResiduals() const override { return static_cast<int>(problem_.y.size()); }
  int NumParameters() const override { return model_.num_parameters; }
  bool Evaluate(const Eigen::VectorXd& b, Eigen::VectorXd* e, Eigen::MatrixXd* J) const override {
    double g[16];
    for (int i = 0; i < NumResiduals(); ++i) {
      const double y = model_.log_response ? std::log(problem_.y[i]) : problem_.y[i];
      (*e)(i) = y - model_.f(problem_.x[i], b.data(), g);
      if (J != nullptr) {
        for (int j = 0; j < model_.num_parameters; ++j) (*J)(i, j) = -g[j];
      }
    }
    return true;
  }

 private:
  const NistProblem& problem_;
  const NistModel& model_;
};

// The same residuals as one Ceres residual block (Ceres Jacobians are row-major).
class CeresAdapter : public ceres::CostFunction {
 public:
  explicit CeresAdapter(const ResidualFunction& f) : f_(f), e_(f.NumResiduals()) {
    set_num_residuals(f.NumResiduals());
    mutable_parameter_block_sizes()->push_back(f.NumParameters());
    J_.resize(f.NumResiduals(), f.NumParameters());
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(parameters[0], f_.NumParameters());
    const bool want_j = jacobians != nullptr && jacobians[0] != nullptr;
    // Non-finite values are reported as failure, as dynid's solver treats them.
    if (!f_.Evaluate(b, &e_, want_j ? &J_ : nullptr) || !e_.allFinite()) return false;
    if (want_j && !J_.allFinite()) return false;
    Eigen::Map<Eigen::VectorXd>(residuals, f_.NumResiduals()) = e_;
    if (want_j) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          jacobians[0], f_.NumResiduals(), f_.NumParameters()) = J_;
    }
    return true;
  }

 private:
  const ResidualFunction& f_;
  mutable Eigen::VectorXd e_;
  mutable Eigen::MatrixXd J_;
};

// Minimum over parameters of the log relative error, capped to [0, 11] as examples/nist.cc does
// (the certified values carry 11 digits).
double MinLre(const Eigen::VectorXd& b, const std::vector<double>& certified) {
  double lre = 11.0;
  for (size_t j = 0; j < certified.size(); ++j) {
    const double e = -std::log10(std::fabs(b(j) - certified[j]) / std::fabs(certified[j]));
    lre = std::min(lre, std::max(0.0, std::min(11.0, std::isnan(e) ? 0.0 : e)));
  }
  return lre;
}

std::vector<NistProblem> LoadAll() {
  const std::filesystem::path dir =
      std::filesystem::path(DYNID_SHARED_DIR) / "reference" / "nist" / "nonlinear";
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".dat") files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  std::vector<NistProblem> problems;
  for (const std::string& f : files) problems.push_back(ParseNist(f));
  return problems;
}

const std::vector<NistProblem>& Problems() {
  static const std::vector<NistProblem> problems = LoadAll();
  return problems;
}

TEST(LevenbergMarquardtNistTest, AllFilesParseAndModelsReproduceCertifiedResidualSS) {
  ASSERT_EQ(Problems().size(), 27u);
  for (const NistProblem& p : Problems()) {
    SCOPED_TRACE(p.name);
    ASSERT_EQ(Models().count(p.name), 1u);
    const NistModel& model = Models().at(p.name);
    ASSERT_EQ(static_cast<int>(p.certified.size()), model.num_parameters);
    ASSERT_EQ(p.x[0].size(), p.name == "Nelson" ? 2u : 1u);
    // The certified parameters (11 digits) must give the certified residual sum of squares: this
    // checks each hand-written model formula independently of any solver.
    const NistResiduals f(p, model);
    Eigen::VectorXd e(f.NumResiduals());
    const Eigen::VectorXd b =
        Eigen::Map<const Eigen::VectorXd>(p.certified.data(), model.num_parameters);
    ASSERT_TRUE(f.Evaluate(b, &e, nullptr));
    EXPECT_NEAR(e.squaredNorm(), p.residual_ss, 1e-7 * p.residual_ss + 1e-18);
  }
}

TEST(LevenbergMarquardtNistTest, AnalyticJacobiansMatchCentralDifferences) {
  for (const NistProblem& p : Problems()) {
    const NistResiduals f(p, Models().at(p.name));
    const int m = f.NumResiduals(), n = f.NumParameters();
    for (const std::vector<double>* point : {&p.start1, &p.start2, &p.certified}) {
      const Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(point->data(), n);
      Eigen::VectorXd e(m), ep(m), em(m);
      Eigen::MatrixXd J(m, n);
      ASSERT_TRUE(f.Evaluate(b, &e, &J));
      for (int j = 0; j < n; ++j) {
        const double h = b(j) != 0 ? 1e-6 * std::fabs(b(j)) : 1e-6;
        Eigen::VectorXd bp = b, bm = b;
        bp(j) += h;
        bm(j) -= h;
        f.Evaluate(bp, &ep, nullptr);
        f.Evaluate(bm, &em, nullptr);
        const Eigen::VectorXd fd = (ep - em) / (2 * h);
        EXPECT_LE((fd - J.col(j)).norm(), 1e-6 * J.col(j).norm() + 1e-8)
            << p.name << " column b" << j + 1;
      }
    }
  }
}

struct Outcome {
  double lre = 0;
  int iterations = 0;
  double ss = 0;
};

// Tolerances as Ceres's examples/nist.cc sets them (machine epsilon, 10000 iterations), for both
// solvers; everything else is each solver's own LM default.
Outcome SolveDynid(const NistProblem& p, const std::vector<double>& start) {
  const NistResiduals f(p, Models().at(p.name));
  LevenbergMarquardtOptions options = ScaledLevenbergMarquardtOptions();
  options.epochs = 10000;
  options.function_tolerance = std::numeric_limits<double>::epsilon();
  options.parameter_tolerance = std::numeric_limits<double>::epsilon();
  options.record_history = false;
  Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(start.data(), f.NumParameters());
  LevenbergMarquardtSummary summary;
  Solve(options, {&f, nullptr}, &b, &summary);
  return {MinLre(b, p.certified), summary.num_epochs, summary.final_performance * f.NumResiduals()};
}

Outcome SolveCeres(const NistProblem& p, const std::vector<double>& start) {
  const NistResiduals f(p, Models().at(p.name));
  std::vector<double> b = start;
  ceres::Problem problem;
  problem.AddResidualBlock(new CeresAdapter(f), nullptr, b.data());
  ceres::Solver::Options options;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 10000;
  options.function_tolerance = std::numeric_limits<double>::epsilon();
  options.gradient_tolerance = std::numeric_limits<double>::epsilon();
  options.parameter_tolerance = std::numeric_limits<double>::epsilon();
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(b.data(), b.size());
  return {MinLre(x, p.certified), static_cast<int>(summary.iterations.size()) - 1,
          2 * summary.final_cost};
}

// Problems the scaled LM misses from start 1 (the far start), each explained in
// docs/optimizers.md:
// - BoxBOD: from b = (1, 1) the iterates settle where exp(-b2 x) has saturated (b2 large, b1 ≈
//   mean of y), a local minimum; Ceres fails it too.
// - MGH10: at epoch 8 (7 trials, μ jumps from 3e-6 to 2) the path enters the valley b1 → 0,
//   b2 → ∞, crawls there for ~4500 epochs until JᵀJ overflows and μ passes mu_max. Ceres
//   (Jacobi column scaling, QR on the augmented system instead of Cholesky of the normal
//   equations) takes another path and solves it in 364 iterations.
const std::set<std::string>& HardFromStart1() {
  static const std::set<std::string> hard = {"BoxBOD", "MGH10"};
  return hard;
}

TEST(LevenbergMarquardtNistTest, SolvesCertifiedProblemsLikeCeres) {
  constexpr double kMinLre = 4.0;
  const auto t0 = std::chrono::steady_clock::now();
  int dynid_solved[2] = {0, 0}, ceres_solved[2] = {0, 0};
  std::printf("%-9s | %-23s | %-23s | %s\n", "", "dynid LM (scaled)", "Ceres 2.1 LM", "certified");
  std::printf("%-9s | %5s %5s %5s %5s | %5s %5s %5s %5s | %s\n", "problem", "LRE1", "it1", "LRE2",
              "it2", "LRE1", "it1", "LRE2", "it2", "residual SS");
  for (const NistProblem& p : Problems()) {
    const Outcome d1 = SolveDynid(p, p.start1), d2 = SolveDynid(p, p.start2);
    const Outcome c1 = SolveCeres(p, p.start1), c2 = SolveCeres(p, p.start2);
    std::printf("%-9s | %5.1f %5d %5.1f %5d | %5.1f %5d %5.1f %5d | %.10e\n", p.name.c_str(),
                d1.lre, d1.iterations, d2.lre, d2.iterations, c1.lre, c1.iterations, c2.lre,
                c2.iterations, p.residual_ss);
    dynid_solved[0] += d1.lre >= kMinLre;
    dynid_solved[1] += d2.lre >= kMinLre;
    ceres_solved[0] += c1.lre >= kMinLre;
    ceres_solved[1] += c2.lre >= kMinLre;
    if (HardFromStart1().count(p.name) == 0) {
      EXPECT_GE(d1.lre, kMinLre) << p.name << " from start 1";
    }
    // Peer check: what Ceres solves from start 2 on the same residuals, dynid solves too.
    if (c2.lre >= kMinLre) {
      EXPECT_GE(d2.lre, kMinLre) << p.name << " start 2: Ceres solves it, dynid does not";
    }
    // A solved problem also reaches the certified residual sum of squares.
    if (d1.lre >= kMinLre) {
      EXPECT_NEAR(d1.ss, p.residual_ss, 1e-6 * p.residual_ss + 1e-18) << p.name;
    }
  }
  std::printf(
      "solved (LRE >= 4): dynid %d/27 from start 1, %d/27 from start 2; Ceres %d/27, "
      "%d/27\n",
      dynid_solved[0], dynid_solved[1], ceres_solved[0], ceres_solved[1]);
  EXPECT_GE(dynid_solved[0], 27 - static_cast<int>(HardFromStart1().size()));
  EXPECT_GE(dynid_solved[1], ceres_solved[1]);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("NIST wall time %.2f s\n", seconds);
}

}  // namespace
}  // namespace dynid::optim
