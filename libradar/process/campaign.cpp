#include "libradar/process/campaign.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <fstream>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/files/drag_io.h"
#include "libradar/files/result_file.h"
#include "libradar/files/scene_json.h"
#include "libradar/files/trajectory_csv.h"
#include "libradar/fit/power_law.h"
#include "libradar/recording/recording.h"

namespace radar {
namespace {

namespace fs = std::filesystem;

std::string in_dir(const std::string& dir, const std::string& input, const std::string& suffix) {
  return (fs::path(dir) / (fs::path(input).stem().string() + suffix)).string();
}

std::string file_name(const std::string& path) { return fs::path(path).filename().string(); }

}  // namespace

void write_drag_model_csv(const std::string& path, const DragFitResult& f) {
  AtomicFile file(path, true);
  {
    std::ofstream out(file.temp_path());
    out << "t_s,z_m,v_mps,z_model_m,v_model_mps\n";
    for (std::size_t i = 0; i < f.time_s.size(); ++i) {
      // The data's speed by central differences, for the v(t) figure beside the model's.
      const std::size_t a = i ? i - 1 : i, b = i + 1 < f.time_s.size() ? i + 1 : i;
      const double v = b > a ? (f.depth_m[b] - f.depth_m[a]) / (f.time_s[b] - f.time_s[a]) : 0.0;
      out << fmt::format("{:.7f},{:.9g},{:.6g},{:.9g},{:.6g}\n", f.time_s[i] - f.impact_time_s, f.depth_m[i], v, f.model_depth_m[i],
                         f.model_speed_mps[i]);
    }
    if (!out.flush()) throw DataError(path, "cannot write");
  }
  file.commit();
}

namespace {

void fill(CampaignRow& row, const DragFitResult& f, double h_m) {
  row.h_m = h_m;
  row.impact_speed_mps = f.impact_speed_mps, row.impact_speed_sigma_mps = f.impact_speed_sigma_mps;
  row.z_max_m = f.z_max_m, row.z_max_sigma_m = f.z_max_sigma_m;
  row.H_m = h_m + f.z_max_m;
  row.gamma_kg_per_m = f.gamma_kg_per_m, row.gamma_sigma = f.gamma_sigma;
  row.kappa_n_per_m = f.kappa_n_per_m, row.kappa_sigma = f.kappa_sigma;
}

// "2 radar, 1 dem": how many of each source, in a fixed order ("no runs" for none).
std::string counted(const std::vector<std::string>& sources) {
  std::vector<std::string> parts;
  for (const char* kind : {"radar", "dem", "csv"})
    if (const auto n = std::count(sources.begin(), sources.end(), kind)) parts.push_back(fmt::format("{} {}", n, kind));
  return parts.empty() ? "no runs" : fmt::format("{}", fmt::join(parts, ", "));
}

}  // namespace

CampaignRow campaign_run(const std::string& recording, const std::string& out_dir, const CampaignRunOptions& opt) {
  CampaignRow row;
  row.run = recording;
  const std::string result = in_dir(out_dir, recording, "-result.h5");
  const std::string model = in_dir(out_dir, recording, "-model.csv");
  try {
    const Scene scene = RecordingReader(recording).info().scene;
    DragFitResult fit;
    if (!opt.redo && fs::exists(result) && has_drag_group(result)) {
      fit = read_drag_group(result);
      row.reused = true;
    } else {
      const ProcessResult pr = process_recording(recording, opt.process);
      write_result(result, pr, Provenance::current("radar analyze campaign", opt.process.to_json()), recording, true);
      fit = fit_drag(penetration_from_result(result, recording), opt.drag);
      write_drag_group(result, fit, "{}", true);
    }
    fill(row, fit, std::max(0.0, scene.initial_position_m.z() - scene.contact_z_m()));
    write_drag_model_csv(model, fit);
    row.trajectory_csv = file_name(model);
  } catch (const std::exception& e) {
    row.status = std::string("failed: ") + e.what();
  }
  return row;
}

CampaignRow campaign_row(const PenetrationData& d, const std::string& source, const std::string& out_dir,
                         const DragFitOptions& opt, DragFitResult* fit_out) {
  CampaignRow row;
  row.run = d.source;
  row.source = source;
  const std::string model = in_dir(out_dir, d.source, "-model.csv");
  try {
    const DragFitResult fit = fit_drag(d, opt);
    // The height the impact speed implies: the trajectory need not hold the release.
    fill(row, fit, fit.impact_speed_mps * fit.impact_speed_mps / (2 * d.gravity_mps2));
    write_drag_model_csv(model, fit);
    row.trajectory_csv = file_name(model);
    if (fit_out) *fit_out = fit;
  } catch (const std::exception& e) {
    row.status = std::string("failed: ") + e.what();
  }
  return row;
}

CampaignRow campaign_result_run(const std::string& result, const std::string& out_dir, const DragFitOptions& opt,
                                DragFitResult* fit) {
  CampaignRow row;
  row.run = result;
  try {
    row.source = result_source(result);
    // The engine's first contact is exact (found in free flight, docs/dem.md): held, as
    // `analyze drag --fixed-impact` holds it, so that the law does not trade its own misfit
    // for a wrong impact speed (4 % low on the bundled run when refined).
    DragFitOptions o = opt;
    if (row.source == "dem") o.refine_impact = false;
    row = campaign_row(penetration_from_result(result), row.source, out_dir, o, fit);
    if (row.ok() && row.source == "radar") {
      const Scene scene = result_scene(result);
      row.h_m = std::max(0.0, scene.initial_position_m.z() - scene.contact_z_m());
      row.H_m = row.h_m + row.z_max_m;
    }
  } catch (const std::exception& e) {
    row.status = std::string("failed: ") + e.what();
  }
  return row;
}

PenetrationData penetration_from_csv(const IntruderTrajectory& t, const Scene& scene) {
  if (t.contact_index >= t.size())
    throw ProcessingError(t.path + ": the intruder never reaches first contact (depth >= 0): no penetration");
  PenetrationData d;
  d.source = t.path;
  d.time_s = t.time_s;
  d.depth_m = t.depth_m;
  const std::size_t c = t.contact_index;
  d.impact_time_s = t.time_s[c];
  if (!t.speed_down_mps.empty()) {
    d.impact_speed_mps = t.speed_down_mps[c];
  } else {  // the slope of the depth over the millisecond before contact (free fall there)
    std::size_t a = c;
    while (a > 0 && t.time_s[c] - t.time_s[a - 1] <= 1e-3) --a;
    d.impact_speed_mps = a < c ? (t.depth_m[c] - t.depth_m[a]) / (t.time_s[c] - t.time_s[a]) : 0.0;
  }
  d.impact_speed_mps = std::max(0.0, d.impact_speed_mps);
  d.mass_kg = scene.mass_kg();
  d.gravity_mps2 = scene.gravity_mps2;
  d.drag_length_m = scene.drag_length_m;
  return d;
}

PenetrationData penetration_from_csv(const std::string& csv_path, const std::string& scene_json) {
  if (scene_json.empty())
    throw ConfigError(csv_path + ": a trajectory CSV needs --csv-scene SCENE.json (mass, g, lambda, contact height)");
  // A scene file or a lab's set-up: only the scene is needed, the simulation is not read.
  const Scene scene = load_setup(scene_json, SimulationKeys::Ignored).scene;
  TrajectoryCsvOptions to;
  to.contact_z_m = scene.contact_z_m();
  return penetration_from_csv(read_trajectory_csv(csv_path, to), scene);
}

std::string campaign_summary(const std::vector<CampaignRow>& rows) {
  std::vector<double> h, H, zh, zH, szh, szH, v, g, sg, k, sk;
  std::vector<std::string> sources_h, sources;  // of the runs with h > 0, of every ok run
  std::size_t failed = 0;
  for (const CampaignRow& r : rows) {
    if (!r.ok()) {
      ++failed;
      continue;
    }
    // A sigma of 0 (none known) would weigh a point infinitely: 1 % of the value instead.
    const double sz = r.z_max_sigma_m > 0 ? r.z_max_sigma_m : 0.01 * r.z_max_m;
    if (r.h_m > 0) h.push_back(r.h_m), zh.push_back(r.z_max_m), szh.push_back(sz), sources_h.push_back(r.source);
    sources.push_back(r.source);
    H.push_back(r.H_m), zH.push_back(r.z_max_m), szH.push_back(sz);
    v.push_back(r.impact_speed_mps);
    g.push_back(r.gamma_kg_per_m), sg.push_back(r.gamma_sigma > 0 ? r.gamma_sigma : 0.01 * r.gamma_kg_per_m);
    k.push_back(r.kappa_n_per_m), sk.push_back(r.kappa_sigma > 0 ? r.kappa_sigma : 0.01 * r.kappa_n_per_m);
  }
  std::string s = fmt::format("{} run(s), {} ok ({}), {} failed\n", rows.size(), rows.size() - failed, counted(sources),
                              failed);
  // Which runs a law stands on: radar and DEM runs side by side may disagree, and the
  // reader must know whether a law is the radar's, the simulation's or both.
  auto attempt = [&](const std::string& what, const std::vector<std::string>& from, const std::function<std::string()>& f) {
    const std::string head = what + " (" + counted(from) + "): ";
    try {
      s += head + f() + "\n";
    } catch (const std::exception& e) {
      s += head + "not fitted (" + e.what() + ")\n";
    }
  };
  auto power = [&](const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sy) {
    const PowerLawFit f = fit_power_law(x, y, sy);
    std::string t = fmt::format("z_max = {:.4g} x^({:.4f} +- {:.2g}), reduced chi-square {:.3g}", f.A, f.b, f.sigma_b,
                                f.quality.reduced_chi2);
    for (double b0 : {1.0 / 3, 0.5}) {
      const ExponentTest e = test_exponent(x, y, sy, f, b0);
      t += fmt::format("; the {} law: z = {:+.2f} sigma", b0 < 0.4 ? "1/3" : "1/2", e.z_score);
    }
    return t;
  };
  attempt("z_max against h", sources_h, [&] { return power(h, zh, szh); });
  attempt("z_max against H = h + z_max", sources, [&] { return power(H, zH, szH); });
  attempt("gamma against the impact speed", sources, [&] {
    const SaturatingFit f = fit_saturating(v, g, sg);
    return fmt::format("g_inf + (g_0 - g_inf) exp(-v / v_c): g_inf {:.4g} +- {:.2g}, g_0 {:.4g} +- {:.2g} kg/m, v_c {:.3g} "
                       "+- {:.2g} m/s{}",
                       f.g_inf, f.sigma_g_inf, f.g_0, f.sigma_g_0, f.v_c_mps, f.sigma_v_c_mps,
                       f.message.empty() ? "" : " (" + f.message + ")");
  });
  attempt("kappa against the impact speed", sources, [&] {
    const LineFit f = fit_line(v, k, sk);
    return fmt::format("{:.4g} +- {:.2g} N/m + ({:.4g} +- {:.2g}) N s/m^2 v", f.intercept, f.sigma_intercept, f.slope,
                       f.sigma_slope);
  });
  return s;
}

}  // namespace radar
