#include "bench/ladder.h"

#include <fmt/format.h>

#include <Eigen/Dense>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "libradar/base/errors.h"
#include "libradar/recording/recording.h"

namespace radar {

SimOptions nominal_scene() {
  SimOptions o;
  o.duration_s = 0.4;
  o.release_time_s = 0.04;
  o.snr_db = 33;
  o.gamma_kg_per_m = 0.006;
  o.kappa_n_per_m = 3.0;
  o.truth_decimation = 5;
  o.geometry.tx = Vec3(1.4, 0.0, 0.9);
  o.geometry.rx = {Vec3(1.35, 0.25, 1.05), Vec3(1.45, -0.25, 0.95), Vec3(1.40, 0.05, 0.65)};
  o.scene.projectile_radius_m = 0.005;
  o.scene.bed_radius_m = 0.15;
  o.scene.bed_depth_m = 0.23;
  o.scene.initial_position_m = Vec3(0, 0, 0.205);
  o.receivers = {{1.10, 5.0, 0.20, -0.10, 0.3}, {0.85, -8.0, -0.30, 0.35, 1.2}, {1.20, 10.0, 0.10, 0.25, -2.0}};
  return o;
}

namespace {

BenchScene make(const std::string& name, const std::string& what, const std::function<void(SimOptions&)>& edit) {
  BenchScene s{name, what, nominal_scene()};
  edit(s.sim);
  const double fall = std::sqrt(2 * (s.sim.scene.initial_position_m.z() - s.sim.scene.contact_z_m()) / 9.81);
  s.sim.duration_s = s.sim.release_time_s + fall + 0.12;  // the penetration and some rest
  return s;
}

void height(SimOptions& o, double h) { o.scene.initial_position_m.z() = o.scene.contact_z_m() + h; }

// Per-sample path error of a full-rate, unsmoothed result against the truth, and the bound
// lambda / (2 pi sqrt(2 SNR(t))) with the amplitude following 1 / (r_tx r_rx) as simulated.
void per_sample_paths(const ProcessResult& r, const Truth& truth, const SimOptions& sim, double& rmse, double& bound) {
  const std::size_t R = r.num_receivers;
  const double lambda = wavelength_m(sim.carrier_frequency_hz, sim.scene);
  const Vec3 p0 = sim.scene.initial_position_m, tx = sim.geometry.tx;
  double e2 = 0, b2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < truth.time_s.size(); ++i) {
    const double t = truth.time_s[i];
    if (t < truth.release_time_s || (truth.stop_time_s >= 0 && t > truth.stop_time_s)) continue;
    const std::size_t j = std::size_t(std::lround(t * r.sample_rate_hz));
    if (j >= r.trajectory.size()) break;
    const Vec3& p = truth.position_m[i];
    for (std::size_t k = 0; k < R; ++k) {
      const Vec3& rx = sim.geometry.rx[k];
      const double fade = ((p - tx).norm() * (p - rx).norm()) / ((p0 - tx).norm() * (p0 - rx).norm());
      const double snr = std::pow(10.0, truth.snr_db[k] / 10);
      b2 += std::pow(lambda / (2 * M_PI) * fade, 2) / (2 * snr);
      e2 += std::pow(r.trajectory.path_m[j * R + k] - truth.path_m[i * R + k], 2);
      ++n;
    }
  }
  rmse = n ? std::sqrt(e2 / n) : 0;
  bound = n ? std::sqrt(b2 / n) : 0;
}

}  // namespace

std::vector<BenchScene> bench_scenes(bool quick) {
  std::vector<BenchScene> s = {
      make("nominal", "0.2 m drop, 3 receivers, 33 dB, arcs of 2-5 turns", [](SimOptions&) {}),
      make("snr10", "the nominal drop at 10 dB", [](SimOptions& o) { o.snr_db = 10; }),
      make("short-arc", "release at the surface into a stiff bed: arcs of 0.1-0.3 turns",
           [](SimOptions& o) { height(o, 0.0), o.kappa_n_per_m = 20; }),
      make("4rx", "the nominal drop seen by a fourth receiver below the others", [](SimOptions& o) {
        o.geometry.rx.push_back(Vec3(1.5, 0.1, 0.35));
        o.receivers.push_back({0.95, 3.0, -0.15, 0.05, 0.7});
      })};
  if (quick) return s;
  for (double snr : {0.0, 20.0, 60.0})
    s.push_back(make(fmt::format("snr{:.0f}", snr), fmt::format("the nominal drop at {:.0f} dB", snr),
                     [snr](SimOptions& o) { o.snr_db = snr; }));
  for (double h : {0.05, 0.3})
    s.push_back(make(fmt::format("h{:.0f}cm", 100 * h), fmt::format("a {:.2f} m drop", h),
                     [h](SimOptions& o) { height(o, h); }));
  s.push_back(make("drift-y", "the nominal drop drifting at 20 mm/s along y, across the line of sight",
                   [](SimOptions& o) { o.lateral_velocity_mps = Vec3(0, 0.02, 0); }));
  s.push_back(make("clustered", "all antennas within 6 cm of each other: lateral poorly determined", [](SimOptions& o) {
    o.geometry.rx = {Vec3(1.4, 0.05, 0.93), Vec3(1.42, -0.04, 0.88), Vec3(1.38, 0.0, 0.95)};
  }));
  s.push_back(make("coplanar", "antennas nearly in one plane with the target (low elevation)", [](SimOptions& o) {
    o.geometry.tx = Vec3(1.4, 0.0, 0.25);
    o.geometry.rx = {Vec3(1.35, 0.3, 0.26), Vec3(1.45, -0.3, 0.24), Vec3(1.3, 0.1, 0.27)};
  }));
  return s;
}

