#include "libradar/process/motion_model.h"

#include <fmt/format.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/iq/vertical_fit.h"
#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/slip_repair.h"
#include "libradar/phase/smoothing.h"

namespace radar {
namespace {

using Motion = ProcessOptions::Motion;
constexpr std::size_t kDriftFitPoints = 4000;  // block means per receiver for the drifting-DC candidate

// Per-sample SNR of each receiver, A^2 / (2 sigma^2), sigma of one sample = block sigma * sqrt(block).
std::vector<double> per_sample_snr(const std::vector<ReceiverCorrection>& iq, const MotionDetection& det,
                                   std::size_t block) {
  std::vector<double> snr(iq.size());
  for (std::size_t k = 0; k < iq.size(); ++k)
    snr[k] = std::pow(iq[k].amplitude_v, 2) / (2 * std::pow(det.noise_sigma_v[k], 2) * double(block));
  return snr;
}

// How well the located model explains the smoothed paths: the RMS residual against what the
// noise alone leaves (R - unknowns of R paths' variance, each path's per-sample sigma
// lambda / (2 pi sqrt(2 SNR)) times the smoothing's noise gain).
struct Adequacy {
  double reduced_chi2 = 0, misfit_m = 0;
  bool fits(const VerticalFitOptions& o) const { return misfit_m <= o.max_misfit_m || reduced_chi2 <= o.max_reduced_chi2; }
};
Adequacy adequacy(const Tracked& t, const std::vector<double>& snr, double lambda, int degree, int unknowns,
                  double residual_rms_m) {
  const double gain = SavitzkyGolay(t.half, degree).noise_gain();
  const std::size_t R = snr.size();
  double var = 0;
  for (double s : snr) var += std::pow(lambda / (2 * M_PI) * gain, 2) / (2 * s) / double(R);
  const double expected = var * double(R - unknowns) / double(R);
  const double rms2 = std::pow(residual_rms_m, 2);
  return {expected > 0 ? rms2 / expected : 0.0, std::sqrt(std::max(0.0, rms2 - expected))};
}
Adequacy adequacy(const Tracked& t, const std::vector<double>& snr, double lambda, int degree, int unknowns) {
  return adequacy(t, snr, lambda, degree, unknowns, t.locate.residual_rms_m);
}

// The RMS path residual of t's located positions over the samples from t0 to t1 only: a model
// of the motion is judged where the motion is, not diluted by the rests either side, where any
// model fits (on the bundled drop the rests are half the recording).
double residual_rms_between(const Tracked& t, const RecordingInfo& info, double t0, double t1) {
  const BedModel bed = BedModel::from_scene(info.scene);
  const std::size_t R = info.num_receivers();
  double sum2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < t.traj.size(); ++i) {
    if (t.traj.time_s[i] < t0 || t.traj.time_s[i] > t1) continue;
    for (std::size_t k = 0; k < R; ++k)
      sum2 += std::pow(t.traj.path_m[i * R + k] - bistatic_path(t.traj.position_m[i], info.geometry.tx, info.geometry.rx[k], bed), 2);
    n += R;
  }
  return n ? std::sqrt(sum2 / double(n)) : 0.0;
}

// The joint fit runs for a vertical candidate when asked, or (auto) where the receivers' own
// fits are not enough: the accurate rungs, arcs too short for a receiver's own fit, and arcs
// of few turns (joint_fit_below_turns: a release at the surface).
bool wants_joint_fit(const ModelRequest& rq, const ProcessOptions& opt, bool short_arcs,
                     const std::vector<ReceiverCorrection>& iq) {
  using Joint = ProcessOptions::JointFit;
  if (rq.motion == Motion::Free || rq.planar || rq.drifting) return false;
  const bool few_turns = std::any_of(iq.begin(), iq.end(), [&](const ReceiverCorrection& c) {
    return c.method != "constants" && c.arc_turns < opt.joint_fit_below_turns;  // a circle fit needs no turns
  });
  return opt.joint_fit == Joint::Always ||
         (opt.joint_fit == Joint::Auto &&
          (opt.locate.mode == LocateOptions::Mode::Accurate || opt.batch || opt.rts || short_arcs || few_turns));
}

// The state of the decision while the candidates are tried.
struct Decider {
  RecordingReader& rd;
  const RecordingInfo& info;
  const BlockMeans& bm;
  const MotionDetection& det;
  const ModelRequest& rq;
  const ProcessOptions& opt;
  const ProcessOptions& stream_opt;
  ProcessResult& res;
  Laps& lap;
  double lambda;
  bool joint = false, vertical = false;
  std::optional<std::vector<ReceiverCorrection>> vertical_iq;  // a usable joint fit's (adequate or not), or the receivers'
  ModelDecision out;

