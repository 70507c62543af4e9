#pragma once
// What every acquisition source produces (docs/protocol.md): a stream description, then
// blocks of [n, R, 2] samples in the stream's sample type, each with the index of its first
// sample and the time it was taken.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "libradar/recording/recording.h"

namespace radar::daq {

struct StreamInfo {
  // Rates, sample type and int16 scale, geometry and scene of the stream; num_samples is
  // unused (a stream has no length) and start_time is when the source started.
  RecordingInfo recording;
  std::string source;             // what produced it, e.g. "simulate:drop_h20cm.json"
  std::size_t block_samples = 0;  // samples per block the source emits, > 0
  std::size_t num_receivers() const { return recording.num_receivers(); }
  std::size_t bytes_per_sample() const;  // R * 2 * (2 for int16, 4 for float32)
};

struct Block {
  std::uint64_t sequence = 0;     // block number since the source started: a gap means loss
  std::uint64_t first_index = 0;  // stream index of the first sample
  std::int64_t timestamp_ns = 0;  // UNIX time of the first sample [ns], the source's clock
  std::uint32_t num_samples = 0;
  // > 0: the device restarted its own counting just before this block (docs/daq.md); the
  // indices go on after a gap of this many samples, a guess from the device's clock.
  std::uint64_t restart_gap = 0;
  // The source put its scene back just before this block's first sample (the simulator's
  // sphere lifted out of the bed): the signal steps there, and a recording should not span it.
  bool reset = false;
  // Little-endian samples [num_samples, R, 2] in the stream's type: int16 counts (volts =
  // count * scale) or float32 volts; exactly as the device or the file gave them.
  std::vector<std::uint8_t> samples;
};

// The same stream as far as samples go: rate, receivers, sample type and scale.
bool same_stream(const StreamInfo& a, const StreamInfo& b);

// Converts a block's samples to volts, out[(n * R + k) * 2 + c] (the RecordingReader layout).
void to_volts(const StreamInfo& info, const Block& block, double* out);

// One acquisition source. next() is called from one thread; stop() and trigger() from any.
class Source {
 public:
  virtual ~Source() = default;
  virtual const StreamInfo& info() const = 0;
  // Fills `out` with the next block, waiting as long as the device needs; false once the
  // stream has ended (end of a replay, or after stop()). Throws DataError on a device fault.
  virtual bool next(Block& out) = 0;
  virtual void stop() = 0;
  // Asks for a drop (the simulator); false when this source cannot be triggered.
  virtual bool trigger() { return false; }
  // One line on the source's state for `status` (e.g. "idle, 3 drops").
  virtual std::string status() const { return {}; }
  // A device samples on its own clock and cannot wait: a reader too slow loses blocks. A
  // source without one (a replay, the simulator) is held back by its slowest lossless reader
  // instead, so that it loses nothing (docs/daq.md).
  virtual bool has_clock() const { return true; }
};

}  // namespace radar::daq
