#pragma once
// Short runs of non-finite samples (a front end's dropped conversions, NaN-filled gaps of a
// lab script) bridged by linear interpolation in I and Q, so that a recording with such a
// defect can still be processed honestly: the runs bridged are reported, longer runs refused.
//
// Why linear interpolation is honest for short runs: the phase moves by at most
// v_path * T / lambda over a run of T seconds; for the default 64 samples at 200 kHz and a
// 5 m/s path rate (twice a 0.3 m free fall's impact speed) that is 0.05 cycle, over which
// the chord of the I/Q circle deviates from the arc by 1 - cos(pi * 0.05) = 1.2 % of the
// radius and its angle from uniform motion by less than 1e-3 rad.
#include <cstddef>
#include <functional>
#include <set>
#include <string>

namespace radar {

struct BridgedRun {
  std::size_t first = 0, count = 0, receiver = 0;  // samples [first, first + count) of one receiver
  bool operator<(const BridgedRun& o) const {
    return first != o.first ? first < o.first : receiver != o.receiver ? receiver < o.receiver : count < o.count;
  }
};

// Reads samples [first, first + count) as stored (non-finite values kept), layout as `buf`.
using RawRead = std::function<void(std::size_t first, std::size_t count, double* out)>;

// Replaces, in buf = samples [first, first + count) of a recording of N samples and R
// receivers (layout (n * R + k) * 2 + c), every run of samples where receiver k's I or Q is
// not finite by the line between the finite samples on either side (the one side's value at
// the recording's ends). A run may extend beyond buf: `raw` reads the samples around it, so
// the result does not depend on how the recording is cut into reads. Runs are added to
// `runs`. A run longer than max_run samples throws DataError naming `path`, the samples and
// the receiver; max_run = 0 refuses every non-finite sample.
void bridge_non_finite(double* buf, std::size_t first, std::size_t count, std::size_t R, std::size_t N,
                       std::size_t max_run, const RawRead& raw, const std::string& path, std::set<BridgedRun>& runs);

// "3 runs of non-finite samples (25 samples, the longest 10 at sample 2000 of receiver 1)".
std::string describe_bridged(const std::set<BridgedRun>& runs, double sample_rate_hz);

}  // namespace radar