  VerticalFitResult run_joint(const std::vector<ReceiverCorrection>& iq) const;
  std::optional<std::vector<ReceiverCorrection>> drifting_offsets();
  std::string drift_verdict;  // why drifting offsets do not explain a misfit, once tried
  void drift_chosen(const std::vector<ReceiverCorrection>& iq, double misfit_m, double constant_misfit_m);
  void joint_fit();
  void repair_slips();
  void candidate(const std::string& model, const std::string& test, const std::string& outcome) {
    out.candidates.push_back({model, test, outcome});
  }
  void judge_z_only();
  void judge_plane();
  void fall_back_to_vertical(std::optional<Tracked>& joint_paths);
  // The fast path's drifting-offset candidate, kept while the 3-D solve is judged.
  std::optional<Tracked> drift_paths;
  std::vector<ReceiverCorrection> drift_iq;
  double drift_misfit_m = 0, drift_chi2 = 0;
  std::string wander() const;
  std::string free_misfit() const;
  std::string drift_misfit();
  void keep_vertical(std::optional<Tracked>& joint_paths, const std::string& why);
  // The not-vertical warning's "; solved in 3-D" replaced by what was done instead.
  void retell_3d(const std::string& instead) {
    const std::string tail = "; solved in 3-D";
    for (std::string& d : res.diagnostics)
      if (d.size() > tail.size() && d.compare(d.size() - tail.size(), tail.size(), tail) == 0)
        d.replace(d.size() - tail.size(), tail.size(), instead);
  }
};

VerticalFitResult Decider::run_joint(const std::vector<ReceiverCorrection>& iq) const {
  const double block_s = double(bm.block) / info.sample_rate_hz;
  std::vector<double> scratch;
  const std::vector<double>& means = undrifted_means(bm, info.num_receivers(), block_s, iq, scratch);
  return fit_vertical(means, block_s, det, info.geometry, info.scene, lambda, iq, opt.vertical);
}

// The receivers refitted with offsets that may drift in time (iq.dc_drift_degree): nullopt
// when the information criterion keeps every receiver's constant, or the refit fails.
std::optional<std::vector<ReceiverCorrection>> Decider::drifting_offsets() {
  if (opt.iq.dc_drift_degree == 0 || rq.motion == Motion::Free) return std::nullopt;
  std::vector<std::string> notes;
  std::vector<ReceiverCorrection> iq;
  // A drift's few more parameters need more points than fast mode's 500: on the bundled drop
  // with 10 % of drift, 500 left 54 um of misfit, 2000 left 9 um (paid only when tried).
  ProcessOptions more = opt;
  more.max_fit_points = std::max(opt.max_fit_points, kDriftFitPoints);
  try {
    iq = fit_receivers(bm, info.num_receivers(), det, double(bm.block) / info.sample_rate_hz, more, "", notes);
  } catch (const ProcessingError& e) {
    drift_verdict = std::string("their refit failed: ") + e.what();
    return std::nullopt;
  }
  if (std::none_of(iq.begin(), iq.end(), [](const ReceiverCorrection& c) { return c.dc_drift.degree > 0; })) {
    drift_verdict = "no receiver's offsets drift by the information criterion";
    candidate("vertical with drifting DC offsets", "each receiver's IQ fit with drifting offsets", "rejected: " + drift_verdict);
    return std::nullopt;
  }
  return iq;
}

void Decider::drift_chosen(const std::vector<ReceiverCorrection>& iq, double misfit_m, double constant_misfit_m) {
  std::string which;
  for (std::size_t k = 0; k < iq.size(); ++k)
    if (iq[k].dc_drift.degree > 0) which += fmt::format("{}{} (degree {})", which.empty() ? "" : ", ", k, iq[k].dc_drift.degree);
  res.diagnostics.push_back(fmt::format(
      "the DC offsets drift in time (receivers {}): with constant offsets the vertical fall left {:.1f} um of path "
      "misfit beyond the noise, with the drift modelled {:.1f} um: modelled, vertical",
      which, 1e6 * constant_misfit_m, 1e6 * misfit_m));
}

void Decider::joint_fit() {
  VerticalFitResult vf = run_joint(res.iq);
  const bool constant_fits = vf.ok && (vf.vertical || rq.motion == Motion::Vertical);
  candidate("vertical (joint fit)",
            fmt::format("path misfit beyond the noise {:.1f} um (at most {:.1f})", 1e6 * vf.misfit_m,
                        1e6 * opt.vertical.max_misfit_m),
            !vf.ok ? "the fit failed: " + vf.message : constant_fits ? "chosen" : "rejected: " + vf.message);
  if (vf.ok && !vf.vertical) {
    if (const auto drifted = drifting_offsets()) {
      const VerticalFitResult vd = run_joint(*drifted);
      const bool fits = vd.ok && vd.vertical;
      candidate("vertical with drifting DC offsets (joint fit)",
                fmt::format("path misfit beyond the noise {:.1f} um (at most {:.1f})", 1e6 * vd.misfit_m,
                            1e6 * opt.vertical.max_misfit_m),
                fits ? "chosen" : "rejected: " + vd.message);
      if (fits) {
        drift_chosen(vd.iq, vd.misfit_m, vf.misfit_m);
        vf = vd;
      } else {
        drift_verdict = fmt::format("with the drift modelled {:.1f} um are left", 1e6 * vd.misfit_m);
      }
    }
  }
  vertical = vf.ok && (vf.vertical || rq.motion == Motion::Vertical);
  if (!vf.ok || !vf.vertical)
    res.diagnostics.push_back(vf.message + (vf.ok && !vf.vertical && !drift_verdict.empty()
                                                ? "; drifting DC offsets do not explain it (" + drift_verdict + ")"
                                                : ""));
  if (vf.ok && !vf.converged) res.diagnostics.push_back(vf.convergence);
  res.vertical_reduced_chi2 = vf.reduced_chi2;
  res.vertical_misfit_m = vf.misfit_m;
  if (vf.ok) vertical_iq = vf.iq;
  if (vertical) res.iq = vf.iq;
  if (vertical && !vf.z_m.empty()) {
    const double drop = info.scene.initial_position_m.z() - *std::min_element(vf.z_m.begin(), vf.z_m.end());
    if (drop > 0) res.depth_scale_sigma = vf.deepest_sigma_m / drop;
  }
  if (vf.ok && vf.deepest_sigma_m > opt.vertical.warn_depth_sigma_m)
    res.diagnostics.push_back(fmt::format(
        "vertical model: the I/Q arcs are short, so the depth scale is poorly determined: the lowest point is "
        "known to +-{:.2g} mm only; calibrated receiver constants (--receiver-constants) would fix it",
        1e3 * vf.deepest_sigma_m));
  lap("joint vertical fit");
}

// A vertical fall's cycle slips, found and undone on the located paths (slip_repair.h); the
// batch rung's unsmoothed paths take the same turns from the step on.
void Decider::repair_slips() {
  Tracked& t = out.tracked;
  SlipRepairOptions so;
  so.wavelength_m = lambda;
  so.max_step_samples = (2 * t.half + 1) / std::max<std::size_t>(1, t.decimation) + 2;
  const std::vector<double> before = t.traj.path_m;
  const SlipRepairResult r = repair_vertical_slips(info.geometry, BedModel::from_scene(info.scene), opt.locate,
                                                   info.scene.initial_position_m, t.traj.time_s.data(), t.traj.size(),
                                                   t.traj.path_m.data(), so);
  for (const std::string& note : r.notes) res.diagnostics.push_back("cycle slips: " + note);
  if (r.repaired == 0) return;
  const std::size_t R = info.num_receivers();
  for (std::size_t k = 0; k < R && !t.raw.empty(); ++k) {
    double applied = 0;  // turns taken off receiver k's raw paths so far
    for (std::size_t n = 0; n < t.traj.size(); ++n) {
      const double turns = (before[n * R + k] - t.traj.path_m[n * R + k]) / lambda;
      if (std::abs(turns - std::round(turns)) > so.integer_tolerance || std::round(turns) == applied) continue;
      const double delta = std::round(turns) - applied;  // a step repaired at this output sample
      applied = std::round(turns);
      const std::size_t from = std::max(std::size_t(std::ceil(t.traj.time_s[n] * t.raw_rate_hz)), t.raw_first);
      for (std::size_t i = from - t.raw_first; i < t.raw.size() / R; ++i) t.raw[i * R + k] -= delta * lambda;
    }
  }
  locate_paths(t, info, true, opt, lap);
}

// Without the joint fit, the vertical model is judged by what the z-only solve leaves
// unexplained; rejected, the same paths are located in 3-D (a locate writes the positions
// only: the paths stay as streamed).
void Decider::judge_z_only() {
  const Adequacy a = adequacy(out.tracked, out.snr, lambda, opt.smoothing.degree, 1);
  res.vertical_reduced_chi2 = a.reduced_chi2;
  res.vertical_misfit_m = a.misfit_m;
  const std::string test = fmt::format("z-only solve: {:.1f} um of path misfit beyond the noise, reduced chi-square {:.1f}",
                                       1e6 * a.misfit_m, a.reduced_chi2);
  if (a.fits(opt.vertical)) return candidate("vertical (z-only solve)", test, "chosen");
  candidate("vertical (z-only solve)", test, "rejected: the misfit is beyond the noise");
  if (const auto drifted = drifting_offsets()) {
    // One more pass over the file, paid only where the constant offsets misfit.
    Tracked t = std::move(stream_paths(rd, info, {*drifted}, res.motion, stream_opt, lap)[0]);
    locate_paths(t, info, true, opt, lap);
    const Adequacy d = adequacy(t, out.snr, lambda, opt.smoothing.degree, 1);
    const bool fits = d.fits(opt.vertical);
    candidate("vertical with drifting DC offsets (z-only solve)",
              fmt::format("{:.1f} um of path misfit beyond the noise, reduced chi-square {:.1f}", 1e6 * d.misfit_m,
                          d.reduced_chi2),
              fits ? "chosen" : "rejected: the misfit is beyond the noise");
    drift_verdict = fmt::format("with the drift modelled {:.1f} um are left", 1e6 * d.misfit_m);
    if (fits) {
      drift_chosen(*drifted, d.misfit_m, a.misfit_m);
      res.iq = *drifted;
      res.vertical_reduced_chi2 = d.reduced_chi2, res.vertical_misfit_m = d.misfit_m;
      out.tracked = std::move(t);
      return;
    }
    if (d.misfit_m < a.misfit_m) drift_paths = std::move(t), drift_iq = *drifted, drift_misfit_m = d.misfit_m, drift_chi2 = d.reduced_chi2;
  }
  res.diagnostics.push_back(fmt::format(
      "the motion is not vertical: solving for z alone leaves {:.1f} um of path misfit beyond the noise "
      "(reduced chi-square {:.1f}){}; solved in 3-D",
      1e6 * a.misfit_m, a.reduced_chi2, drift_verdict.empty() ? "" : ", and drifting DC offsets do not explain it (" + drift_verdict + ")"));
  vertical = false;
  locate_paths(out.tracked, info, false, opt, lap);
  candidate("free 3-D", "plausibility of the trajectory", "chosen unless implausible");
}

// The richer model's own adequacy: what the plane leaves beyond the noise (a warning only).
void Decider::judge_plane() {
  const Adequacy a = adequacy(out.tracked, out.snr, lambda, opt.smoothing.degree, 2);
  const std::string test = fmt::format("{:.1f} um of path misfit beyond the noise, reduced chi-square {:.1f}",
                                       1e6 * a.misfit_m, a.reduced_chi2);
  if (a.fits(opt.vertical)) return candidate("planar", test, "chosen");
  res.diagnostics.push_back(fmt::format(
      "the motion leaves the plane: solving in it leaves {:.1f} um of path misfit beyond the noise (reduced "
      "chi-square {:.1f}); --motion-model free models it",
      1e6 * a.misfit_m, a.reduced_chi2));
  candidate("planar", test, "chosen as asked, though it misfits");
}

// The one-sided geometry cannot resolve 3-D motion from these arcs: z alone is what the data
// support, lateral motion (if any) biasing it; located on the joint fit's paths where it ran,
// else on the receivers' own.
void Decider::fall_back_to_vertical(std::optional<Tracked>& joint_paths) {
  res.diagnostics.push_back("free 3-D model: " + out.implausible + "; solved for z alone instead");
  candidate("free 3-D", "plausibility of the trajectory", "rejected: " + out.implausible);
  vertical = true;
  res.iq = *vertical_iq;
  if (joint_paths) out.tracked = std::move(*joint_paths);
  locate_paths(out.tracked, info, true, opt, lap);
  out.implausible = implausible(out.tracked, info.scene);
  candidate("vertical (fall-back)", "plausibility of the trajectory",
            out.implausible.empty() ? "chosen" : "rejected: " + out.implausible);
}

// What the free 3-D solve's lateral positions say (lateral_wander): "" when they move as a
// sphere can, else the warning.
std::string Decider::wander() const {
  const CramerRaoBound crb = cramer_rao(info.geometry, info.scene.initial_position_m, out.snr, lambda);
  return lateral_wander(out.tracked.traj, res.motion.start_time_s, res.motion.stop_time_s, info.scene.contact_z_m(),
                        crb.position_cov,
                        SavitzkyGolay(out.tracked.half, opt.smoothing.degree).noise_gain());
}

// With more receivers than unknowns the free solve has a misfit of its own: lateral motion
// that explains the vertical model's misfit leaves none. "" when it fits, else why not.
std::string Decider::free_misfit() const {
  if (info.num_receivers() <= 3) return "";
  const Adequacy a = adequacy(out.tracked, out.snr, lambda, opt.smoothing.degree, 3);
  if (a.fits(opt.vertical)) return "";
  return fmt::format("free 3-D model: it misfits too: {:.1f} um of path misfit beyond the noise (reduced chi-square {:.1f})",
                     1e6 * a.misfit_m, a.reduced_chi2);
}

// Lateral motion that explains the vertical model's misfit is a constant drift (no lateral force
// acts on a falling sphere): the vertical model on the drift line fitted to the free solve then
// fits, and is chosen (out.lateral_drift, out.tracked located on it: z freed from the one-sided
// geometry's lateral GDOP). "" when it fits or cannot be fitted, else why not. With three
// receivers it is the only test of the free solve: it fits any paths.
std::string Decider::drift_misfit() {
  Tracked t = out.tracked;
  const LateralDrift drift =
      locate_on_lateral_drift(t, info, out.snr, lambda, opt, res.motion.start_time_s, res.motion.stop_time_s);
  if (!drift.ok) return "";
  const Adequacy a = adequacy(t, out.snr, lambda, opt.smoothing.degree, 1,
                              residual_rms_between(t, info, res.motion.start_time_s, res.motion.stop_time_s));
  const std::string test =
      fmt::format("drifting at ({:.1f}, {:.1f}) mm/s: {:.1f} um of path misfit beyond the noise, reduced chi-square {:.1f}",
                  1e3 * drift.velocity_mps.x(), 1e3 * drift.velocity_mps.y(), 1e6 * a.misfit_m, a.reduced_chi2);
  // By the noise alone, without the vertical model's floor in micrometres: the drift line moves
  // the heights by far more than its misfit (crosstalk on a 4 cm fall at 40 dB: a 5 mm/s drift
  // leaving 20 um, the heights 0.3 mm off), so a misfit the vertical model could carry in its
  // sigmas does not make a drift.
  if (a.reduced_chi2 <= opt.vertical.max_reduced_chi2) {
    candidate("vertical with a lateral drift", test, "chosen");
    retell_3d("; a constant lateral drift explains it: solved as a vertical fall drifting sideways");
    out.tracked = std::move(t);
    out.lateral_drift = drift;
    return "";
  }
  candidate("vertical with a lateral drift", test, "rejected: the misfit is beyond the noise");
  return fmt::format("free 3-D model: a sphere drifting sideways at a constant velocity leaves {:.1f} um of path misfit "
                     "beyond the noise (reduced chi-square {:.1f})",
                     1e6 * a.misfit_m, a.reduced_chi2);
}

// The vertical model misfits, but lateral motion does not explain the misfit either (the 3-D
// solve wanders as no sphere moves, or misfits itself): an echo, crosstalk or drifting offsets are likelier, and
// the vertical model, which holds x and y, is the better of the two (on the bench's effects:
// heights 3-5 times closer, docs/processing.md). Its misfit goes into the sigmas
// (process/uncertainty).
void Decider::keep_vertical(std::optional<Tracked>& joint_paths, const std::string& why) {
  retell_3d("");
  candidate("free 3-D", "its lateral positions against a smooth path", "rejected: " + why.substr(why.find(':') + 2));
  vertical = true;
  if (drift_paths) {
    res.iq = drift_iq, res.vertical_misfit_m = drift_misfit_m, res.vertical_reduced_chi2 = drift_chi2;
    out.tracked = std::move(*drift_paths);
  } else {
    res.iq = *vertical_iq;
    if (joint_paths) out.tracked = std::move(*joint_paths);
    locate_paths(out.tracked, info, true, opt, lap);
  }
  out.implausible = implausible(out.tracked, info.scene);
  res.diagnostics.push_back(fmt::format(
      "lateral motion does not explain the vertical model's misfit either (the 3-D solve {}: an echo, crosstalk, "
      "drifting DC offsets or an IQ correction in error are likelier): kept the vertical model{}, its {:.1f} um of path "
      "misfit carried in the sigmas",
      why.find("wander") != std::string::npos   ? "wanders as no falling sphere moves"
      : why.find("drifting") != std::string::npos ? "drifts as no falling sphere does"
                                                  : "misfits as well",
      drift_paths ? " with drifting DC offsets" : "", 1e6 * res.vertical_misfit_m));
  candidate("vertical (misfit unexplained by lateral motion)", "plausibility of the trajectory",
            out.implausible.empty() ? "chosen" : "rejected: " + out.implausible);
}

}  // namespace