std::vector<BenchRung> bench_rungs() {
  std::vector<BenchRung> r;
  auto add = [&](const std::string& name, const std::string& when, const std::function<void(BenchRung&)>& edit) {
    BenchRung b{name, when, ProcessOptions::preset(ProcessOptions::Mode::Fast)};
    edit(b);
    r.push_back(b);
  };
  add("fast", "default: receivers' own geometric IQ fits on 500 points, z-only solve judged by its residuals",
      [](BenchRung&) {});
  add("iq-direct", "reference only: Halir-Flusser direct ellipse fit, no LM (biased on short and drifting arcs)",
      [](BenchRung& b) { b.opt.iq.geometric = false, b.opt.iq.algebraic = AlgebraicFit::Direct; });
  add("iq-taubin", "several turns and speed first: Taubin's bias-corrected algebraic fit, no LM",
      [](BenchRung& b) { b.opt.iq.geometric = false, b.opt.iq.algebraic = AlgebraicFit::Taubin; });
  add("iq-hyper", "as iq-taubin, hyper-renormalisation (also the LM's start in every other rung)",
      [](BenchRung& b) { b.opt.iq.geometric = false; });
  add("circle", "calibrated receivers (gain, skew known): a 3-parameter circle fit, good on short arcs",
      [](BenchRung& b) { b.known_constants = true; });
  add("accurate", "short arcs or best accuracy: joint IQ fit of all receivers, Ceres-polished solve",
      [](BenchRung& b) { b.opt = ProcessOptions::preset(ProcessOptions::Mode::Accurate); });
  add("batch", "best trajectory and impact: joint IQ fit, then one Ceres fit of rest, free fall and penetration",
      [](BenchRung& b) { b.opt = ProcessOptions::preset(ProcessOptions::Mode::Batch); });
  add("rts", "the middle rung: every sample located unsmoothed, then a white-jerk Kalman filter and RTS pass",
      [](BenchRung& b) { b.opt.rts = true; });
  add("free-3d", "motion not known to be vertical: x, y, z per sample (GDOP applies)",
      [](BenchRung& b) { b.opt.motion_model = ProcessOptions::Motion::Free; });
  add("planar", "a drop that drifts in a known vertical plane (here x = 0): its offset and z per sample",
      [](BenchRung& b) {
        b.opt.motion_model = ProcessOptions::Motion::Planar;
        b.opt.plane_azimuth_deg = 90;
      });
  add("drift", "a drop that drifts at a constant velocity: the vertical model with the drift estimated",
      [](BenchRung& b) { b.opt.lateral_drift = ProcessOptions::Declared::Yes; });
  add("closed-form", "the cheapest locate: each sample in closed form, no iteration (in air: it ignores the bed)",
      [](BenchRung& b) { b.opt.locate.mode = LocateOptions::Mode::ClosedForm; });
  add("atan2", "phase by the polynomial arctangent of every sample (the accurate modes'; fast uses increments)",
      [](BenchRung& b) { b.opt.phase.method = PhaseOptions::Method::Atan2; });
  add("iq-lowpass", "FFT low-pass and 20x decimation of the I/Q before unwrapping: bandwidth traded for SNR",
      [](BenchRung& b) { b.opt.iq_decimation = 20; });
  add("doppler", "low SNR (0-10 dB) where unwrapping slips: 0.5 ms blocks for the fits, Doppler-aided unwrapping, "
      "batch solve", [](BenchRung& b) {
        b.opt = ProcessOptions::preset(ProcessOptions::Mode::Batch);
        b.opt.doppler = true;
        b.opt.block_s = 5e-4;
      });
  add("free-g", "checking the free fall itself: g fitted with the impact (4x the speed sigma)",
      [](BenchRung& b) { b.opt.impact.gravity = ImpactFitOptions::Gravity::Free; });
  add("per-sample", "every sample, no smoothing: the per-sample path error against its bound", [](BenchRung& b) {
    b.per_sample = true;
    b.opt.smoothing.window_s = 0;
    b.opt.output_decimation = 1;
  });
  return r;
}

