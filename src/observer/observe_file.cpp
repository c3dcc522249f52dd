#include "dynid/observer/observe_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/core/read_file.h"
#include "dynid/data/reader.h"
#include "dynid/io/atomic_file.h"
#include "dynid/observer/momentum_observer.h"

namespace dynid::observer {

void StribeckJointModel::Friction(const Eigen::VectorXd& /*q*/, const Eigen::VectorXd& qd,
                                  Eigen::VectorXd* tau_f) const {
  const double v = qd(0);
  const double s = p_.sign_epsilon > 0.0 ? std::tanh(v / p_.sign_epsilon)
                                         : (v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0));
  const double stribeck =
      p_.v_s > 0.0 ? (p_.f_s - p_.f_c) * std::exp(-std::pow(std::abs(v / p_.v_s), p_.delta)) : 0.0;
  tau_f->resize(1);
  (*tau_f)(0) = (p_.f_c + stribeck) * s + p_.f_v * v + p_.offset;
}

bool ObserveFileOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& e) {
    if (error != nullptr) *error = e;
    return false;
  };
  if (data.empty()) return fail("--data must name a recording");
  if (!(model.inertia > 0.0) || !std::isfinite(model.inertia)) {
    return fail(fmt::format("the inertia must be positive, got {}", model.inertia));
  }
  for (const double v : {model.f_c, model.f_v, model.f_s, model.v_s, model.delta}) {
    if (!std::isfinite(v)) return fail("friction parameters must be finite");
  }
  if (model.sign_epsilon < 0.0) return fail("--sign-epsilon must be >= 0 (0: sgn)");
  if (!(gain > 0.0)) return fail(fmt::format("--gain must be positive, got {}", gain));
  if (dt < 0.0) return fail("--dt must be >= 0 (0: from the recording)");
  if (threshold < 0.0) return fail("--threshold must be >= 0 (0: no contact detection)");
  if (!std::isfinite(scale) || scale == 0.0) return fail("--scale must be finite and non-zero");
  return true;
}

nlohmann::ordered_json ObserveFileSummary::ToJson() const {
  nlohmann::ordered_json j = {{"samples", samples}, {"dt", dt}};
  if (std::isfinite(rmse)) {
    j["rmse"] = rmse;
    j["r2"] = r2;
  }
  j["contact"] = contact;
  if (contact) j["contact_time"] = contact_time;
  return j;
}

std::string ObserveFileSummary::Report() const {
  std::string s = fmt::format("momentum observer: {} samples, dt = {:.6g} s\n", samples, dt);
  if (std::isfinite(rmse)) {
    s += fmt::format("against the measured external torque: RMSE {:.6g}, R2 {:.6f}\n", rmse, r2);
  }
  if (contact) s += fmt::format("contact at t = {:.6g} s\n", contact_time);
  return s;
}

void ReadIdentifiedParameters(const std::string& path, StribeckJointModel::Parameters* model) {
  const std::string text = ReadFileText(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not JSON: {}", path, e.what()));
  }
  if (!j.contains("parameters") || !j["parameters"].is_object()) {
    throw Error(
        fmt::format("{}: no \"parameters\" object (a `dynid identify --json` result of "
                    "a single joint)",
                    path));
  }
  const nlohmann::json& p = j["parameters"];
  auto get = [&](const char* name, bool required, double* out) {
    if (!p.contains(name)) {
      if (required) {
        throw Error(
            fmt::format("{}: parameters.{} missing (single-joint identification)", path, name));
      }
      return false;
    }
    const nlohmann::json& v = p[name].is_object() ? p[name]["value"] : p[name];
    if (!v.is_number()) throw Error(fmt::format("{}: parameters.{} is not a number", path, name));
    *out = v.get<double>();
    return true;
  };
  get("I", true, &model->inertia);
  get("f_c", true, &model->f_c);
  get("f_v", true, &model->f_v);
  if (!get("f_s", false, &model->f_s)) model->f_s = model->f_c;  // Coulomb–viscous
  get("v_s", false, &model->v_s);
  get("delta", false, &model->delta);
  get("offset", false, &model->offset);
}