std::string lateral_wander(const Trajectory& tr, double t0, double t1, double contact_z_m, const Eigen::Matrix3d& cov,
                           double gain) {
  std::vector<std::size_t> in;
  for (std::size_t n = 0; n < tr.size() && tr.time_s[n] < t1; ++n) {
    if (tr.position_m[n].z() <= contact_z_m) break;  // the bed's grains may push it sideways: the flight only
    if (tr.time_s[n] > t0) in.push_back(n);
  }
  if (in.size() < 10) return "";
  const double tc = 0.5 * (tr.time_s[in.front()] + tr.time_s[in.back()]);
  const double ts = std::max(0.5 * (tr.time_s[in.back()] - tr.time_s[in.front()]), 1e-9);  // scaled time: a conditioned basis
  Eigen::MatrixXd A(Eigen::Index(in.size()), 2);
  for (Eigen::Index j = 0; j < A.rows(); ++j) A.row(j) << 1.0, (tr.time_s[in[std::size_t(j)]] - tc) / ts;
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  double wander[2], sigma[2];
  for (int i = 0; i < 2; ++i) {
    Eigen::VectorXd y(A.rows());
    for (Eigen::Index j = 0; j < A.rows(); ++j) y[j] = tr.position_m[in[std::size_t(j)]][i];
    const Eigen::VectorXd e = y - A * qr.solve(y);
    wander[i] = std::sqrt(e.squaredNorm() / double(e.size()));
    sigma[i] = std::sqrt(std::max(0.0, cov(i, i))) * gain;
  }
  const double ratio = std::max(wander[0] / sigma[0], wander[1] / sigma[1]);
  if (!(ratio > kMaxWander) || std::max(wander[0], wander[1]) < kMinWander_m) return "";
  return fmt::format(
      "free 3-D model: its lateral positions wander around a smooth path by {:.3f} mm in x and {:.3f} mm in y "
      "({:.0f} times the solve's own noise): no falling sphere moves so; an echo, crosstalk, drifting DC offsets or an "
      "IQ correction in error are likelier than lateral motion, and the heights may be off by as much",
      1e3 * wander[0], 1e3 * wander[1], ratio);
}