BenchRow bench_run(const BenchScene& scene, const BenchRung& rung, const std::vector<std::uint64_t>& seeds,
                   const std::string& dir) {
  BenchRow row;
  row.scene = scene.name, row.rung = rung.name;
  double sv2 = 0, sr2 = 0, sz2 = 0, sp2 = 0, sb2 = 0, seconds = 0, streaming = 0, recorded = 0;
  for (std::uint64_t seed : seeds) {
    ++row.runs;
    SimOptions sim = scene.sim;
    sim.seed = seed;
    const std::string file = (std::filesystem::path(dir) / fmt::format("{}-{}.h5", scene.name, seed)).string();
    if (!std::filesystem::exists(file)) simulate_to_file(sim, file, Provenance::current("radar bench"), true);
    const Truth truth = RecordingReader(file).read_truth();
    ProcessOptions opt = rung.opt;
    opt.num_threads = 1;  // the table's throughput is one thread's; all cores are measured apart
    if (rung.known_constants)
      for (std::size_t k = 0; k < truth.gain.size(); ++k)
        opt.receiver_constants.push_back(ReceiverConstants{truth.gain[k], truth.skew_rad[k]});
    ProcessResult r;
    reset_peak_memory();
    const auto t0 = std::chrono::steady_clock::now();
    try {
      r = process_recording(file, opt);
    } catch (const ProcessingError& e) {
      if (!row.failed++) row.failure = e.what();
      continue;
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    recorded += sim.duration_s;
    for (const auto& [stage, sec] : r.stage_seconds)
      if (stage == "phase and smoothing" || stage == "locate") streaming += sec;
    row.peak_mb = std::max(row.peak_mb, peak_memory_mb());
    const double dv = r.impact.speed_mps - truth.impact_speed_mps;
    sv2 += dv * dv;
    if (truth.impact_speed_mps > 0.1) sr2 += std::pow(dv / truth.impact_speed_mps, 2);
    row.speed_sigma_mps += r.impact.speed_sigma_mps;
    row.speed_bound_mps += r.crb_speed_sigma_mps;
    row.z_bound_m += r.crb_z_sigma_m;
    sz2 += std::pow(height_rmse_m(r.trajectory, truth), 2);
    double turns = 1e9;
    for (const auto& c : r.iq) turns = std::min(turns, c.arc_turns);
    row.arc_turns_min += turns;
    if (rung.per_sample) {
      double e, b;
      per_sample_paths(r, truth, sim, e, b);
      sp2 += e * e, sb2 += b * b;
    }
  }
  const double ok = double(row.runs - row.failed);
  if (ok > 0) {
    row.speed_error_rms_mps = std::sqrt(sv2 / ok);
    row.speed_error_rel = std::sqrt(sr2 / ok);
    row.speed_sigma_mps /= ok, row.speed_bound_mps /= ok, row.z_bound_m /= ok, row.arc_turns_min /= ok;
    row.z_rmse_m = std::sqrt(sz2 / ok);
    row.path_rmse_m = std::sqrt(sp2 / ok), row.path_bound_m = std::sqrt(sb2 / ok);
    row.realtime = recorded / seconds;
    row.stream_realtime = streaming > 0 ? recorded / streaming : 0;
  }
  return row;
}

namespace {
std::string num(double v, const char* f = "{:.3g}") { return v >= 0 ? fmt::format(fmt::runtime(f), v) : "—"; }
}  // namespace

std::string bench_markdown(const std::vector<BenchRow>& rows, const std::string& machine) {
  std::ostringstream md;
  md << "Machine: " << machine << "\n\n"
     << "| scene | rung | runs (failed) | arc turns | speed error [mm/s] | rel. | sigma [mm/s] | bound [mm/s] | "
        "eff. | z RMSE [µm] | z bound [µm] | eff. | path eff. | × real time | pass 2 × real time | peak MB |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    if (r.failed == r.runs) {
      md << fmt::format("| {} | {} | {} ({}) | | {} ||||||||||||\n", r.scene, r.rung, r.runs, r.failed,
                        r.failure.substr(r.failure.find(": ") + 2, 90));
      continue;
    }
    md << fmt::format("| {} | {} | {} ({}) | {:.2f} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1f} | {:.0f} | {:.0f} |\n",
                      r.scene, r.rung, r.runs, r.failed, r.arc_turns_min, num(1e3 * r.speed_error_rms_mps),
                      r.speed_error_rel > 0 ? fmt::format("{:.3f} %", 100 * r.speed_error_rel) : "—",
                      num(1e3 * r.speed_sigma_mps), num(1e3 * r.speed_bound_mps),
                      r.speed_error_rms_mps > 0 ? num(r.speed_efficiency(), "{:.2f}") : "—",
                      num(1e6 * r.z_rmse_m), num(1e6 * r.z_bound_m), num(r.z_efficiency(), "{:.2f}"),
                      r.path_rmse_m > 0 ? num(r.path_efficiency(), "{:.2f}") : "—", r.realtime, r.stream_realtime,
                      r.peak_mb);
  }
  return md.str();
}