ObserveFileSummary ObserveFile(const ObserveFileOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(error);
  data::ReadOptions ro;
  ro.on_bad_row = options.on_bad_row;
  ro.dt = options.dt;
  data::ReadSummary rs;
  const data::Dataset ds = data::ReadDataset({options.data}, ro, &rs);
  if (ds.trajectories.size() != 1) {
    throw Error(fmt::format("{}: {} trajectories; dynid observe takes one recording", options.data,
                            ds.trajectories.size()));
  }
  const data::Trajectory& t = ds.trajectories.front();
  if (!(t.dt > 0.0)) {
    throw Error(
        fmt::format("{}: no sampling period (no t column, no estimate): give --dt", options.data));
  }
  const Eigen::VectorXd q = t.Column(options.q), qd = t.Column(options.qd),
                        tau = t.Column(options.tau);
  Eigen::VectorXd ext;
  if (!options.external.empty()) ext = t.Column(options.external);

  const StribeckJointModel model(options.model);
  MomentumObserverOptions mo;
  mo.gain = Eigen::VectorXd::Constant(1, options.gain);
  mo.dt = t.dt;
  if (options.threshold > 0.0) {
    mo.threshold = Eigen::VectorXd::Constant(1, options.threshold / std::abs(options.scale));
  }
  if (!mo.IsValid(1, &error)) throw Error(fmt::format("{}: {}", options.data, error));
  const ObserverRun run = RunMomentumObserver(model, mo, q, qd, tau);

  ObserveFileSummary s;
  s.samples = static_cast<std::int64_t>(q.size());
  s.dt = t.dt;
  s.contact = run.contact;
  s.contact_time = run.contact_time;
  const Eigen::VectorXd r = run.r.col(0) * options.scale;
  s.rmse = s.r2 = std::numeric_limits<double>::quiet_NaN();
  if (ext.size() > 0) {
    const double sse = (r - ext).squaredNorm();
    const double sst = (ext.array() - ext.mean()).matrix().squaredNorm();
    s.rmse = std::sqrt(sse / static_cast<double>(ext.size()));
    s.r2 = sst > 0.0 ? 1.0 - sse / sst : std::numeric_limits<double>::quiet_NaN();
  }
  if (!options.out.empty()) {
    std::string csv = ext.size() > 0 ? "t,r,r_scaled," + options.external + "\n" : "t,r,r_scaled\n";
    for (Eigen::Index k = 0; k < r.size(); ++k) {
      csv +=
          fmt::format("{:.17g},{:.17g},{:.17g}", static_cast<double>(k) * t.dt, run.r(k, 0), r(k));
      csv += ext.size() > 0 ? fmt::format(",{:.17g}\n", ext(k)) : std::string("\n");
    }
    io::WriteFileAtomic(options.out, csv);
  }
  return s;
}

}  // namespace dynid::observer

namespace dynid::observer {
namespace {

// Every k-th sample, so that a series keeps at most `limit` points.
plot::Series Thinned(const std::string& label, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                     Eigen::Index limit) {
  plot::Series s{label, {}, {}, {}, "line"};
  const Eigen::Index k = std::max<Eigen::Index>(1, (x.size() + limit - 1) / limit);
  for (Eigen::Index i = 0; i < x.size(); i += k) {
    if (!std::isfinite(y(i))) continue;  // a sample the estimate has no value for
    s.x.push_back(x(i));
    s.y.push_back(y(i));
  }
  return s;
}

data::Trajectory ReadOne(const std::string& path) {
  data::ReadOptions ro;
  data::Dataset d = data::ReadDataset({path}, ro, nullptr);
  if (d.trajectories.size() != 1) {
    throw Error(fmt::format("{}: expected one recording, found {}", path, d.trajectories.size()));
  }
  return std::move(d.trajectories.front());
}

}  // namespace

std::vector<plot::Figure> ObserverFigures(const std::string& residual_csv,
                                          const std::vector<EstimateCsv>& estimates) {
  constexpr Eigen::Index kPoints = 5000;
  const data::Trajectory r = ReadOne(residual_csv);
  if (r.FindColumn("t") < 0 || r.FindColumn("r_scaled") < 0) {
    throw Error(
        fmt::format("{}: expected the columns t and r_scaled (dynid observe --out writes "
                    "them)",
                    residual_csv));
  }
  const Eigen::VectorXd t = r.Column("t");
  // The measured external torque: the column after t, r, r_scaled, if any.
  const bool measured = r.columns.size() > 3;
  const Eigen::VectorXd external = measured ? r.values.col(3) : Eigen::VectorXd();
  std::vector<std::pair<std::string, Eigen::VectorXd>> series = {{"MOB", r.Column("r_scaled")}};
  for (const EstimateCsv& e : estimates) {
    const data::Trajectory p = ReadOne(e.path);
    Eigen::Index pred = -1;
    for (size_t c = 0; c < p.columns.size(); ++c) {
      const std::string& name = p.columns[c];
      if (pred < 0 && name.size() > 5 && name.compare(name.size() - 5, 5, "_pred") == 0) {
        pred = static_cast<Eigen::Index>(c);
      }
    }
    if (p.FindColumn("row") < 0 || pred < 0) {
      throw Error(
          fmt::format("{}: expected the columns row and <output>_pred (dynid predict "
                      "writes them)",
                      e.path));
    }
    // On the residual file's samples: rows the model did not predict (window edges) are NaN.
    Eigen::VectorXd y =
        Eigen::VectorXd::Constant(t.size(), std::numeric_limits<double>::quiet_NaN());
    const Eigen::VectorXd rows = p.Column("row");
    for (Eigen::Index i = 0; i < rows.size(); ++i) {
      const auto k = static_cast<Eigen::Index>(std::llround(rows(i)));
      if (k < 0 || k >= t.size()) {
        throw Error(fmt::format("{}: row {} is outside the {} samples of {}", e.path, k, t.size(),
                                residual_csv));
      }
      y(k) = p.values(i, pred);
    }
    series.emplace_back(e.label, std::move(y));
  }
  plot::Figure f;
  f.file = "external_torque";
  f.title = fmt::format("External torque estimates ({})",
                        std::filesystem::path(residual_csv).filename().string());
  f.columns = 1;
  plot::Panel values{"estimates", "t [s]", "external torque", false, false, {}, {}};
  if (measured) values.series.push_back(Thinned("measured", t, external, kPoints));
  for (const auto& [label, y] : series) values.series.push_back(Thinned(label, t, y, kPoints));
  f.panels.push_back(std::move(values));
  if (measured) {
    plot::Panel errors{"estimate − measured", "t [s]", "error", false, false, {}, {}};
    for (const auto& [label, y] : series) {
      errors.series.push_back(Thinned(label, t, y - external, kPoints));
    }
    f.panels.push_back(std::move(errors));
  }
  return {f};
}

}  // namespace dynid::observer
