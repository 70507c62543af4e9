// Calibration measured (`radar bench`): a simulated rig's set calibrated at several fit sizes,
// the time it takes, what it gets right, and a sixth drop reprocessed with it.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "bench/calibration.h"
#include "bench/ladder.h"
#include "calibration/calibrate.h"
#include "libradar/process/pipeline.h"
#include "libradar/sim/simulator.h"

namespace radar {
using namespace calib;
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

struct Reprocessed {
  double speed_error_mps, z_rmse_m;
};

Reprocessed reprocess(const std::string& path, const CalibratedGeometry* cal, const Truth& truth) {
  ProcessOptions po = ProcessOptions::preset(ProcessOptions::Mode::Accurate);
  po.num_threads = 1;
  if (cal) {
    po.geometry = cal->geometry;
    po.receiver_constants = cal->receiver_constants();
  }
  const ProcessResult r = process_recording(path, po);
  return {std::abs(r.impact.speed_mps - truth.impact_speed_mps), height_rmse_m(r.trajectory, truth)};
}

}  // namespace

std::string calibration_bench_markdown(const std::string& rig_scene, bool quick, const std::string& dir) {
  const SimOptions rig = load_sim_scene(rig_scene);
  const std::vector<Vec3> points = {Vec3(-0.05, -0.04, 0.205), Vec3(0.05, -0.03, 0.185), Vec3(0.04, 0.05, 0.225),
                                    Vec3(-0.04, 0.05, 0.195), Vec3(0.0, 0.0, 0.215), Vec3(0.02, -0.02, 0.2)};
  std::vector<std::string> files;
  for (std::size_t j = 0; j < points.size(); ++j) {
    SimOptions o = rig;
    o.scene.initial_position_m = points[j];
    o.seed = 20261200 + j;
    files.push_back((std::filesystem::path(dir) / fmt::format("cal{}.h5", j + 1)).string());
    simulate_to_file(o, files.back(), Provenance::current("radar bench"), true);
  }
  const Truth six = RecordingReader(files.back()).read_truth();
  const Reprocessed nominal = reprocess(files.back(), nullptr, six);
  std::string md = fmt::format(
      "## Calibration\n\nFive drops of `{}` (release points over +-5 cm, files whose nominal geometry is off by up to "
      "2 cm), calibrated with `radar calibrate`; a sixth drop reprocessed (`--mode accurate`) with the result. The "
      "nominal geometry gives that drop's impact speed to {:.2g} m/s and its height to {:.3g} mm RMS. \"Path error\": "
      "the worst error of a drop's path change anywhere in the field (+-5 cm, 0.2 m of fall), nominal {:.0f} um.\n\n"
      "| points per run | prior | load (5 files) [s] | fit [s] | reduced chi-square | worst antenna sigma [mm] | path "
      "error [um] | impact error [m/s] | height RMSE [um] |\n|---|---|---|---|---|---|---|---|---|\n",
      std::filesystem::path(rig_scene).filename().string(), nominal.speed_error_mps, 1e3 * nominal.z_rmse_m,
      1e6 * worst_drop_path_error_m(rig.nominal_geometry.value_or(rig.geometry), rig.geometry));
  const std::vector<std::size_t> sizes = quick ? std::vector<std::size_t>{300, 1500} : std::vector<std::size_t>{300, 1500, 5000};
  for (double prior : {0.01, 0.0})
    for (std::size_t n : sizes) {
      if (prior == 0 && n != 1500) continue;
      CalibrationOptions opt;
      opt.max_points_per_run = n;
      opt.prior_sigma_m = prior;
      auto t = std::chrono::steady_clock::now();
      std::vector<CalibrationRun> runs;
      for (std::size_t j = 0; j + 1 < files.size(); ++j) runs.push_back(load_run(files[j], opt));
      const double load_s = seconds_since(t);
      t = std::chrono::steady_clock::now();
      const CalibrationResult r = calibrate(runs, opt);
      const double fit_s = seconds_since(t);
      double worst = 0;
      for (const auto& p : r.precision) worst = std::max({worst, p.along_sight_m, p.across_max_m});
      const Reprocessed c = reprocess(files.back(), &r.geometry, six);
      md += fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.3f} | {:.2g} | {:.1f} | {:.2g} | {:.1f} |\n", n,
                        prior > 0 ? fmt::format("{:g} m", prior) : "none", load_s, fit_s, r.reduced_chi2, 1e3 * worst,
                        1e6 * worst_drop_path_error_m(r.geometry.geometry, rig.geometry), c.speed_error_mps,
                        1e6 * c.z_rmse_m);
    }
  for (const auto& f : files) std::filesystem::remove(f);
  return md;
}

}  // namespace radar
