#pragma once
// Sources that need no hardware: the simulator as a device, and the replay of a recording.
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>

#include "daq/stream.h"
#include "libradar/sim/simulator.h"

namespace radar::daq {

// Waits until a sample's time has come, relative to the first call; stop() wakes it.
class Pacer {
 public:
  explicit Pacer(double sample_rate_hz) : rate_(sample_rate_hz) {}
  // Blocks until sample `index` is due (real time); false if stopped. No wait when unpaced.
  bool wait_for_sample(std::uint64_t index, bool paced);
  void stop();
  bool stopped() const;
  std::int64_t unix_ns(std::uint64_t index) const;  // the time sample `index` is taken

 private:
  double rate_;
  bool started_ = false, stopped_ = false;
  std::chrono::steady_clock::time_point t0_;
  std::int64_t unix0_ns_ = 0;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
};

struct SimSourceOptions {
  std::size_t block_samples = 2000;  // samples per block, [1, 1e6]: 10 ms at 200 kHz
  bool paced = true;                 // real time; false = as fast as the synthesis goes
  // Drops: on trigger() always; on a timer when drop_period_s > 0 (the first after first_drop_s).
  double drop_period_s = 0.0;        // [0, 3600] s; 0 = on trigger only; >= the scene's drop
  double first_drop_s = 1.0;         // [0, 3600] s after the start, when drop_period_s > 0
  // Rest in the bed after the scene's recording ends, before the sphere is put back: longer
  // than a recorder's rest_s, so that a triggered recording ends before the step. [0, 60] s.
  double rest_after_s = 1.0;
  // Rest at the release point after the sphere is put back, before a drop may start (a
  // trigger waits for it): what `radar process` learns the receivers from. [0, 60] s.
  double rest_before_s = 0.5;
  void validate() const;             // ConfigError naming the bad field
};

// The simulator as a device: the sphere rests at its release point until a drop is asked,
// falls into the bed exactly as `radar sim` simulates it (until the scene's duration_s), rests
// there rest_after_s (to the end of that block), and is put back at once, as by a magnet,
// between two blocks: the block after says so (Block::reset), so that a recorder ends a file
// before the step, and the next drop comes rest_before_s later at the soonest. The first drop
// of a source whose timer fires at release_time_s reproduces `radar sim`'s file sample for sample.
class SimSource : public Source {
 public:
  SimSource(const SimOptions& scene, const SimSourceOptions& opt, const std::string& name);
  const StreamInfo& info() const override { return info_; }
  bool next(Block& out) override;
  void stop() override { pacer_.stop(); }
  bool trigger() override;
  std::string status() const override;
  bool has_clock() const override { return false; }

 private:
  MotionState state(std::uint64_t n);
  SimOptions scene_;
  SimSourceOptions opt_;
  StreamInfo info_;
  MotionModel motion_;
  SignalSynth synth_;
  Pacer pacer_;
  std::uint64_t sequence_ = 0, release_offset_ = 0, drop_samples_ = 0, next_timer_ = 0;
  std::uint64_t earliest_drop_ = 0;  // no drop before this sample: the rest after a reset
  bool reset_pending_ = false;       // the sphere is put back before the next block
  std::atomic<std::uint64_t> next_index_{0};
  std::atomic<std::int64_t> drop_start_{-1};  // sample of the current drop's start; -1 = at rest above the bed
  std::atomic<bool> trigger_requested_{false};
  std::atomic<std::uint64_t> drops_{0};
  std::vector<Vec3> positions_, velocities_;
  std::vector<double> volts_;
};

// A recording streamed as if it were being acquired; ends at the recording's end.
class ReplaySource : public Source {
 public:
  ReplaySource(const std::string& path, std::size_t block_samples, bool paced);
  ~ReplaySource() override;
  const StreamInfo& info() const override { return info_; }
  bool next(Block& out) override;
  void stop() override { pacer_.stop(); }
  std::string status() const override;
  bool has_clock() const override { return false; }

 private:
  std::unique_ptr<RecordingReader> reader_;
  StreamInfo info_;
  bool paced_;
  Pacer pacer_;
  std::uint64_t sequence_ = 0;
  std::atomic<std::uint64_t> next_index_{0};
  std::vector<double> volts_;
};

// Raw little-endian samples from volts, in the stream's type: int16 as RecordingWriter
// stores them (round(v / scale), saturated), float32 by a plain cast.
void from_volts(const StreamInfo& info, const double* volts, std::size_t count, std::vector<std::uint8_t>& out);

}  // namespace radar::daq
