#include "libradar/iq/motion_trigger.h"

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar {

void MotionTriggerOptions::validate() const {
  require(window_s >= 1e-4 && window_s <= 0.1, "trigger.window_s", window_s, "in [1e-4, 0.1] s");
  require(threshold_sigma >= 3 && threshold_sigma <= 1000, "trigger.threshold_sigma", threshold_sigma, "in [3, 1000]");
  require(min_motion_s >= 0 && min_motion_s <= 10, "trigger.min_motion_s", min_motion_s, "in [0, 10] s");
  require(rest_s >= window_s && rest_s <= 60, "trigger.rest_s", rest_s, "in [window_s, 60] s");
  require(learn_s >= window_s && learn_s <= 10, "trigger.learn_s", learn_s, "in [window_s, 10] s");
}

MotionTrigger::MotionTrigger(const MotionTriggerOptions& opt, std::size_t num_receivers, double sample_rate_hz)
    : opt_(opt), R_(num_receivers) {
  opt_.validate();
  require(num_receivers >= 1, "trigger receivers", double(num_receivers), ">= 1");
  window_ = std::max<std::size_t>(2, std::llround(opt_.window_s * sample_rate_hz));
  const double window_s = window_ / sample_rate_hz;
  min_motion_windows_ = std::max<std::size_t>(1, std::llround(opt_.min_motion_s / window_s));
  rest_windows_ = std::max<std::size_t>(1, std::llround(opt_.rest_s / window_s));
  learn_windows_ = std::max<std::size_t>(2, std::llround(opt_.learn_s / window_s));
  for (auto* v : {&sum_, &sum_sq_, &prev_mean_, &noise_var_}) v->assign(R_ * 2, 0.0);
}

void MotionTrigger::process(const double* volts, std::size_t count, std::vector<TriggerEvent>& events) {
  for (std::size_t j = 0; j < count; ++j) {
    const double* s = volts + j * R_ * 2;
    for (std::size_t c = 0; c < R_ * 2; ++c) {
      sum_[c] += s[c];
      sum_sq_[c] += s[c] * s[c];
    }
    ++index_;
    if (++filled_ == window_) close_window(events);
  }
}

void MotionTrigger::close_window(std::vector<TriggerEvent>& events) {
  const double n = double(window_);
  const bool learning = windows_++ < learn_windows_;
  // The change of each component's mean from the previous window, squared, in units of its
  // variance (2 sigma^2 / n for the difference of two means of n samples); the largest counts.
  double change2 = 0;
  for (std::size_t c = 0; c < R_ * 2; ++c) {
    const double mean = sum_[c] / n, d = mean - prev_mean_[c];
    if (have_prev_ && !learning) change2 = std::max(change2, d * d * n / (2 * noise_var_[c]));
    prev_mean_[c] = mean;
  }
  const bool moving = !learning && change2 > opt_.threshold_sigma * opt_.threshold_sigma;
  if (!moving && !in_event_) {
    // The noise is the within-window variance of still windows, averaged (over the last
    // ~1000 windows once there are that many): motion would inflate it.
    const double w = 1.0 / double(std::min<std::size_t>(++noise_windows_, 1000));
    for (std::size_t c = 0; c < R_ * 2; ++c) {
      const double mean = sum_[c] / n;
      const double var = std::max((sum_sq_[c] - n * mean * mean) / (n - 1), 1e-30);
      noise_var_[c] += w * (var - noise_var_[c]);
    }
  }
  std::fill(sum_.begin(), sum_.end(), 0.0);
  std::fill(sum_sq_.begin(), sum_sq_.end(), 0.0);
  filled_ = 0;
  have_prev_ = true;
  const std::uint64_t window_start = index_ - window_;
  if (moving) {
    if (moving_run_++ == 0) run_start_ = window_start;
    rest_run_ = 0;
    last_moving_end_ = index_;
    if (!in_event_ && moving_run_ >= min_motion_windows_) {
      in_event_ = true;
      events.push_back({TriggerEvent::Kind::Start, run_start_});
    }
  } else {
    moving_run_ = 0;
    if (in_event_ && ++rest_run_ >= rest_windows_) {
      in_event_ = false;
      rest_run_ = 0;
      events.push_back({TriggerEvent::Kind::Stop, last_moving_end_});
    }
  }
}

}  // namespace radar
