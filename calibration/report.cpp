// The calibration's statistics as JSON (for the geometry file) and as a readable report.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include <fstream>

#include "calibration/calibrate.h"
#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"

namespace radar::calib {
namespace {

using nlohmann::json;

json number(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

std::string mm(double m) { return std::isfinite(m) ? fmt::format("{:.3g} mm", 1e3 * m) : "undetermined"; }

}  // namespace

std::string CalibrationResult::fit_json() const {
  json j;
  j["message"] = message;
  j["reduced_chi2"] = number(reduced_chi2);
  j["parameters"] = parameters;
  j["rank"] = rank;
  j["undetermined"] = undetermined;
  j["poorly_determined"] = poorly_determined;
  j["poorly_determined_m"] = poorly_determined_m;
  j["iterations"] = iterations;
  json rms = json::array();
  for (double v : receiver_rms_sigma) rms.push_back(number(v));
  j["receiver_residual_rms_sigma"] = rms;
  json rs = json::array();
  for (const RunStats& r : runs) {
    json e;
    e["recording"] = r.name;
    e["release_time_s"] = number(r.release_time_s);
    e["release_time_sigma_s"] = number(r.release_time_sigma_s);
    json v = json::array();
    for (double x : r.residual_rms_sigma) v.push_back(number(x));
    e["residual_rms_sigma"] = v;
    e["points"] = r.points;
    e["outliers"] = r.outliers;
    rs.push_back(e);
  }
  j["runs"] = rs;
  json pr = json::array();
  for (const AntennaPrecision& p : precision)
    pr.push_back({{"antenna", p.name}, {"along_sight_sigma_m", number(p.along_sight_m)},
                  {"across_sigma_m", {number(p.across_min_m), number(p.across_max_m)}}, {"text", p.text}, {"data_text", p.data_text}});
  j["precision"] = pr;
  j["diagnostics"] = diagnostics;
  return j.dump(2);
}

std::string CalibrationResult::report() const {
  std::string s = message + "\n\n";
  const Geometry& g = geometry.geometry;
  s += predicted ? "antenna   position [m]                             1-sigma [mm]\n"
                 : "antenna   calibrated position [m]            moved from nominal [mm]     1-sigma [mm]\n";
  for (std::size_t a = 0; a <= g.rx.size(); ++a) {
    const Vec3 p = a == 0 ? g.tx : g.rx[a - 1];
    const Vec3 d = 1e3 * (p - (a == 0 ? nominal.tx : nominal.rx[a - 1]));
    const Vec3 sg = a == 0 ? geometry.tx_sigma_m : geometry.rx_sigma_m[a - 1];
    s += fmt::format("{:<8}  ({:9.5f}, {:9.5f}, {:9.5f})  {}({}, {}, {})\n", a == 0 ? "tx" : fmt::format("rx[{}]", a - 1),
                     p.x(), p.y(), p.z(), predicted ? "" : fmt::format("({:+7.2f}, {:+7.2f}, {:+7.2f})  ", d.x(), d.y(), d.z()),
                     mm(sg.x()), mm(sg.y()), mm(sg.z()));
  }
  s += "\nwhat the data determine:\n";
  for (const AntennaPrecision& p : precision) {
    s += "  " + p.text + "\n";
    if (p.data_text != p.text) s += "    from the runs alone: " + p.data_text.substr(p.name.size() + 2) + "\n";
  }
  s += fmt::format("  rank {} of {} unknowns\n", rank, parameters);
  for (const std::string& u : undetermined) s += "  not determined: " + u + "\n";
  if (!poorly_determined.empty())
    s += fmt::format("  poorly determined: {} direction(s) of the antennas known worse than {}:\n",
                     poorly_determined.size(), mm(poorly_determined_m));
  for (const std::string& p : poorly_determined) s += "    " + p + "\n";
  if (!geometry.receivers.empty()) {
    s += "\nreceiver  gain                 skew [deg]\n";
    for (std::size_t k = 0; k < geometry.receivers.size(); ++k) {
      const CalibratedReceiver& r = geometry.receivers[k];
      s += fmt::format("rx[{}]     {:.5f} +- {:.2g}    {:+.4f} +- {:.2g}\n", k, r.gain, r.gain_sigma,
                       r.skew_rad * 180 / M_PI, r.skew_sigma_rad * 180 / M_PI);
    }
  }
  if (!predicted && !runs.empty()) {
    s += "\nrun                                      release (stage: clock offset) [s]         residual RMS per receiver [noise sigmas]   outliers\n";
    for (const RunStats& r : runs) {
      std::string rms;
      for (double v : r.residual_rms_sigma) rms += fmt::format(" {:.3f}", v);
      s += fmt::format("{:<40} {:.6f} +- {:.1g}  {:<40} {}/{}\n", r.name, r.release_time_s, r.release_time_sigma_s, rms,
                       r.outliers, r.points * g.rx.size());
    }
  }
  for (const std::string& d : diagnostics) s += "note: " + d + "\n";
  return s;
}

void write_residuals_csv(const std::string& path, const CalibrationResult& r, bool overwrite) {
  AtomicFile file(path, overwrite);
  {
    std::ofstream out(file.temp_path());
    out << "run,recording,receiver,t_s,r_i,r_q\n";
    for (std::size_t j = 0; j < r.residuals.size(); ++j)
      for (std::size_t k = 0; k < r.residuals[j].size(); ++k)
        for (const auto& e : r.residuals[j][k])
          out << fmt::format("{},\"{}\",{},{:.7f},{:.5g},{:.5g}\n", j + 1, r.runs[j].name, k, e[0], e[1], e[2]);
    if (!out.flush()) throw DataError(path, "cannot write");
  }
  file.commit();
}

double worst_drop_path_error_m(const Geometry& g, const Geometry& truth) {
  double worst = 0;
  for (double x = -0.05; x <= 0.051; x += 0.025)
    for (double y = -0.05; y <= 0.051; y += 0.025)
      for (double z = 0.0; z <= 0.21; z += 0.025)
        for (std::size_t k = 0; k < truth.rx.size(); ++k) {
          const Vec3 p(x, y, z), p0(x, y, 0.205);
          auto change = [&](const Geometry& G) {
            return (p - G.tx).norm() + (p - G.rx[k]).norm() - (p0 - G.tx).norm() - (p0 - G.rx[k]).norm();
          };
          worst = std::max(worst, std::abs(change(g) - change(truth)));
        }
  return worst;
}

}  // namespace radar::calib