std::string implausible(const Tracked& t, const Scene& sc) {
  const std::size_t N = t.traj.size();
  if (t.locate.not_converged > N / 100)  // a few slow samples are noise; many mean the model does not hold
    return fmt::format("locate did not converge on {:.1f} % of the samples", 100.0 * t.locate.not_converged / N);
  const double margin = 0.02;  // metres beyond the container that noise or drift cannot explain
  const double rmax = std::max(sc.bed_radius_m, sc.initial_position_m.head<2>().norm()) + margin;
  for (std::size_t n = 0; n < N; ++n) {
    const Vec3& p = t.traj.position_m[n];
    if (p.z() > sc.initial_position_m.z() + margin || p.z() < sc.bed_surface_z_m - sc.bed_depth_m - margin ||
        p.head<2>().norm() > rmax)
      return fmt::format("the trajectory leaves the container at t = {:.4f} s ({:.3f}, {:.3f}, {:.3f}) m",
                         t.traj.time_s[n], p.x(), p.y(), p.z());
  }
  return "";
}

ModelDecision decide_motion_model(RecordingReader& rd, const RecordingInfo& info, const BlockMeans& bm,
                                  const MotionDetection& det, bool short_arcs, const ModelRequest& rq,
                                  const ProcessOptions& opt, const ProcessOptions& stream_opt, ProcessResult& res,
                                  Laps& lap) {
  Decider d{rd, info, bm, det, rq, opt, stream_opt, res, lap, wavelength_m(info.carrier_frequency_hz, info.scene),
            false, false, std::nullopt, {}};
  d.joint = wants_joint_fit(rq, opt, short_arcs, res.iq);
  if (d.joint) {
    d.joint_fit();
  } else if (rq.motion != Motion::Free && !rq.planar && !rq.drifting) {
    d.vertical = true;  // judged below by what the z-only solve leaves unexplained
    d.vertical_iq = res.iq;
  }
  d.out.snr = per_sample_snr(res.iq, det, bm.block);
  // The free solve may prove implausible: then z alone with the joint fit's corrections, whose
  // paths the same pass gives.
  const bool may_fall_back = d.joint && d.vertical_iq && !d.vertical && rq.motion == Motion::Auto;
  std::vector<std::vector<ReceiverCorrection>> sets = {res.iq};
  if (may_fall_back) sets.push_back(*d.vertical_iq);
  std::vector<Tracked> paths = stream_paths(rd, info, sets, res.motion, stream_opt, lap);
  d.out.tracked = std::move(paths[0]);
  std::optional<Tracked> joint_paths;
  if (may_fall_back) joint_paths = std::move(paths[1]);
  locate_paths(d.out.tracked, info, d.vertical, opt, lap);
  if (d.vertical) d.repair_slips();
  if (d.vertical && !d.joint && rq.motion == Motion::Auto) d.judge_z_only();
  if (rq.planar) d.judge_plane();
  d.out.implausible = implausible(d.out.tracked, info.scene);
  if (!d.out.implausible.empty() && !d.vertical && d.vertical_iq && rq.motion == Motion::Auto)
    d.fall_back_to_vertical(joint_paths);
  else if (!d.vertical && d.vertical_iq && rq.motion == Motion::Auto && !rq.drifting) {
    std::string why = d.wander();
    if (why.empty()) why = d.free_misfit();
    if (why.empty()) why = d.drift_misfit();
    if (!why.empty()) d.keep_vertical(joint_paths, why);
  }
  d.out.vertical = d.vertical;
  return std::move(d.out);
}

}  // namespace radar
