#include "libradar/process/online_tracker.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/fit/impact_fit.h"

namespace radar {

void OnlineTrackerOptions::validate() const {
  process.validate();
  require(!process.batch, "process.batch", 1, "false: the batch solve needs the whole recording");
  require(!process.rts, "process.rts", 1, "false: the RTS smoother runs backwards over the whole drop");
  require(!process.doppler, "process.doppler", 1, "false: Doppler unwrapping works on whole pieces");
  require(process.iq_decimation == 1, "process.iq_decimation", double(process.iq_decimation), "1 online");
  require(process.lateral_drift != ProcessOptions::Declared::Yes, "process.lateral_drift", 1, "not Yes online");
  require(process.estimate_bed_index != ProcessOptions::Declared::Yes, "process.estimate_bed_index", 1, "not Yes online");
  trigger.validate();
  require(lead_s >= 0.002 && lead_s <= 1, "lead_s", lead_s, "in [0.002, 1] s");
  require(reference_s >= 0.001 && reference_s <= lead_s / 2, "reference_s", reference_s, "in [0.001, lead_s / 2] s");
  require(fit_after_s >= 0 && fit_after_s <= 1, "fit_after_s", fit_after_s, "in [0, 1] s");
  require(fit_retry_s >= 1e-3 && fit_retry_s <= 1, "fit_retry_s", fit_retry_s, "in [1e-3, 1] s");
  require(max_fit_wait_s >= fit_after_s && max_fit_wait_s <= 2, "max_fit_wait_s", max_fit_wait_s, "in [fit_after_s, 2] s");
  require(min_fit_turns >= process.iq.min_arc_turns && min_fit_turns <= 5, "min_fit_turns", min_fit_turns,
          "in [process.iq.min_arc_turns, 5] turns");
  require(reuse_fit_sigmas >= 1 && reuse_fit_sigmas <= 100, "reuse_fit_sigmas", reuse_fit_sigmas, "in [1, 100] sigma");
  require(min_snr_db >= -20 && min_snr_db <= 60, "min_snr_db", min_snr_db, "in [-20, 60] dB");
  require(speed_window_s >= 1e-4 && speed_window_s <= 0.1, "speed_window_s", speed_window_s, "in [1e-4, 0.1] s");
  require(max_drop_s >= 0.1 && max_drop_s <= 3600, "max_drop_s", max_drop_s, "in [0.1, 3600] s");
}

const char* to_string(OnlineState s) {
  switch (s) {
    case OnlineState::Learning: return "learning";
    case OnlineState::AtRest: return "at rest";
    case OnlineState::Buffering: return "moving, buffering";
    case OnlineState::Tracking: return "tracking";
    case OnlineState::Untracked: return "moving, not tracked";
    case OnlineState::Ended: return "ended";
  }
  return "?";
}

OnlineTracker::OnlineTracker(const OnlineTrackerOptions& opt, const RecordingInfo& info, std::uint64_t first_index)
    : opt_(opt), po_(opt.process), info_(effective_info(info, opt.process, "stream")), R_(info.num_receivers()),
      C_(2 * R_), fs_(info.sample_rate_hz) {
  opt_.validate();
  if (R_ < 3) throw ConfigError(fmt::format("stream: {} receiver(s): locating in 3-D needs at least 3", R_));
  po_.num_threads = 1;  // pure: the receivers' fits one after another
  if (po_.receiver_constants.empty() && po_.scene_receiver_constants) po_.receiver_constants = info_.scene.receiver_constants;
  if (!po_.receiver_constants.empty() && po_.receiver_constants.size() != R_)
    throw ConfigError(fmt::format("receiver_constants: {} given for {} receivers", po_.receiver_constants.size(), R_));
  if (!opt_.initial_iq.empty() && opt_.initial_iq.size() != R_)
    throw ConfigError(fmt::format("initial_iq: IQ corrections of {} receivers for a stream of {}", opt_.initial_iq.size(), R_));
  using Motion = ProcessOptions::Motion;
  Motion m = po_.motion_model;
  if (m == Motion::Scene)
    m = info_.scene.motion_model == "planar" ? Motion::Planar : info_.scene.motion_model == "free" ? Motion::Free : Motion::Vertical;
  locate_opt_ = po_.locate;
  vertical_ = m == Motion::Vertical || m == Motion::Auto;
  locate_opt_.vertical = vertical_;
  if (m == Motion::Planar) {
    if (locate_opt_.mode != LocateOptions::Mode::Fast)
      throw ConfigError("motion_model planar: solved per sample by Gauss-Newton only (locate.mode fast)");
    const double deg = std::isfinite(po_.plane_azimuth_deg) ? po_.plane_azimuth_deg : info_.scene.plane_azimuth_deg;
    locate_opt_.plane_azimuth_rad = deg * M_PI / 180;
  }
  model_ = vertical_ ? "vertical" : m == Motion::Planar ? "planar" : "free";
  lambda_ = wavelength_m(info_.carrier_frequency_hz, info_.scene);
  bed_ = BedModel::from_scene(info_.scene);
  locator_.emplace(info_.geometry, bed_, locate_opt_);
  // The trigger's own window and learning span (motion_trigger.cpp): events come at window ends.
  window_ = std::max<std::size_t>(2, std::llround(opt_.trigger.window_s * fs_));
  learn_ = std::max<std::size_t>(2, std::llround(opt_.trigger.learn_s / (window_ / fs_))) * window_;
  D_ = po_.decimation(fs_);
  half_ = std::size_t(std::lround(po_.smoothing.window_s * fs_ / 2));
  fine_ = std::max<std::size_t>(1, std::size_t(std::lround(po_.block_s * fs_)));
  chunk_ = window_;
  // The ring holds the lead, the longest wait for the fit (or for the trigger's start), and the
  // rest that ends a drop still buffering, with a few windows to spare.
  const double held_s = opt_.lead_s + std::max(opt_.max_fit_wait_s, opt_.trigger.min_motion_s) + opt_.trigger.rest_s;
  ring_len_ = std::size_t(std::ceil(held_s * fs_)) + 3 * window_ + D_ + fine_;
  ring_.assign(ring_len_ * C_, 0.0);
  phases_.assign(ring_len_ * R_, 0.0);
  dstride_ = (chunk_ + half_) / D_ + 4;
  dec_.assign(dstride_ * R_, 0.0);
  paths_.assign(dstride_ * R_, 0.0);
  located_.assign(dstride_, Vec3::Zero());
  flat_.assign(chunk_ * C_, 0.0);
  z_.assign(chunk_, {});
  speed_lag_ = std::max<std::size_t>(1, std::size_t(std::lround(opt_.speed_window_s * fs_ / double(D_))));
  recent_.assign(speed_lag_ + 1, Vec3::Zero());
  for (std::size_t k = 0; k < R_; ++k)
    rx_.push_back({IqCorrector{}, PhaseTracker(po_.phase), DecimatingSmoother(half_, po_.smoothing.degree, D_, chunk_),
                   bistatic_path(info_.scene.initial_position_m, info_.geometry.tx, info_.geometry.rx[k], bed_), 0.0});
  snap_.assign(R_, OnlineReceiver{});
  level_sum_.assign(R_, 0.0);
  amp_sum_.assign(R_, 0.0);
  noise_var_.assign(R_, 1.0);
  reset(first_index);
}

void OnlineTracker::reset(std::uint64_t first_index) {  // a drop in progress is abandoned
  trigger_.emplace(opt_.trigger, R_, fs_);
  first_index_ = first_index;
  n_ = prev_end_ = 0;
  prev_iq_ = opt_.initial_iq, prev_own_ = false;  // the stream is forgotten, and with it the previous drop's fit
  state_ = OnlineState::Learning;
  message_ = "learning the noise at rest";
  have_p_ = false;
  for (auto& s : snap_) s = OnlineReceiver{};
}

double* OnlineTracker::ring_at(std::uint64_t n) { return &ring_[(n % ring_len_) * C_]; }

void OnlineTracker::process(const double* volts, std::size_t count, OnlineOutput& out) {
  out.positions.clear();
  out.paths_m.clear();
  out.finished.clear();
  std::fill(level_sum_.begin(), level_sum_.end(), 0.0);
  std::fill(amp_sum_.begin(), amp_sum_.end(), 0.0);
  amp_n_ = 0;
  // In pieces that end where the trigger's windows end: events, fits and the drop's end then
  // fall on the same samples whatever the caller's blocks.
  for (std::size_t done = 0; done < count;) {
    const std::size_t m = std::min(count - done, window_ - std::size_t(n_ % window_));
    step(volts + done * C_, m, out);
    done += m;
  }
  report(count, out);
}

void OnlineTracker::finish(OnlineOutput& out) {
  out.positions.clear();
  out.paths_m.clear();
  out.finished.clear();
  if (state_ == OnlineState::Buffering || state_ == OnlineState::Tracking || state_ == OnlineState::Untracked)
    end_drop(n_, "the stream ended during the drop", out);
  report(0, out);
}

void OnlineTracker::report(std::size_t count, OnlineOutput& out) {
  out.delay_samples = 0;
  for (const auto& p : out.positions) {
    const std::size_t d = std::size_t(first_index_ + n_ - p.index);
    out.delay_samples = std::max(out.delay_samples, d);
    max_delay_ = std::max(max_delay_, d);
    if (!p.buffered) max_tracking_delay_ = std::max(max_tracking_delay_, d);
  }
  for (std::size_t k = 0; k < R_; ++k) {
    if (count) snap_[k].level_v = std::sqrt(level_sum_[k] / double(count));
    snap_[k].amplitude_v = amp_n_ ? std::sqrt(amp_sum_[k] / double(amp_n_)) : 0.0;
  }
  out.receivers = snap_;
  out.state = state_;
  out.drops = drops_;
  out.samples = first_index_ + n_;
  out.have_position = have_p_;
  out.position_m = last_p_;
  out.speed_mps = speed_;
  out.max_delay_samples = max_delay_;
  out.max_tracking_delay_samples = max_tracking_delay_;
  out.message = message_;
}

void OnlineTracker::step(const double* v, std::size_t m, OnlineOutput& out) {
  double finite = 0;  // a non-finite sample makes it non-finite
  for (std::size_t j = 0; j < m; ++j) {
    std::memcpy(ring_at(n_ + j), v + j * C_, C_ * sizeof(double));
    for (std::size_t k = 0; k < R_; ++k) {
      const double e = v[j * C_ + 2 * k] * v[j * C_ + 2 * k] + v[j * C_ + 2 * k + 1] * v[j * C_ + 2 * k + 1];
      level_sum_[k] += e, finite += e;
    }
  }
  if (!std::isfinite(finite))
    for (std::size_t i = 0; i < m * C_; ++i)
      if (!std::isfinite(v[i]))
        throw DataError("stream", fmt::format("sample {} receiver {}: not a finite number", first_index_ + n_ + i / C_,
                                              (i % C_) / 2));
  events_.clear();
  trigger_->process(v, m, events_);
  if (state_ == OnlineState::Tracking) {
    unwrap(v, m, true, 0);
    smooth_and_emit(0, m, false, out);
  }
  n_ += m;
  if (state_ == OnlineState::Learning && n_ >= learn_) {
    state_ = OnlineState::AtRest;
    message_ = "at rest: armed, nothing moves beyond the noise";
  }
  for (const TriggerEvent& e : events_) {
    if (e.kind == TriggerEvent::Kind::Start)
      on_start(e.index, out);
    else if (state_ != OnlineState::AtRest && state_ != OnlineState::Ended && state_ != OnlineState::Learning)
      end_drop(e.index, "", out);
  }
  if (state_ == OnlineState::Buffering && n_ % window_ == 0 && n_ >= next_fit_) try_fit(false, out);
}

void OnlineTracker::on_start(std::uint64_t start, OnlineOutput& out) {
  ++drops_;
  drop_ = OnlineDrop{};
  drop_.trajectory.time_s.reserve(std::size_t(std::min(opt_.max_drop_s, 1.0) * fs_ / double(D_)));
  drop_.number = drops_;
  drop_.start_index = first_index_ + start;
  drop_locate_res2_ = 0;
  start_ = start;
  const auto lead = std::uint64_t(std::llround(opt_.lead_s * fs_));
  const std::uint64_t oldest = n_ > ring_len_ - 2 * window_ ? n_ - (ring_len_ - 2 * window_) : 0;
  b0_ = std::max({start > lead ? start - lead : 0, oldest, prev_end_});
  b0_ = (b0_ + D_ - 1) / D_ * D_;  // the offline output grid: samples 0, D, 2D, ...
  const auto reference = std::uint64_t(std::llround(opt_.reference_s * fs_));
  ref_end_ = b0_ + std::min(reference, (std::max(start, b0_) - b0_) / 2);
  next_fit_ = start + std::uint64_t(std::llround(opt_.fit_after_s * fs_));
  state_ = OnlineState::Buffering;
  message_ = "moving: holding the samples for the IQ fit";
  if (ref_end_ < b0_ + window_)
    return untracked(fmt::format("only {:.1f} ms of rest before the motion (the rest reference needs {:.1f})",
                                 1e3 * double(ref_end_ - std::min(ref_end_, b0_)) / fs_, 1e3 * double(window_) / fs_));
  // At low SNR the trigger sees a fall late, when it already moves fast: the held "rest" may
  // then move, and no path can be anchored on it. At true rest its spread is the noise's,
  // within sqrt(2 / n) (0.5 % for 0.1 s): twice the noise is motion.
  for (std::size_t k = 0; k < R_; ++k) {
    const RestNoise rn = rest_noise(k);
    noise_var_[k] = rn.noise_var;
    if (rn.spread_var > kMaxRestSpread * rn.noise_var)
      return untracked(fmt::format(
          "receiver {}: the rest before the trigger's start moves ({:.1f} x the noise's variance): the motion began "
          "before the trigger saw it (low SNR?), there is no rest to anchor the path on",
          k, rn.spread_var / rn.noise_var));
  }
  if (!opt_.reuse_fit || prev_iq_.empty()) return;
  std::string why;
  if (!reuse_previous_fit(why)) {
    drop_.message = std::string(prev_own_ ? "previous drop's IQ fit" : "the given IQ corrections") + " not reused: " + why;
    return;
  }
  iq_ = prev_iq_;
  drop_.iq_fit = prev_own_ ? "previous drop's" : "given";
  start_tracking(out);  // the held samples now, in the call that saw the start
}

void OnlineTracker::untracked(const std::string& why) {
  state_ = OnlineState::Untracked;
  message_ = fmt::format("drop {} not tracked: {}", drops_, why);
  drop_.message = why;
}

void OnlineTracker::start_tracking(OnlineOutput& out) {
  state_ = OnlineState::Tracking;
  message_ = fmt::format("tracking drop {} ({} IQ fit)", drops_, drop_.iq_fit);
  drop_.iq = iq_;
  warm_ = info_.scene.initial_position_m;
  emitted_ = 0;
  for (std::size_t k = 0; k < R_; ++k) {
    rx_[k].correct = IqCorrector(iq_[k]);
    rx_[k].phase.reset();
    rx_[k].smooth.reset();
  }
  // The held samples: unwrapped first, so that the rest reference (their mean phase over the
  // rest, as pass 2 takes it) is known before any path; then smoothed and located.
  const std::size_t L = std::size_t(n_ - b0_), nr = std::size_t(ref_end_ - b0_);
  for (std::size_t i = 0; i < L; i += chunk_) {
    const std::size_t m = std::min(chunk_, L - i);
    for (std::size_t j = 0; j < m; ++j) std::memcpy(&flat_[j * C_], ring_at(b0_ + i + j), C_ * sizeof(double));
    unwrap(flat_.data(), m, false, i);
  }
  for (std::size_t k = 0; k < R_; ++k) {
    double sum = 0;
    for (std::size_t j = 0; j < nr; ++j) sum += phases_[k * ring_len_ + j];
    rx_[k].ref = sum / double(nr);
  }
  for (std::size_t i = 0; i < L; i += chunk_) smooth_and_emit(i, std::min(chunk_, L - i), true, out);
}

void OnlineTracker::unwrap(const double* v, std::size_t m, bool live, std::size_t at) {
  for (std::size_t k = 0; k < R_; ++k) {
    Receiver& r = rx_[k];
    for (std::size_t j = 0; j < m; ++j) z_[j] = r.correct(v[j * C_ + 2 * k], v[j * C_ + 2 * k + 1]);
    if (live)
      for (std::size_t j = 0; j < m; ++j) amp_sum_[k] += std::norm(z_[j]);
    r.phase.process(z_.data(), m, 1, &phases_[k * ring_len_ + at], 1);
  }
  if (live) amp_n_ += m;
}

void OnlineTracker::smooth_and_emit(std::size_t at, std::size_t m, bool buffered, OnlineOutput& out) {
  std::size_t count = 0;
  for (std::size_t k = 0; k < R_; ++k) count = rx_[k].smooth.process(&phases_[k * ring_len_ + at], m, 1, &dec_[k * dstride_]);
  emit(count, buffered, out);
}

void OnlineTracker::emit(std::size_t count, bool buffered, OnlineOutput& out) {
  if (count == 0) return;
  const double scale = lambda_ / (2 * M_PI);
  for (std::size_t j = 0; j < count; ++j)
    for (std::size_t k = 0; k < R_; ++k) paths_[j * R_ + k] = rx_[k].d0 + scale * (dec_[k * dstride_ + j] - rx_[k].ref);
  const LocateSummary s = locator_->locate_all(paths_.data(), count, warm_, located_.data());
  LocateSummary& d = drop_.locate;
  d.samples += s.samples, d.not_converged += s.not_converged, d.rank_deficient += s.rank_deficient;
  d.max_residual_m = std::max(d.max_residual_m, s.max_residual_m);
  drop_locate_res2_ += s.residual_rms_m * s.residual_rms_m * double(s.samples);
  d.residual_rms_m = std::sqrt(drop_locate_res2_ / double(d.samples));
  Trajectory& tr = drop_.trajectory;
  const auto keep = std::size_t(opt_.max_drop_s * fs_ / double(D_));
  for (std::size_t j = 0; j < count; ++j) {
    const std::uint64_t index = first_index_ + b0_ + (emitted_ + j) * D_;
    const double t = double(index) / fs_;
    out.positions.push_back({index, t, located_[j], buffered});
    out.paths_m.insert(out.paths_m.end(), &paths_[j * R_], &paths_[j * R_] + R_);
    if (tr.size() < keep) {
      tr.time_s.push_back(t);
      tr.position_m.push_back(located_[j]);
      tr.path_m.insert(tr.path_m.end(), &paths_[j * R_], &paths_[j * R_] + R_);
    }
    recent_[(emitted_ + j) % recent_.size()] = located_[j];
  }
  emitted_ += count;
  warm_ = last_p_ = located_[count - 1];
  have_p_ = true;
  const std::size_t lag = std::min(speed_lag_, emitted_ - 1);
  speed_ = lag ? (last_p_ - recent_[(emitted_ - 1 - lag) % recent_.size()]).norm() * fs_ / double(lag * D_) : 0.0;
  for (std::size_t k = 0; k < R_; ++k) snap_[k].path_change_m = paths_[(count - 1) * R_ + k] - rx_[k].d0;
}

void OnlineTracker::end_drop(std::uint64_t stop, const std::string& why, OnlineOutput& out) {
  if (state_ == OnlineState::Buffering) try_fit(true, out);  // a short drop: the last chance to fit
  drop_.stop_index = first_index_ + stop;
  if (state_ == OnlineState::Tracking) {
    std::size_t count = 0;
    for (std::size_t k = 0; k < R_; ++k) count = rx_[k].smooth.finish(&dec_[k * dstride_]);
    emit(count, false, out);
    Trajectory& tr = drop_.trajectory;
    const std::size_t M = tr.size();
    tr.velocity_mps.assign(M, Vec3::Zero());
    if (M >= 2) {  // as the offline pipeline: the smoothing window's derivative in output samples
      const SavitzkyGolay dsg(std::max<std::size_t>(half_ / D_, 2), po_.smoothing.degree, 1);
      for (int c = vertical_ ? 2 : 0; c < 3; ++c) dsg.apply(tr.position_m[0].data() + c, M, 3, tr.velocity_mps[0].data() + c, 3);
      for (auto& v : tr.velocity_mps) v *= fs_ / double(D_);
    }
    drop_.impact = fit_impact(tr, double(drop_.start_index) / fs_, info_.scene,
                              std::max<std::size_t>(1, (2 * half_ + 1) / D_), po_.impact);
    drop_.tracked = true;
    const std::string declared = declared_speed_warning(drop_.impact, info_.scene);
    if (!declared.empty()) drop_.message += (drop_.message.empty() ? "" : "; ") + declared;
    if (drop_.iq_fit == "own") prev_iq_ = drop_.iq, prev_own_ = true;  // reused ones stay; ideal receivers are no fit
    message_ = drop_.impact.found ? fmt::format("drop {} ended: impact {:.3f} m/s", drops_, drop_.impact.speed_mps)
                                  : fmt::format("drop {} ended: no impact", drops_);
  } else {
    message_ = fmt::format("drop {} ended, not tracked: {}", drops_, drop_.message);
  }
  if (!why.empty()) drop_.message += (drop_.message.empty() ? "" : "; ") + why;
  out.finished.push_back(std::move(drop_));
  drop_ = OnlineDrop{};
  state_ = OnlineState::Ended;
  prev_end_ = n_;
}

}  // namespace radar