std::string bench_csv(const std::vector<BenchRow>& rows) {
  std::ostringstream c;
  c << "scene,rung,runs,failed,arc_turns_min,speed_error_rms_mps,speed_error_rel,speed_sigma_mps,speed_bound_mps,"
       "speed_efficiency,z_rmse_m,z_bound_m,z_efficiency,path_rmse_m,path_bound_m,path_efficiency,realtime,peak_mb,"
       "stream_realtime\n";
  for (const auto& r : rows)
    c << fmt::format("{},{},{},{},{:.4g},{:.6g},{:.6g},{:.6g},{:.6g},{:.4g},{:.6g},{:.6g},{:.4g},{:.6g},{:.6g},{:.4g},"
                     "{:.4g},{:.4g},{:.4g}\n",
                     r.scene, r.rung, r.runs, r.failed, r.arc_turns_min, r.speed_error_rms_mps, r.speed_error_rel,
                     r.speed_sigma_mps, r.speed_bound_mps, r.speed_efficiency(), r.z_rmse_m, r.z_bound_m,
                     r.z_efficiency(), r.path_rmse_m, r.path_bound_m, r.path_efficiency(), r.realtime, r.peak_mb,
                     r.stream_realtime);
  return c.str();
}

// The batch rung's wall time against the recording's length, one drop in each, best of three
// on one thread: wall = per drop + T / rate, fitted over the lengths. The per-drop part (the
// IQ and joint fits, the slip check with 4 or more receivers, the trajectory solve) is what a
// motion-triggered recorder's short files pay; the rate is what rest and longer files cost.
std::string batch_by_length_markdown(const std::vector<BenchScene>& scenes, const BenchRung& batch,
                                     const std::vector<double>& lengths_s, const std::string& dir) {
  std::string md = fmt::format("The `{}` rung against the recording's length (one drop each, one thread, best of three; "
                               "per drop and rate fitted as wall = per drop + length / rate):\n\n| scene | receivers |",
                               batch.name);
  for (double T : lengths_s) md += fmt::format(" {:g} s: × real time |", T);
  md += " per drop [ms] | rate [× real time] |\n|---|---|";
  for (std::size_t i = 0; i < lengths_s.size() + 2; ++i) md += "---|";
  md += "\n";
  ProcessOptions opt = batch.opt;
  opt.num_threads = 1;
  const std::string file = (std::filesystem::path(dir) / "by-length.h5").string();
  for (const auto& scene : scenes) {
    md += fmt::format("| {} | {} |", scene.name, scene.sim.geometry.rx.size());
    Eigen::MatrixXd A(lengths_s.size(), 2);
    Eigen::VectorXd wall(lengths_s.size());
    for (std::size_t i = 0; i < lengths_s.size(); ++i) {
      SimOptions sim = scene.sim;
      sim.duration_s = lengths_s[i];
      simulate_to_file(sim, file, Provenance::current("radar bench"), true);
      double best = 1e300;
      for (int run = 0; run < 3; ++run) {
        const auto t0 = std::chrono::steady_clock::now();
        process_recording(file, opt);
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      A.row(Eigen::Index(i)) << 1.0, lengths_s[i];
      wall[Eigen::Index(i)] = best;
      md += fmt::format(" {:.1f} |", lengths_s[i] / best);
    }
    const Eigen::Vector2d fit = A.colPivHouseholderQr().solve(wall);
    md += fmt::format(" {:.0f} | {:.0f} |\n", 1e3 * fit[0], 1 / fit[1]);
  }
  return md;
}

}  // namespace radar
