#pragma once
// `radar process --online`: the online tracker (online_tracker.h) over a recording, block by
// block, exactly as a stream of it is processed: what a client of `radar serve --replay`
// computes, bit for bit.
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/process/online_tracker.h"

namespace radar {

struct OnlineRun {
  std::vector<OnlinePosition> positions;  // every position, in stream order
  std::vector<OnlineDrop> drops;          // every drop, tracked or not
  // For write_result: every tracked drop's trajectory in order (the time jumps between drops),
  // the first tracked drop's IQ fits, motion and impact, and a diagnostic line per drop.
  ProcessResult result;
};

// block_samples: the reading block, [1, 10^7]; the result does not depend on it. DataError for
// a bad file; ProcessingError when no drop was tracked (naming the file and why).
OnlineRun track_recording_online(const std::string& path, const OnlineTrackerOptions& opt,
                                 std::size_t block_samples = 4096);

// One line on a drop: its times, tracked or why not, the impact.
std::string describe(const OnlineDrop& drop, double sample_rate_hz);

}  // namespace radar
