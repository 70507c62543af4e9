#pragma once
// Motion detection: where the rest before release ends and the rest after the stop
// begins, from block means of the raw I/Q (a sphere at rest holds each receiver's I/Q at one
// point; motion moves it along the ellipse).
#include <cstddef>
#include <vector>

#include "libradar/base/option_fields.h"

namespace radar {

struct MotionDetectOptions {
  double noise_window_s = 0.005;   // leading span used to learn the noise level, [1e-4, 10] s
  double threshold_sigma = 10.0;   // displacement that counts as motion, in noise sigmas of the averaged I/Q, [3, 1000]
  double average_s = 0.5e-3;       // moving average of the block means before thresholding, [0, 0.1] s
  double reference_fraction = 0.8; // the rest reference ends at this fraction of the detected start, (0, 1]
  static const std::vector<Field<MotionDetectOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;
};

struct MotionDetection {
  bool found = false;
  std::size_t start_block = 0;      // first block judged moving
  std::size_t stop_block = 0;       // one past the last block judged moving
  std::size_t reference_blocks = 0; // blocks [0, reference_blocks) form the rest reference
  std::vector<double> noise_sigma_v;  // per receiver: per-component noise of one block mean
  std::size_t noise_samples = 0;      // differences it was estimated from (its relative precision ~ sqrt(2/n))
};

// blocks: [nb * R * 2] means of consecutive sample blocks (layout as RecordingReader::read),
// block_s: the duration of one block.
MotionDetection detect_motion(const std::vector<double>& blocks, std::size_t num_receivers, double block_s,
                              const MotionDetectOptions& opt);

}  // namespace radar
