// A calibration run from a recording (load_run) or from a rig's scene (plan_runs).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "calibration/calibrate.h"
#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"
#include "libradar/process/block_means.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"

namespace radar::calib {

void CalibrationOptions::validate() const {
  require(block_s >= 5e-6 && block_s <= 1e-3, "calibrate.block_s", block_s, "in [5e-6, 1e-3] s");
  require(max_points_per_run >= 100 && max_points_per_run <= 1000000, "calibrate.max_points_per_run",
          double(max_points_per_run), "in [100, 1e6]");
  require(rest_s >= 1e-3 && rest_s <= 1, "calibrate.rest_s", rest_s, "in [0.001, 1] s");
  require(contact_margin_s >= 0 && contact_margin_s <= 0.1, "calibrate.contact_margin_s", contact_margin_s,
          "in [0, 0.1] s");
  require(amplitude_degree >= 0 && amplitude_degree <= 4, "calibrate.amplitude_degree", amplitude_degree, "in [0, 4]");
  require(huber_sigma >= 0 && huber_sigma <= 100, "calibrate.huber_sigma", huber_sigma, "in [0, 100] (0 = none)");
  require(prior_sigma_m >= 0 && prior_sigma_m <= 1, "calibrate.prior_sigma_m", prior_sigma_m, "in [0, 1] m (0 = none)");
  require(rank_tolerance > 0 && rank_tolerance <= 0.01, "calibrate.rank_tolerance", rank_tolerance, "in (0, 0.01]");
  require(poorly_determined_m > 0 && poorly_determined_m <= 1, "calibrate.poorly_determined_m", poorly_determined_m,
          "in (0, 1] m");
  require(max_iterations >= 1 && max_iterations <= 1000, "calibrate.max_iterations", max_iterations, "in [1, 1000]");
  motion.validate();
}

std::string CalibrationOptions::to_json() const {
  return fmt::format(
      "{{\"block_s\": {}, \"max_points_per_run\": {}, \"rest_s\": {}, \"contact_margin_s\": {}, \"amplitude_degree\": {}, "
      "\"huber_sigma\": {}, \"estimate_receivers\": {}, \"prior_sigma_m\": {}, \"rank_tolerance\": {}, "
      "\"poorly_determined_m\": {}, \"max_iterations\": {}}}",
      block_s, max_points_per_run, rest_s, contact_margin_s, amplitude_degree, huber_sigma, estimate_receivers,
      prior_sigma_m, rank_tolerance, poorly_determined_m, max_iterations);
}

namespace {

// The antennas must see the fall from above the bed: legs through the bed are not modelled here.
void check_rig(const std::string& name, const Geometry& g, const Scene& s) {
  g.validate();
  if (g.rx.size() < 2)
    throw ProcessingError(fmt::format("{}: {} receiver(s): calibration needs at least 2", name, g.rx.size()));
  auto below = [&](const Vec3& a) { return a.z() <= s.bed_surface_z_m; };
  if (below(g.tx) || std::any_of(g.rx.begin(), g.rx.end(), below))
    throw ProcessingError(name + ": an antenna at or below the bed surface: its legs would cross the bed, which "
                                 "calibration does not model");
}

double fall_time_s(const std::string& name, const Scene& s, double margin_s) {
  const double h = s.initial_position_m.z() - s.contact_z_m();
  const double t = h > 0 ? std::sqrt(2 * h / s.gravity_mps2) : 0.0;
  if (t <= margin_s + 0.02)
    throw ProcessingError(fmt::format("{}: the release point is {:.1f} mm above contact: too little free fall to "
                                      "calibrate with (at least 20 ms needed)", name, 1e3 * h));
  return t;
}

// Release time from the unwrapped paths of the receivers' own fits with the nominal geometry:
// the detector fires a few milliseconds late; the free fall's onset pins the start better.
double refine_release(const CalibrationRun& run, double t_detect, double fall_s) {
  const std::size_t R = run.num_receivers(), n = run.time_s.size();
  const Vec3& p0 = run.scene.initial_position_m;
  std::vector<double> meas(n * R);
  std::vector<double> rest(R, 0.0);
  std::size_t nrest = 0;
  for (std::size_t k = 0; k < R; ++k) {
    const IqCorrector c(run.iq_start[k]);
    double prev = 0, off = 0;
    for (std::size_t b = 0; b < n; ++b) {
      const double w = std::arg(c(run.iq[(b * R + k) * 2], run.iq[(b * R + k) * 2 + 1]));
      if (b) off += std::round((prev - w) / (2 * M_PI)) * 2 * M_PI;
      prev = w;
      meas[b * R + k] = (w + off) * run.wavelength_m / (2 * M_PI);
    }
  }
  for (std::size_t b = 0; b < n && run.time_s[b] < t_detect - 0.002; ++b, ++nrest)
    for (std::size_t k = 0; k < R; ++k) rest[k] += meas[b * R + k];
  if (nrest == 0) return t_detect;
  for (double& r : rest) r /= double(nrest);
  const double g = run.scene.gravity_mps2;
  auto cost = [&](double t0) {
    double s = 0;
    for (std::size_t b = 0; b < n; ++b) {
      const double dt = std::max(0.0, run.time_s[b] - t0);
      if (run.time_s[b] > t0 + 0.6 * fall_s) break;  // the early fall: nominal-geometry errors stay small
      const Vec3 p = p0 - Vec3(0, 0, 0.5 * g * dt * dt);
      for (std::size_t k = 0; k < R; ++k) {
        const double model = (p - run.nominal.tx).norm() + (p - run.nominal.rx[k]).norm() -
                             (p0 - run.nominal.tx).norm() - (p0 - run.nominal.rx[k]).norm();
        s += std::pow(meas[b * R + k] - rest[k] - model, 2);
      }
    }
    return s;
  };
  // Golden-section search over the 20 ms before the detection.
  double a = t_detect - 0.02, b = t_detect + 0.002;
  const double r = (std::sqrt(5.0) - 1) / 2;
  double c = b - r * (b - a), d = a + r * (b - a), fc = cost(c), fd = cost(d);
  while (b - a > 1e-6) {
    if (fc < fd) b = d, d = c, fd = fc, c = b - r * (b - a), fc = cost(c);
    else a = c, c = d, fc = fd, d = a + r * (b - a), fd = cost(d);
  }
  return 0.5 * (a + b);
}

}  // namespace

namespace {

// A recording's block means, its noise and each receiver's own IQ fit.
struct Reduced {
  CalibrationRun run;
  BlockMeans bm;
  double fs = 0, duration_s = 0, t_detect = 0;
};

Reduced reduce(const std::string& path, const CalibrationOptions& opt) {
  opt.validate();
  RecordingReader rd(path);
  const RecordingInfo& info = rd.info();
  Reduced d;
  CalibrationRun& run = d.run;
  run.name = path;
  run.nominal = info.geometry;
  run.scene = info.scene;
  check_rig(path, run.nominal, run.scene);
  run.wavelength_m = wavelength_m(info.carrier_frequency_hz, info.scene);
  const std::size_t R = info.num_receivers();
  d.fs = info.sample_rate_hz;
  d.duration_s = info.duration_s();
  ProcessOptions po;
  po.block_s = opt.block_s;
  po.motion = opt.motion;
  po.scene_receiver_constants = false;
  d.bm = read_block_means(rd, po);
  const double block_s = d.bm.block / d.fs;
  const MotionDetection det = detect_motion(d.bm.means, R, block_s, po.motion);
  if (d.bm.means.empty() || !det.found) throw ProcessingError(path + ": no motion found");
  d.t_detect = d.bm.t0(d.fs) + det.start_block * block_s;
  if (d.t_detect - d.bm.t0(d.fs) < opt.rest_s)
    throw ProcessingError(fmt::format("{}: only {:.1f} ms of rest before the motion; calibration needs {:.1f} ms", path,
                                      1e3 * (d.t_detect - d.bm.t0(d.fs)), 1e3 * opt.rest_s));
  std::vector<std::string> short_arcs;
  check_clipping(d.bm, R, det, info, 0.0, path, short_arcs);  // the bundle fits every block mean: none may be clipped
  // The bundle's model holds each run's offsets constant (its start must be of that model).
  ProcessOptions constant_offsets = po;
  constant_offsets.iq.dc_drift_degree = 0;
  run.iq_start = fit_receivers(d.bm, R, det, block_s, constant_offsets, path, short_arcs);
  run.noise_sigma_v = det.noise_sigma_v;
  return d;
}

// The block means whose centres lie in [t_from, t_to].
void keep_window(Reduced& d, double t_from, double t_to) {
  CalibrationRun& run = d.run;
  const std::size_t R = run.num_receivers(), nb = d.bm.means.size() / (2 * R);
  run.time_s.clear();
  run.iq.clear();
  for (std::size_t b = 0; b < nb; ++b) {
    const double t = (double(d.bm.first + b * d.bm.block) + 0.5 * double(d.bm.block - 1)) / d.fs;
    if (t < t_from || t > t_to) continue;
    run.time_s.push_back(t);
    run.iq.insert(run.iq.end(), d.bm.means.begin() + long(b * R * 2), d.bm.means.begin() + long((b + 1) * R * 2));
  }
}

}  // namespace

CalibrationRun load_run(const std::string& path, const CalibrationOptions& opt) {
  Reduced d = reduce(path, opt);
  CalibrationRun& run = d.run;
  const double fall_s = fall_time_s(path, run.scene, opt.contact_margin_s);
  keep_window(d, d.t_detect - opt.rest_s - 0.02, d.t_detect + fall_s);
  run.release_time_s = refine_release(run, d.t_detect, fall_s);
  run.contact_time_s = run.release_time_s + fall_s;
  if (run.contact_time_s > d.duration_s)
    throw ProcessingError(fmt::format("{}: the recording ends {:.1f} ms before the predicted contact: the free fall "
                                      "must be recorded whole",
                                      path, 1e3 * (run.contact_time_s - d.duration_s)));
  keep_window(d, run.release_time_s - opt.rest_s, run.contact_time_s - opt.contact_margin_s);
  return std::move(d.run);
}

CalibrationRun load_stage_run(const std::string& path, const StagePath& stage, const CalibrationOptions& opt) {
  Reduced d = reduce(path, opt);
  CalibrationRun& run = d.run;
  if (stage.time_s.front() - opt.rest_s < 0 || stage.time_s.back() > d.duration_s)
    throw ProcessingError(fmt::format("{}: the stage path ({:.3f} to {:.3f} s) and {:.0f} ms of rest before it must lie "
                                      "within the recording (0 to {:.3f} s)",
                                      path, stage.time_s.front(), stage.time_s.back(), 1e3 * opt.rest_s, d.duration_s));
  run.stage = stage;
  run.release_time_s = 0;  // the clock offset's start
  run.contact_time_s = stage.time_s.back();
  keep_window(d, stage.time_s.front() - opt.rest_s, stage.time_s.back());
  return std::move(d.run);
}

Vec3 StagePath::at(double t) const {
  if (t <= time_s.front()) return position_m.front();
  if (t >= time_s.back()) return position_m.back();
  const std::size_t i = std::size_t(std::upper_bound(time_s.begin(), time_s.end(), t) - time_s.begin()) - 1;
  const double f = (t - time_s[i]) / (time_s[i + 1] - time_s[i]);
  return position_m[i] + f * (position_m[i + 1] - position_m[i]);
}

StagePath read_stage_file(const std::string& path) {
  std::istringstream in(read_text_file(path));
  StagePath s;
  std::string line;
  std::getline(in, line);  // the header
  for (std::size_t n = 2; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    double t, x, y, z;
    char c1 = 0, c2 = 0, c3 = 0, extra = 0;
    if (std::sscanf(line.c_str(), "%lf %c %lf %c %lf %c %lf %c", &t, &c1, &x, &c2, &y, &c3, &z, &extra) != 7 ||
        c1 != ',' || c2 != ',' || c3 != ',' || !std::isfinite(t) || !Vec3(x, y, z).allFinite())
      throw DataError(path, fmt::format("line {}: expected t_s,x_m,y_m,z_m (four finite numbers)", n));
    if (!s.time_s.empty() && !(t > s.time_s.back()))
      throw DataError(path, fmt::format("line {}: t_s = {} does not increase", n, t));
    s.time_s.push_back(t);
    s.position_m.emplace_back(x, y, z);
  }
  if (s.time_s.size() < 2) throw DataError(path, "a stage path needs at least two rows");
  return s;
}

std::vector<CalibrationRun> plan_runs(const SimOptions& rig, const std::vector<Vec3>& points,
                                      const CalibrationOptions& opt) {
  opt.validate();
  std::vector<CalibrationRun> runs;
  const std::size_t R = rig.geometry.rx.size();
  const double block_n = std::max(1.0, std::round(opt.block_s * rig.sample_rate_hz));
  const double sigma = rig.amplitude_v / std::sqrt(2 * std::pow(10.0, rig.snr_db / 10)) / std::sqrt(block_n);
  for (std::size_t j = 0; j < points.size(); ++j) {
    SimOptions o = rig;
    o.scene.initial_position_m = points[j];
    o.snr_db = 400;  // noise-free: the plan needs the model, not a draw of the noise
    if (o.nominal_geometry) o.geometry = *o.nominal_geometry;  // the plan's truth is what the lab believes
    o.nominal_geometry.reset();
    o.bench = BenchEffects{};  // the plan models the ideal bench: a real one's effects are what calibration meets
    CalibrationRun run;
    run.name = fmt::format("point {} ({:.3f}, {:.3f}, {:.3f})", j + 1, points[j].x(), points[j].y(), points[j].z());
    run.nominal = o.geometry;
    run.scene = o.scene;
    check_rig(run.name, run.nominal, run.scene);
    run.wavelength_m = wavelength_m(o.carrier_frequency_hz, o.scene);
    const double fall_s = fall_time_s(run.name, o.scene, opt.contact_margin_s);
    run.release_time_s = opt.rest_s;
    run.contact_time_s = run.release_time_s + fall_s;
    o.release_time_s = run.release_time_s;
    o.duration_s = run.contact_time_s + 0.01;
    const MotionModel motion(o);
    SignalSynth synth(o);
    const double step = block_n / o.sample_rate_hz;
    std::vector<Vec3> pos;
    for (double t = 0.5 * step; t <= run.contact_time_s - opt.contact_margin_s; t += step) {
      run.time_s.push_back(t);
      pos.push_back(motion.at(t).position_m);
    }
    run.iq.resize(pos.size() * R * 2);
    synth.generate(pos.data(), pos.size(), run.iq.data());
    run.noise_sigma_v.assign(R, sigma);
    for (std::size_t k = 0; k < R; ++k) {
      const SimReceiver& s = synth.receiver(k);
      ReceiverCorrection c;
      c.gain = s.gain, c.skew_rad = s.skew_deg * M_PI / 180;
      c.dc_i_v = s.dc_i * o.amplitude_v, c.dc_q_v = s.dc_q * o.amplitude_v, c.amplitude_v = o.amplitude_v;
      run.iq_start.push_back(c);
    }
    runs.push_back(std::move(run));
  }
  return runs;
}

}  // namespace radar::calib
