#pragma once
// Pass 2 of the offline pipeline (pipeline.h): the recording streamed in blocks, each
// receiver's I/Q corrected, unwrapped, smoothed and evaluated at the output samples, then
// located per output sample.
#include <algorithm>
#include <cstddef>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/base/stage_timer.h"
#include "libradar/iq/ellipse_fit.h"
#include "libradar/locate/lateral_drift.h"
#include "libradar/locate/locate.h"
#include "libradar/process/options.h"
#include "libradar/recording/recording.h"

namespace radar {

// Rest kept each side of the motion where a rung holds full-rate data (batch, Doppler).
inline constexpr double kBatchRest_s = 0.05;

struct Tracked {
  Trajectory traj;             // at the output samples: time, position, smoothed paths (velocity later)
  std::size_t half = 0;        // smoothing half-window [full-rate samples]
  std::size_t decimation = 1;  // full-rate samples per output sample
  LocateSummary locate;
  // Batch mode: unsmoothed absolute paths [n * R] at the phase rate, over the motion and
  // kBatchRest_s of rest each side only (the batch fit needs no more: memory and time follow
  // the motion, not the recording); raw_first is the phase-rate index of the first.
  std::vector<double> raw;
  std::size_t raw_first = 0;
  double raw_rate_hz = 0;
  CarrierDrift carrier;  // fitted on the rests, taken off the paths where it held (phase/carrier_drift.h)
  // Output samples apart the smoothed paths' noise is independent: the smoothing window's length.
  std::size_t independent() const { return std::max<std::size_t>(1, (2 * half + 1) / decimation); }
};

// Pass 2, streamed: corrected phases at full rate, smoothed and evaluated at the output
// samples, then absolute paths (the rest phase belongs to the known initial position): one
// Tracked per set of IQ corrections, all from one reading of the file, their positions not yet
// located. Memory: the read block plus each set's output (batch and Doppler: plus the motion's
// segment). Laps "pass 2 read" and "phase and smoothing". info: rd's, with the geometry
// processing uses (effective_info).
std::vector<Tracked> stream_paths(RecordingReader& rd, const RecordingInfo& info,
                                  const std::vector<std::vector<ReceiverCorrection>>& iq_sets,
                                  const MotionSummary& motion, const ProcessOptions& opt, Laps& lap);

// A position for each of t's output samples from its paths (vertical: z alone, x and y held at
// the release point), warm-started from the previous one; lap "locate".
void locate_paths(Tracked& t, const RecordingInfo& info, bool vertical, const ProcessOptions& opt, Laps& lap);

// Every output sample located again (bed model or x, y changed): with a drift, z alone with x
// and y from the drift line at the sample's time, warm-started in z; else from the release point.
void relocate(Tracked& t, const RecordingInfo& info, const BedModel& bed, const LocateOptions& lo,
              const LateralDrift* drift);

// Each receiver's path sigma after the smoothing: per-sample lambda / (2 pi sqrt(2 SNR)) times
// the window's noise gain.
std::vector<double> smoothed_path_sigma(const Tracked& t, const std::vector<double>& snr, double lambda, int degree);

// The vertical model with a lateral drift: the drift line fitted to the free 3-D solve t holds
// (from the release its free fall's vertex gives, or start_s, to stop_s), then z located alone
// on it. The drift; when it is not ok (its message says why), t is unchanged.
LateralDrift locate_on_lateral_drift(Tracked& t, const RecordingInfo& info, const std::vector<double>& snr, double lambda,
                                     const ProcessOptions& opt, double start_s, double stop_s);

}  // namespace radar
