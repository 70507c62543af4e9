#pragma once
// Pass 1 of the offline pipeline (pipeline.h): block means of the raw I/Q, for the motion
// detection and the IQ fits, and each receiver's own IQ fit.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "libradar/iq/ellipse_fit.h"
#include "libradar/iq/motion_detect.h"
#include "libradar/process/options.h"
#include "libradar/recording/recording.h"

namespace radar {

struct BlockMeans {
  std::size_t block = 1;      // samples per block
  std::size_t first = 0;      // the recording's sample at the start of block 0
  std::vector<double> means;  // [nb * R * 2]
  // Int16 recordings: 1 where block b of receiver k holds a sample at the ADC's rails
  // (-32768 or 32767 counts in I or Q), [nb * R]; empty for float32, whose rails are unknown.
  std::vector<std::uint8_t> clipped;
  bool is_clipped(std::size_t b, std::size_t R, std::size_t k) const { return !clipped.empty() && clipped[b * R + k]; }
  double t0(double fs) const { return double(first) / fs; }
};

// The block means the motion detection and the IQ fits work on. A long recording (more than
// opt.fine_means_max_samples) is first scanned in coarse blocks to find the motion; the fine
// means are then read over the motion and the rests beside it only, so their memory follows
// the motion, not the recording. Refuses non-finite samples (DataError naming the offset).
// No motion found: the means are empty.
BlockMeans read_block_means(RecordingReader& rd, const ProcessOptions& opt);

// Each receiver's own IQ fit, side by side on opt.threads(), on blocks without clipped samples. A receiver whose arc is too short
// gets ideal constants (gain 1, skew 0) as a start, and a note in `short_arcs`; the joint fit
// may determine it later. ProcessingError when a fit fails.
std::vector<ReceiverCorrection> fit_receivers(const BlockMeans& bm, std::size_t R, const MotionDetection& det,
                                              double block_s, const ProcessOptions& opt, const std::string& path,
                                              std::vector<std::string>& short_arcs);

// The block means less each receiver's fitted DC drift (ReceiverCorrection::dc_drift), for
// the fits that hold the offsets constant: the means themselves when none drifts, else a
// copy made in `scratch`.
const std::vector<double>& undrifted_means(const BlockMeans& bm, std::size_t R, double block_s,
                                           const std::vector<ReceiverCorrection>& iq, std::vector<double>& scratch);

// Int16 recordings: notes each receiver whose motion (det's blocks) has blocks with clipped
// samples in `diagnostics`; ProcessingError naming `path` when their fraction exceeds
// max_fraction (0: any clipping is refused).
void check_clipping(const BlockMeans& bm, std::size_t R, const MotionDetection& det, const RecordingInfo& info,
                    double max_fraction, const std::string& path, std::vector<std::string>& diagnostics);

}  // namespace radar
