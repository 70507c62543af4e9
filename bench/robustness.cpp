#include "bench/robustness.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <vector>

#include "bench/ladder.h"
#include "libradar/base/errors.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/score.h"
#include "libradar/sim/simulator.h"

namespace radar {
namespace {

struct Effect {
  std::string name, unit;
  std::vector<double> strengths;
  std::function<void(SimOptions&, double)> apply;
};

std::vector<ReceiverBench>& own(SimOptions& o) {
  o.bench.receivers.resize(o.geometry.rx.size());
  return o.bench.receivers;
}

std::vector<Effect> effects() {
  return {
      {"DC drift (linear, alternating sign)", "x amplitude over the run", {0.05, 0.1, 0.2},
       [](SimOptions& o, double f) {
         auto& r = own(o);
         for (std::size_t k = 0; k < r.size(); ++k) r[k].dc_drift_i = {k % 2 ? f : -f}, r[k].dc_drift_q = {0.5 * f, -0.5 * f};
       }},
      {"DC random walk", "x amplitude / sqrt(s)", {0.05, 0.1, 0.2},
       [](SimOptions& o, double f) {
         for (auto& r : own(o)) r.dc_walk_per_sqrt_s = f;
       }},
      {"wall echo 0.3 m behind the bed", "reflection", {0.02, 0.05, 0.1},
       [](SimOptions& o, double f) { o.bench.echo_planes = {EchoPlane{Vec3(-0.3, 0, 0), Vec3::UnitX(), f, M_PI}}; }},
      {"static clutter", "x amplitude", {0.1, 0.3, 1.0},
       [](SimOptions& o, double f) {
         auto& r = own(o);
         for (std::size_t k = 0; k < r.size(); ++k) r[k].clutter = f, r[k].clutter_phase_rad = double(k);
       }},
      {"low SNR", "dB", {20, 15, 10}, [](SimOptions& o, double f) { o.snr_db = f; }},
      {"antenna beams aimed 0.1 m above the bed", "half-power beamwidth [deg]", {90, 50, 30},
       [](SimOptions& o, double f) {
         o.bench.beamwidth_deg = f;
         o.bench.aim_m = Vec3(0, 0, 0.1);
       }},
      {"carrier drift", "ppm/s", {1, 10, 100}, [](SimOptions& o, double f) { o.bench.carrier_drift_ppm_per_s = f; }},
      {"multiplexed ADC", "channel interval [us]", {0.1, 0.3, 0.8},
       [](SimOptions& o, double f) { o.bench.adc_channel_interval_s = f * 1e-6; }},
      {"crosstalk between neighbours", "fraction", {0.01, 0.03, 0.1},
       [](SimOptions& o, double f) {
         o.bench.crosstalk = f;
         o.bench.crosstalk_phase_rad = 0.5;
       }},
  };
}

struct Rung {
  std::string name;
  ProcessOptions opt;
};

// Every diagnosis, each cut short: the table's column shows what the run said, in order.
std::string diagnoses(const std::vector<std::string>& diagnostics) {
  if (diagnostics.empty()) return "none";
  std::string out;
  for (std::string d : diagnostics) {
    for (char& c : d)
      if (c == '|' || c == '\n') c = ' ';
    out += (out.empty() ? "" : "; ") + (d.size() > 70 ? d.substr(0, 67) + "..." : d);
  }
  return out;
}

std::string row(const Effect& e, double strength, const Rung& rung, std::uint64_t seed, const std::string& dir) {
  SimOptions sim = nominal_scene();
  sim.duration_s = 0.45;  // 0.13 s of rest after the detected stop: what measures a carrier drift
  sim.seed = seed;
  e.apply(sim, strength);
  const std::string file = (std::filesystem::path(dir) / fmt::format("robustness-{}.h5", seed)).string();
  simulate_to_file(sim, file, Provenance::current("radar bench"), true);
  const Truth truth = RecordingReader(file).read_truth();
  ProcessOptions opt = rung.opt;
  opt.num_threads = 1;
  std::string out;
  try {
    const ProcessResult r = process_recording(file, opt);
    const double dv = r.impact.speed_mps - truth.impact_speed_mps;
    out = fmt::format("| {} | {:g} | {} | {} | {:.3f} | {:.1f} | {:.3f} | {} | {} |\n", e.name, strength, rung.name, seed,
                      100 * dv / truth.impact_speed_mps, r.impact.speed_sigma_mps > 0 ? dv / r.impact.speed_sigma_mps : 0.0,
                      1e3 * height_rmse_m(r.trajectory, truth), r.motion_model, diagnoses(r.diagnostics));
  } catch (const std::runtime_error& err) {
    out = fmt::format("| {} | {:g} | {} | {} | — | — | — | refused | {} |\n", e.name, strength, rung.name, seed,
                      diagnoses({err.what()}));
  }
  std::filesystem::remove(file);
  return out;
}

}  // namespace

std::string robustness_markdown(bool quick, const std::string& work_dir) {
  std::vector<Rung> rungs = {{"fast", ProcessOptions::preset(ProcessOptions::Mode::Fast)}};
  if (!quick) rungs.push_back({"accurate", ProcessOptions::preset(ProcessOptions::Mode::Accurate)});
  const std::vector<std::uint64_t> seeds = quick ? std::vector<std::uint64_t>{1} : std::vector<std::uint64_t>{1, 2};
  std::string md =
      "## Robustness: the bench's effects\n\n"
      "The bundled rig and 0.2 m drop (0.45 s) with one effect of a real bench at three strengths (docs/scene.md, "
      "`bench`). Speed error and pull (error / reported sigma) of the impact speed, height RMSE over the motion, the "
      "model chosen and what the run said (each diagnosis cut short). |pull| > 3 with no diagnosis is a confident wrong number.\n\n"
      "| effect | strength | rung | seed | speed error [%] | pull | height RMSE [mm] | model | diagnosis |\n"
      "|---|---|---|---|---|---|---|---|---|\n";
  for (const Effect& e : effects()) {
    md += fmt::format("| *{}* | *{}* | | | | | | | |\n", e.name, e.unit);
    for (double s : e.strengths)
      for (const Rung& r : rungs)
        for (std::uint64_t seed : seeds) md += row(e, s, r, seed, work_dir);
  }
  return md;
}

}  // namespace radar
