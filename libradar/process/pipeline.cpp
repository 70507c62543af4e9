#include "libradar/process/pipeline.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "libradar/base/errors.h"
#include "libradar/locate/batch_track.h"
#include "libradar/locate/bed_index.h"
#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/rts_smoother.h"
#include "libradar/locate/slip_detect.h"
#include "libradar/process/block_means.h"
#include "libradar/process/motion_model.h"
#include "libradar/process/stream_track.h"
#include "libradar/process/uncertainty.h"
#include "libradar/recording/recording.h"

namespace radar {

namespace {

// The RTS rung: a white-jerk Kalman filter and Rauch-Tung-Striebel pass over the unsmoothed
// per-sample positions, each with its Cramer-Rao covariance; then the output samples. The
// smoother's velocity replaces the Savitzky-Golay derivative.
void rts_smooth(Tracked& t, const RecordingInfo& info, bool vertical, const std::vector<double>& snr, double lambda,
                const ProcessOptions& opt, std::vector<std::string>& diagnostics) {
  Trajectory& tr = t.traj;
  const std::size_t n = tr.size(), R = info.num_receivers();
  std::vector<double> sigma;
  for (double s : snr) sigma.push_back(lambda / (2 * M_PI) / std::sqrt(2 * s * double(t.decimation)));
  const Eigen::Matrix3d cov = locate_covariance(info.geometry, info.scene.initial_position_m, sigma.data(), vertical);
  RtsOptions ro;
  ro.vertical = vertical;
  RtsSmoother filter(ro, info.sample_rate_hz / double(t.decimation));
  RtsStorage storage(n, vertical);
  filter.reset(tr.position_m[0], cov, storage);
  filter.filter(tr.position_m.data(), &cov, 0, n, storage);
  std::vector<Vec3> p(n), v(n);
  const RtsSummary sum = filter.smooth(storage, p.data(), v.data(), nullptr, nullptr);
  if (sum.skipped) diagnostics.push_back(fmt::format("RTS smoother: {} samples skipped", sum.skipped));
  const std::size_t D = std::max<std::size_t>(1, opt.decimation(info.sample_rate_hz) / t.decimation);
  Trajectory out;
  for (std::size_t i = 0; i < n; i += D) {
    out.time_s.push_back(tr.time_s[i]);
    out.position_m.push_back(p[i]);
    out.velocity_mps.push_back(v[i]);
    out.path_m.insert(out.path_m.end(), &tr.path_m[i * R], &tr.path_m[i * R] + R);
  }
  tr = std::move(out);
  t.decimation *= D;
  t.half = std::size_t(std::lround(opt.smoothing.window_s * info.sample_rate_hz / 2));  // for the impact's spacing
}

// The vertical model with a lateral drift (locate_on_lateral_drift, unless the motion model
// chose one and located t on it: found): false (with a diagnostic) when the fit fails: t
// stays free.
bool model_lateral_drift(Tracked& t, const RecordingInfo& info, const std::vector<double>& snr, double lambda,
                         const ProcessOptions& opt, const std::optional<LateralDrift>& found, ProcessResult& res,
                         LateralDrift& drift) {
  drift = found ? *found
                : locate_on_lateral_drift(t, info, snr, lambda, opt, res.motion.start_time_s, res.motion.stop_time_s);
  if (!drift.ok) {
    res.diagnostics.push_back(drift.message + "; solved in 3-D");
    return false;
  }
  res.diagnostics.push_back(drift.message);
  res.lateral_drift = true;
  res.lateral_drift_mps = drift.velocity_mps, res.lateral_drift_sigma_mps = drift.sigma_mps;
  return true;
}

// The bed's index from the smoothed paths of the samples deep in the bed; with it, every
// output sample is located again.
void refit_bed_index(Tracked& t, const RecordingInfo& info, bool vertical, const LateralDrift* drift,
                     const std::vector<double>& snr, double lambda, const ProcessOptions& opt, ProcessResult& res) {
  Trajectory& tr = t.traj;
  const std::vector<double> each = smoothed_path_sigma(t, snr, lambda, opt.smoothing.degree);
  const double sigma = std::accumulate(each.begin(), each.end(), 0.0) / double(each.size());  // the receivers' mean
  LocateOptions lo = opt.locate;
  lo.vertical = vertical;
  const double independent = std::max(1.0, double(2 * t.half + 1) / double(t.decimation));
  const BedIndexResult b = estimate_bed_index(info.geometry, info.scene, lo, tr.path_m.data(), tr.position_m.data(),
                                              tr.size(), sigma, independent, BedIndexOptions{});
  res.diagnostics.push_back(b.message);
  if (!b.ok) return;
  res.bed_index = b.index, res.bed_index_sigma = b.sigma;
  Scene sc = info.scene;
  sc.bed_refractive_index = b.index * sc.refractive_index;
  relocate(t, info, BedModel::from_scene(sc), lo, drift);
}

// The batch trajectory solve (--mode batch): one fit of rest, free-fall parabola and smoothed
// penetration to every unsmoothed path; replaces the per-sample trajectory at the output
// samples and gives the impact from the parabola's covariance, with the impact fit's g (known
// or free) and window. false (with a diagnostic) when the model does not fit: the per-sample
// result stands.
bool batch_solve(Tracked& t, const RecordingInfo& info, bool vertical, double motion_start_s,
                 const std::vector<double>& snr, double lambda, const ImpactFitOptions& io, Trajectory& traj,
                 ImpactResult& impact, std::vector<std::string>& diagnostics) {
  const std::size_t R = info.num_receivers(), n = t.raw.size() / R, first = t.raw_first;
  const double fr = t.raw_rate_hz, step = double(t.decimation) * fr / info.sample_rate_hz, t0 = double(first) / fr;
  BatchTrackInput in;  // its sample 0 is the segment's first: times from t0
  in.paths_m = t.raw.data(), in.samples = n, in.sample_rate_hz = fr;
  in.release_index = std::min(n - 1, std::size_t(std::max(0.0, motion_start_s - t0) * fr));
  const double decimated = info.sample_rate_hz / fr;  // a low-pass before unwrapping averaged this many
  for (double s : snr) in.path_sigma_m.push_back(lambda / (2 * M_PI) / std::sqrt(2 * s * decimated));
  if (R >= 4) {  // redundant receivers: cycle slips show in the locate residual and are undone
    SlipDetectOptions so;
    so.wavelength_m = lambda;
    so.noise_sigma_m = std::min(lambda / 20, *std::max_element(in.path_sigma_m.begin(), in.path_sigma_m.end()));
    const SlipSummary slips =
        correct_slips(info.geometry, BedModel::from_scene(info.scene), info.scene.initial_position_m, t.raw.data(), n, so);
    if (!slips.ok || slips.corrected) diagnostics.push_back("cycle slips: " + slips.brief());
  }
  std::vector<Vec3> guess(n), position(n), velocity(n);  // the per-sample track, interpolated
  for (std::size_t i = 0; i < n; ++i) {
    const double x = double(first + i) / step;
    const std::size_t j = std::min(traj.size() - 2, std::size_t(x));
    guess[i] = traj.position_m[j] + (x - double(j)) * (traj.position_m[j + 1] - traj.position_m[j]);
  }
  in.positions_m = guess.data();
  BatchTrackOptions bo;
  bo.vertical = vertical;
  bo.free_gravity = io.gravity == ImpactFitOptions::Gravity::Free;
  bo.max_window_s = io.max_window_s;
  const BatchTrackResult b = batch_track(info.geometry, info.scene, in, bo, position.data(), velocity.data());
  if (!b.ok) {
    diagnostics.push_back("batch solve: " + b.message + "; the per-sample trajectory is given instead");
    return false;
  }
  for (std::size_t j = 0; j < traj.size(); ++j) {  // outside the segment the per-sample rest stands
    const std::size_t i = std::size_t(std::lround(double(j) * step));
    if (i >= first && i < first + n) traj.position_m[j] = position[i - first], traj.velocity_mps[j] = velocity[i - first];
  }
  if (!b.flight_fitted) return true;  // too short a fall: the per-sample impact (from rest) stands
  impact = ImpactResult{};
  impact.found = b.impact_found;
  if (!b.impact_found) return true;
  impact.speed_mps = b.impact_speed_mps, impact.speed_sigma_mps = b.impact_speed_sigma_mps;
  impact.time_s = t0 + b.contact_time_s;
  impact.position_m = position[std::min(n - 1, b.contact_index)];
  impact.position_m.z() = info.scene.contact_z_m();
  impact.fit_start_s = t0 + double(b.window_start_index) / fr, impact.fit_end_s = t0 + b.contact_time_s;
  impact.fit_samples = b.contact_index - std::min(b.contact_index, b.window_start_index);
  impact.fit_end_velocity_mps = b.impact_velocity_mps.z();
  impact.fitted_gravity_mps2 = bo.free_gravity ? b.gravity_mps2 : 0.0;
  impact.fitted_gravity_sigma_mps2 = b.gravity_sigma_mps2;
  impact.method = bo.free_gravity ? "batch trajectory fit (g free)" : "batch trajectory fit (g known)";
  impact.speed_source = "fit";
  impact.speed_sigma_from_height_mps = declared_speed_sigma(info.scene);
  return true;
}


// What the scene declares, unless the options say otherwise: the motion model, the plane, the
// receivers' constants, the bed's index, a lateral drift.
struct Declared {
  ProcessOptions opt;
  ModelRequest model;
  bool estimate_bed = false;
};

Declared declared(const ProcessOptions& options, const RecordingInfo& info, const std::string& path) {
  Declared d;
  d.opt = options;
  ProcessOptions& opt = d.opt;
  if (opt.motion_model == ProcessOptions::Motion::Scene)
    opt.motion_model = parse_enum<ProcessOptions::Motion>(info.scene.motion_model, "scene.motion_model");
  d.model.motion = opt.motion_model;
  d.model.planar = opt.motion_model == ProcessOptions::Motion::Planar;
  if (!d.model.planar && !std::isnan(opt.plane_azimuth_deg))  // given, it would be ignored
    throw ConfigError(fmt::format("plane_azimuth_deg = {} (--plane-azimuth): only the planar motion model has a plane, "
                                  "this run's is {}",
                                  opt.plane_azimuth_deg, to_string(opt.motion_model)));
  if (d.model.planar) {
    if (opt.batch || opt.rts || opt.locate.mode != LocateOptions::Mode::Fast)
      throw ConfigError("motion_model planar: solved per sample by Gauss-Newton only (--mode fast, no --rts or --locate)");
    const double deg = std::isfinite(opt.plane_azimuth_deg) ? opt.plane_azimuth_deg : info.scene.plane_azimuth_deg;
    opt.locate.plane_azimuth_rad = deg * M_PI / 180;
  }
  if (opt.receiver_constants.empty() && opt.scene_receiver_constants) opt.receiver_constants = info.scene.receiver_constants;
  using D = ProcessOptions::Declared;
  auto given = [](D x, bool scene) { return x == D::Scene ? scene : x == D::Yes; };
  d.estimate_bed = given(opt.estimate_bed_index, info.scene.bed_index_model == "estimate");
  // A free 3-D solve has x and y already: the drift is a model of the vertical drop.
  d.model.drifting = given(opt.lateral_drift, info.scene.lateral_drift) &&
                     opt.motion_model != ProcessOptions::Motion::Free && !d.model.planar;
  const std::size_t R = info.num_receivers();
  if (R < 3) throw ProcessingError(fmt::format("{}: {} receiver(s): locating in 3-D needs at least 3", path, R));
  if (!opt.receiver_constants.empty() && opt.receiver_constants.size() != R)
    throw ConfigError(fmt::format("receiver_constants: {} given for {} receivers", opt.receiver_constants.size(), R));
  return d;
}

ProcessResult started_result(const RecordingInfo& info, const ProcessOptions& opt) {
  ProcessResult res;
  res.num_receivers = info.num_receivers();
  res.sample_rate_hz = info.sample_rate_hz;
  res.geometry_source = opt.geometry_origin();
  if (!info.complete)
    res.diagnostics.push_back(fmt::format("the recording is incomplete (interrupted, or still being written): "
                                          "processed its {} samples up to the last flush", info.num_samples));
  if (!info.gaps.empty())
    res.diagnostics.push_back(fmt::format("the recording has {} gap{} ({} samples missing, processed as zeros)",
                                          info.gaps.size(), info.gaps.size() == 1 ? "" : "s", info.missing_samples()));
  return res;
}

// Pass 1: where the motion is, and the receivers' own IQ constants (into res).
struct Survey {
  BlockMeans bm;
  MotionDetection det;
  std::vector<std::string> short_arcs;  // receivers whose arcs are too short for their own fit
};

Survey survey(RecordingReader& rd, const RecordingInfo& info, const ProcessOptions& opt, const std::string& path,
              ProcessResult& res, Laps& lap) {
  Survey s;
  const std::size_t R = info.num_receivers();
  const double fs = info.sample_rate_hz;
  s.bm = read_block_means(rd, opt);
  lap("read block means");
  const double block_s = s.bm.block / fs;
  s.det = detect_motion(s.bm.means, R, block_s, opt.motion);
  if (!s.det.found) throw ProcessingError(fmt::format("{}: no motion found ({} samples)", path, info.num_samples));
  res.motion = {true, s.bm.t0(fs) + s.det.start_block * block_s, s.bm.t0(fs) + s.det.stop_block * block_s,
                s.bm.first + s.det.reference_blocks * s.bm.block};
  if (s.det.reference_blocks == 0 && s.bm.first == 0)
    res.diagnostics.push_back("no rest before the motion: the first sample is taken as the release point");
  check_clipping(s.bm, R, s.det, info, opt.max_clipped_fraction, path, res.diagnostics);
  // Constant offsets first: a drift is a candidate of the motion model (motion_model.h), tried
  // only where the constant ones leave the vertical fall misfitting.
  ProcessOptions constant_offsets = opt;
  constant_offsets.iq.dc_drift_degree = 0;
  res.iq = fit_receivers(s.bm, R, s.det, block_s, constant_offsets, path, s.short_arcs);
  lap("IQ fit per receiver");
  return s;
}

// After the model: a lateral drift, the bed's index, the RTS smoother, each where asked.
void refine(Tracked& tr, const RecordingInfo& info, const Declared& d, const Survey& s, ModelDecision& m,
            ProcessResult& res, LateralDrift& drift, Laps& lap) {
  const ProcessOptions& opt = d.opt;
  const double lambda = wavelength_m(info.carrier_frequency_hz, info.scene);
  if ((d.model.drifting || m.lateral_drift) &&
      model_lateral_drift(tr, info, m.snr, lambda, opt, m.lateral_drift, res, drift)) {
    m.vertical = true;
    res.motion_model = "vertical+drift";
    lap("lateral drift");
  }
  const LateralDrift* on_drift = res.lateral_drift ? &drift : nullptr;
  for (const auto& a : s.short_arcs)
    res.diagnostics.push_back(a + (m.vertical ? "; taken from the vertical joint fit of all receivers"
                                              : "; assuming an ideal receiver (gain 1, skew 0)"));
  if (d.estimate_bed) {
    refit_bed_index(tr, info, m.vertical, on_drift, m.snr, lambda, opt, res);
    lap("bed index");
  }
  if (opt.rts) {
    rts_smooth(tr, info, m.vertical, m.snr, lambda, opt, res.diagnostics);
    if (on_drift)  // the smoother's vertical model holds x, y at the start: they are the line's
      for (std::size_t i = 0; i < tr.traj.size(); ++i) tr.traj.position_m[i].head<2>() = drift.at(tr.traj.time_s[i]);
    lap("RTS smoother");
  }
}

// The velocity (the Savitzky-Golay derivative, unless the RTS smoother gave it) and the locate's summary.
void velocity(Tracked& tr, const RecordingInfo& info, const ProcessOptions& opt, bool z_only, ProcessResult& res) {
  Trajectory& traj = tr.traj;
  const std::size_t D = tr.decimation, M = traj.size();
  const LocateSummary& ls = tr.locate;
  res.locate_residual_rms_m = ls.residual_rms_m;
  res.gdop_at_rest = gdop(info.geometry, info.scene.initial_position_m);
  if (ls.rank_deficient)
    res.diagnostics.push_back(fmt::format("locate: {} samples with a rank-deficient geometry", ls.rank_deficient));
  if (ls.not_converged) res.diagnostics.push_back(fmt::format("locate: {} samples did not converge", ls.not_converged));
  if (opt.rts) return;
  // The same window in output samples; a vertical solve leaves x and y constant.
  traj.velocity_mps.assign(M, Vec3::Zero());
  const SavitzkyGolay dsg(std::max<std::size_t>(tr.half / D, 2), opt.smoothing.degree, 1);
  for (int c = z_only ? 2 : 0; c < 3; ++c) dsg.apply(traj.position_m[0].data() + c, M, 3, traj.velocity_mps[0].data() + c, 3);
  for (auto& v : traj.velocity_mps) v *= info.sample_rate_hz / double(D);
}

// The impact (the free fall's, or the batch fit's) and the Cramer-Rao bounds of the model used.
void impact_and_bounds(Tracked& tr, const RecordingInfo& info, const Declared& d, const ModelDecision& m,
                       bool on_drift, ProcessResult& res, Laps& lap) {
  const ProcessOptions& opt = d.opt;
  const double lambda = wavelength_m(info.carrier_frequency_hz, info.scene), fs = info.sample_rate_hz;
  Trajectory& traj = tr.traj;
  res.impact = fit_impact(traj, res.motion.start_time_s, info.scene,
                          tr.independent(), opt.impact);
  if (opt.batch) {
    // The batch model's flight is a 3-D parabola: free, it holds a drift in flight.
    batch_solve(tr, info, m.vertical && !on_drift, res.motion.start_time_s, m.snr, lambda, opt.impact, traj,
                res.impact, res.diagnostics);
    lap("batch solve");
  }
  if (!res.impact.found) res.diagnostics.push_back("the projectile never reached the bed surface");
  const std::string declared = declared_speed_warning(res.impact, info.scene);
  if (!declared.empty()) res.diagnostics.push_back(declared);
  const bool planar = d.model.planar;
  const CramerRaoBound crb = cramer_rao(info.geometry, info.scene.initial_position_m, m.snr, lambda,
                                        planar ? opt.locate.plane_azimuth_rad : NAN);
  res.crb_z_sigma_m = m.vertical ? crb.z_sigma_vertical_m : planar ? crb.z_sigma_planar_m : crb.z_sigma_free_m;
  if (!m.vertical && !planar) {  // the richer model: say which direction the geometry leaves poorly determined
    const std::string weak =
        poorly_determined(crb.position_cov, SavitzkyGolay(tr.half, opt.smoothing.degree).noise_gain());
    if (!weak.empty()) res.diagnostics.push_back("free 3-D model: after smoothing, " + weak);
    const std::string wander = lateral_wander(traj, res.motion.start_time_s, res.motion.stop_time_s,
                                              info.scene.contact_z_m(), crb.position_cov,
                                              SavitzkyGolay(tr.half, opt.smoothing.degree).noise_gain());
    if (!wander.empty()) res.diagnostics.push_back(wander);
  }
  const auto& im = res.impact;
  if (im.fit_samples)
    res.crb_speed_sigma_mps = impact_speed_bound(res.crb_z_sigma_m, fs, im.fit_end_s - im.fit_start_s,
                                                 im.fit_end_velocity_mps, im.speed_mps, info.scene.gravity_mps2);
  lap("impact and bounds");
}

// What the noise and the IQ constants' errors leave in each position and in the impact speed.
void uncertainty(const Tracked& tr, const RecordingInfo& info, const Survey& s, const ModelDecision& m,
                 const LateralDrift* drift, const ProcessOptions& opt, ProcessResult& res) {
  const std::size_t R = info.num_receivers(), rest_blocks = std::max<std::size_t>(s.det.reference_blocks, 1);
  UncertaintyInput in;
  in.rest_iq.assign(R, 0.0);
  for (std::size_t b = 0; b < rest_blocks; ++b)  // the rest reference's raw mean: where its phase was taken
    for (std::size_t k = 0; k < R; ++k)
      in.rest_iq[k] += std::complex<double>(s.bm.means[(b * R + k) * 2], s.bm.means[(b * R + k) * 2 + 1]) / double(rest_blocks);
  in.rest_samples = res.motion.rest_samples;
  in.rest_time_s = 0.5 * double(res.motion.rest_samples) / info.sample_rate_hz;
  in.snr = m.snr;
  in.path_sigma_m = smoothed_path_sigma(tr, m.snr, wavelength_m(info.carrier_frequency_hz, info.scene), opt.smoothing.degree);
  in.z_only = m.vertical;
  in.drift = drift;
  in.independent = tr.independent();
  in.carrier_sigma_per_s = carrier_rate_sigma(tr.carrier, opt.carrier);
  in.carrier_ref_time_s = tr.carrier.ref_time_s;
  in.impact = opt.impact;
  add_uncertainty(info, in, res);
}

}  // namespace

ProcessResult process_recording(const std::string& path, const ProcessOptions& options) {
  options.validate();
  RecordingReader rd(path);
  rd.bridge_non_finite_runs(options.max_bridged_samples);
  const RecordingInfo info = effective_info(rd.info(), options, path);  // every stage locates with its geometry
  const Declared d = declared(options, info, path);
  const ProcessOptions& opt = d.opt;
  ProcessResult res = started_result(info, opt);
  Laps lap(res.stage_seconds);
  const Survey s = survey(rd, info, opt, path, res, lap);
  ProcessOptions stream_opt = opt;  // the RTS smoother takes every sample, unsmoothed
  if (opt.rts) stream_opt.smoothing.window_s = 0, stream_opt.output_decimation = 1;
  ModelDecision m = decide_motion_model(rd, info, s.bm, s.det, !s.short_arcs.empty(), d.model, opt, stream_opt, res, lap);
  Tracked& tr = m.tracked;
  if (tr.carrier.fitted)
    res.carrier_drift_per_s = tr.carrier.rate_per_s, res.carrier_drift_sigma_per_s = tr.carrier.sigma_per_s;
  res.carrier_drift = tr.carrier.applied;
  if (!tr.carrier.message.empty()) res.diagnostics.push_back(tr.carrier.message);
  res.motion_model = m.vertical ? "vertical" : d.model.planar ? "planar" : "free";
  if (opt.locate.mode == LocateOptions::Mode::ClosedForm && info.scene.models_bed())
    res.diagnostics.push_back(fmt::format(
        "closed-form locate ignores the bed (index {}): samples in it are placed too deep by about (n - 1) x depth",
        info.scene.bed_refractive_index));
  if (!m.implausible.empty())
    throw ProcessingError(fmt::format("{}: {} ({} motion): the geometry or the IQ correction does not fit the data",
                                      path, m.implausible, res.motion_model));
  LateralDrift drift;  // the free 3-D solve's x, y fitted by a line, then z alone on it
  refine(tr, info, d, s, m, res, drift, lap);
  velocity(tr, info, opt, m.vertical && !res.lateral_drift, res);
  lap("velocity");
  impact_and_bounds(tr, info, d, m, res.lateral_drift, res, lap);
  if (!rd.bridged().empty()) res.diagnostics.push_back(describe_bridged(rd.bridged(), info.sample_rate_hz));
  res.trajectory = std::move(tr.traj);
  uncertainty(tr, info, s, m, res.lateral_drift ? &drift : nullptr, opt, res);
  lap("uncertainty");
  return res;
}

}  // namespace radar
