// OnlineTracker (online_tracker.h): the IQ fit of a drop's held samples, by pass 1's own
// fit_receivers, tried until the arcs are long enough; the rest's noise and stillness.
#include <fmt/format.h>

#include <cassert>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/iq/ellipse_fit.h"
#include "libradar/process/online_tracker.h"

namespace radar {

void OnlineTracker::try_fit(bool last, OnlineOutput& out) {
  const bool final_attempt = last || n_ >= start_ + std::uint64_t(std::llround(opt_.max_fit_wait_s * fs_));
  std::string why;
  Fit f = fit(false, final_attempt, why);  // the ideal fallback (accepting short arcs) comes last
  if (f == Fit::Wait && final_attempt && po_.ideal_fallback) {
    f = fit(true, true, why);
    if (f == Fit::Ok) {
      drop_.message += std::string(drop_.message.empty() ? "" : "; ") + "arcs too short: an ideal receiver (gain 1, skew 0) assumed";
      drop_.iq_fit = "ideal";
    }
  }
  if (f == Fit::Ok) {
    if (drop_.iq_fit.empty()) drop_.iq_fit = "own";
    return start_tracking(out);
  }
  if (f == Fit::Wait && !final_attempt) {
    next_fit_ = n_ + std::uint64_t(std::llround(opt_.fit_retry_s * fs_));
    message_ = "moving, waiting for arc: " + why;
    return;
  }
  untracked(why);
}

bool OnlineTracker::reuse_previous_fit(std::string& why) {
  if (prev_iq_.size() != R_) return false;
  const std::size_t nr = std::size_t(ref_end_ - b0_);
  std::vector<OnlineReceiver> snap(snap_);
  for (std::size_t k = 0; k < R_; ++k) {
    const ReceiverCorrection& c = prev_iq_[k];
    double mi = 0, mq = 0;
    for (std::size_t j = 0; j < nr; ++j) mi += ring_at(b0_ + j)[2 * k], mq += ring_at(b0_ + j)[2 * k + 1];
    const double r = std::abs(IqCorrector(c)(mi / double(nr), mq / double(nr)));
    const double q_scale = 1 / (c.gain * std::cos(c.skew_rad));  // the corrected Q's noise per raw Q's
    const double sigma = std::sqrt(noise_var_[k] / double(nr) * std::max(1.0, q_scale * q_scale) +
                                   c.dc_i_sigma_v * c.dc_i_sigma_v + c.dc_q_sigma_v * c.dc_q_sigma_v);
    if (!(std::abs(r - c.amplitude_v) <= opt_.reuse_fit_sigmas * sigma)) {
      why = fmt::format("receiver {}: the rest point is {:.3g} V off the previous corrected circle (radius {:.4g} V), "
                        "beyond {:g} sigma = {:.3g} V: the offsets drifted; waiting for this drop's own fit",
                        k, r - c.amplitude_v, c.amplitude_v, opt_.reuse_fit_sigmas, opt_.reuse_fit_sigmas * sigma);
      return false;
    }
    OnlineReceiver& s = snap[k];
    s.fitted = true;
    s.fit_residual = c.amplitude_v > 0 ? c.residual_rms_v / c.amplitude_v : 0.0;
    s.arc_turns = c.arc_turns;
    s.snr_db = 10 * std::log10(c.amplitude_v * c.amplitude_v / (2 * noise_var_[k]));
    if (s.snr_db < opt_.min_snr_db) {
      why = fmt::format("receiver {}: SNR {:.1f} dB at rest, below min_snr_db {:g} dB", k, s.snr_db, opt_.min_snr_db);
      return false;
    }
  }
  snap_ = snap;
  return true;
}

OnlineTracker::RestNoise OnlineTracker::rest_noise(std::size_t k) {
  // The spread of the held rest, and the noise from the differences of consecutive samples
  // (var(x[n] - x[n-1]) = 2 sigma^2), which a slow motion leaves alone: the phasor moves by
  // ~1e-3 rad per sample at 0.5 m/s where the noise is ~1e-2 rad at 33 dB.
  const std::size_t nr = std::size_t(ref_end_ - b0_);
  double var = 0, noise = 0;
  for (int c = 0; c < 2; ++c) {
    double s = 0, s2 = 0, d2 = 0, prev = ring_at(b0_)[2 * k + c];
    for (std::size_t j = 0; j < nr; ++j) {
      const double x = ring_at(b0_ + j)[2 * k + c];
      s += x, s2 += x * x, d2 += (x - prev) * (x - prev), prev = x;
    }
    var += (s2 - s * s / double(nr)) / double(nr - 1) / 2;
    noise += d2 / (2 * double(nr - 1)) / 2;
  }
  return {var, std::max(noise, 1e-300)};
}

BlockMeans OnlineTracker::held_means(MotionDetection& det) {
  assert(n_ - b0_ <= ring_len_);
  BlockMeans bm;
  bm.block = fine_, bm.first = std::size_t(b0_);
  const std::size_t nb = std::size_t(n_ - b0_) / fine_;
  bm.means.assign(nb * C_, 0.0);
  for (std::size_t b = 0; b < nb; ++b) {
    for (std::size_t j = 0; j < fine_; ++j) {
      const double* s = ring_at(b0_ + b * fine_ + j);
      for (std::size_t c = 0; c < C_; ++c) bm.means[b * C_ + c] += s[c];
    }
    for (std::size_t c = 0; c < C_; ++c) bm.means[b * C_ + c] /= double(fine_);
  }
  det.found = true;
  det.start_block = std::size_t(start_ - b0_) / fine_;
  det.stop_block = nb;
  det.reference_blocks = std::size_t(ref_end_ - b0_) / fine_;
  return bm;
}

std::string OnlineTracker::short_arc(const std::vector<ReceiverCorrection>& iq) const {
  for (std::size_t k = 0; k < R_; ++k)
    if (!(po_.receiver_constants.size() && po_.receiver_constants[k]) && iq[k].arc_turns < opt_.min_fit_turns)
      return fmt::format("receiver {}: {:.2f} of {:.2f} turns", k, iq[k].arc_turns, opt_.min_fit_turns);
  return "";
}

OnlineTracker::Fit OnlineTracker::fit(bool fallback, bool accept_short, std::string& why) {
  MotionDetection det;  // pass 1 on the held samples: their block means, the start, the rest reference
  const BlockMeans bm = held_means(det);
  ProcessOptions po = po_;
  po.ideal_fallback = fallback;
  po.iq.dc_drift_degree = 0;  // the live corrector holds the offsets constant: a fitted drift would not be applied
  std::vector<std::string> notes;
  auto fits = [&](const ProcessOptions& o, std::vector<ReceiverCorrection>& iq) {
    try {
      iq = fit_receivers(bm, R_, det, double(fine_) / fs_, o, "stream", notes);
    } catch (const ProcessingError& e) {
      why = e.what();
      return false;
    }
    if (!accept_short) why = short_arc(iq);
    return why.empty();
  };
  // The arcs first by the algebraic fit alone (a tenth of the geometric fit's time): most
  // attempts find them short.
  ProcessOptions algebraic = po;
  algebraic.iq.geometric = false;
  std::vector<ReceiverCorrection> first;
  if (!accept_short && !fits(algebraic, first)) return Fit::Wait;
  notes.clear();
  if (!fits(po, iq_)) return Fit::Wait;
  for (std::size_t k = 0; k < R_; ++k) {
    OnlineReceiver& r = snap_[k];
    r.fitted = true;
    r.fit_residual = iq_[k].amplitude_v > 0 ? iq_[k].residual_rms_v / iq_[k].amplitude_v : 0.0;
    r.arc_turns = iq_[k].arc_turns;
    r.snr_db = 10 * std::log10(iq_[k].amplitude_v * iq_[k].amplitude_v / (2 * noise_var_[k]));
    if (r.snr_db < opt_.min_snr_db) {
      why = fmt::format("receiver {}: SNR {:.1f} dB at rest, below min_snr_db {:g} dB: cycle slips would corrupt the path",
                        k, r.snr_db, opt_.min_snr_db);
      return Fit::Fail;
    }
  }
  for (auto& n : notes) drop_.message += (drop_.message.empty() ? "" : "; ") + n;
  return Fit::Ok;
}

}  // namespace radar
