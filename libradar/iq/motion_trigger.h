#pragma once
// The recorder's motion trigger, on the stream: a sphere at rest holds each receiver's I/Q at
// one point; when the mean over a short window moves from one window to the next by more
// than its noise allows, something moves. Motion that lasts starts an event; rest that lasts
// ends it. Pure block processing: any split of the stream into blocks gives the same events.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace radar {

struct MotionTriggerOptions {
  double window_s = 1e-3;        // window of the I/Q means, [1e-4, 0.1] s
  double threshold_sigma = 8.0;  // change between windows that counts as motion, in its noise sigmas, [3, 1000]
  double min_motion_s = 0.02;    // motion must last this long to start an event (a step or a knock does not), [0, 10] s
  double rest_s = 0.2;           // rest this long ends an event, [window_s, 60] s
  double learn_s = 0.05;         // rest at the start the noise is learnt from before anything triggers, [window_s, 10] s
  void validate() const;         // ConfigError naming the bad field
};

struct TriggerEvent {
  enum class Kind { Start, Stop } kind;
  std::uint64_t index;  // Start: first sample of the first moving window; Stop: one past the last moving window
};

class MotionTrigger {
 public:
  MotionTrigger(const MotionTriggerOptions& opt, std::size_t num_receivers, double sample_rate_hz);
  // volts [count, R, 2] (RecordingReader layout), the samples following the previous call's.
  // Appends what happened to `events` (no allocation once the vectors have grown).
  void process(const double* volts, std::size_t count, std::vector<TriggerEvent>& events);
  bool in_event() const { return in_event_; }
  std::uint64_t samples_seen() const { return index_; }

 private:
  void close_window(std::vector<TriggerEvent>& events);
  MotionTriggerOptions opt_;
  std::size_t R_, window_, min_motion_windows_, rest_windows_, learn_windows_;
  std::uint64_t index_ = 0, windows_ = 0;
  std::size_t filled_ = 0;
  std::vector<double> sum_, sum_sq_, prev_mean_, noise_var_;  // [R * 2]
  std::size_t noise_windows_ = 0;
  bool have_prev_ = false, in_event_ = false;
  std::size_t moving_run_ = 0, rest_run_ = 0;
  std::uint64_t run_start_ = 0, last_moving_end_ = 0;
};

}  // namespace radar
