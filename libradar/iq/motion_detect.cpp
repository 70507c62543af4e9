#include "libradar/iq/motion_detect.h"

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar {

const std::vector<Field<MotionDetectOptions>>& MotionDetectOptions::fields() {
  using O = MotionDetectOptions;
  static const std::vector<Field<O>> f = {
      number("noise_window_s", &O::noise_window_s, 1e-4, 10, "s", "leading span the noise level is learnt from"),
      number("threshold_sigma", &O::threshold_sigma, 3, 1000, "sigmas",
             "displacement of the averaged I/Q that counts as motion, in noise sigmas"),
      number("average_s", &O::average_s, 0, 0.1, "s", "moving average of the block means before thresholding"),
      number("reference_fraction", &O::reference_fraction, 0, 1, "",
             "the rest reference ends at this fraction of the detected start", Bounds::OpenLow)};
  return f;
}

void MotionDetectOptions::validate() const { validate_fields(*this, fields(), "motion"); }

namespace {

// The first block (scanning forward, or backward from the end) whose moving average
// (half-width h blocks) lies further than thr from `ref`, or nb if none. The window's sum
// slides, so the cost does not grow with it, and the scan stops at the motion: a long rest is
// read only once.
std::size_t first_displaced(const std::vector<double>& blocks, std::size_t nb, std::size_t R, std::size_t k,
                            std::size_t h, double ref_i, double ref_q, double thr, bool backward) {
  auto at = [&](std::size_t b, int c) { return blocks[((backward ? nb - 1 - b : b) * R + k) * 2 + c] - (c ? ref_q : ref_i); };
  double si = 0, sq = 0;  // sum over scan positions [lo, hi)
  std::size_t hi = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    for (; hi < std::min(nb, b + h + 1); ++hi) si += at(hi, 0), sq += at(hi, 1);
    const std::size_t lo = b > h ? b - h : 0;
    if (b > h) si -= at(lo - 1, 0), sq -= at(lo - 1, 1);
    // volts: no overflow to guard against; the sliding sum's rounding is ~1e-16 of the signal
    if (std::sqrt(si * si + sq * sq) / double(hi - lo) > thr) return backward ? nb - 1 - b : b;
  }
  return nb;
}

void mean_iq(const std::vector<double>& blocks, std::size_t R, std::size_t k, std::size_t b0, std::size_t b1,
             double& mi, double& mq) {
  mi = mq = 0;
  for (std::size_t b = b0; b < b1; ++b) {
    mi += blocks[(b * R + k) * 2];
    mq += blocks[(b * R + k) * 2 + 1];
  }
  mi /= double(b1 - b0);
  mq /= double(b1 - b0);
}

}  // namespace

MotionDetection detect_motion(const std::vector<double>& blocks, std::size_t R, double block_s,
                              const MotionDetectOptions& opt) {
  opt.validate();
  MotionDetection det;
  const std::size_t nb = R ? blocks.size() / (2 * R) : 0;
  const std::size_t nw = std::clamp<std::size_t>(std::size_t(opt.noise_window_s / block_s), 2, std::max<std::size_t>(nb / 4, 2));
  if (nb < 2 * nw + 2) return det;
  const std::size_t h = std::size_t(opt.average_s / block_s / 2);
  const double avg_n = double(2 * h + 1);
  det.start_block = nb;
  det.stop_block = 0;
  det.noise_sigma_v.assign(R, 0.0);
  for (std::size_t k = 0; k < R; ++k) {
    // Noise from first differences: insensitive to a slow drift of the rest point.
    double s2 = 0;
    for (std::size_t b = 1; b < nw; ++b)
      for (int c = 0; c < 2; ++c) {
        const double d = blocks[(b * R + k) * 2 + c] - blocks[((b - 1) * R + k) * 2 + c];
        s2 += d * d;
      }
    const double sigma = std::sqrt(s2 / (4.0 * (nw - 1)));
    det.noise_sigma_v[k] = sigma;
    // Radial noise of the 2-D mean is sigma/sqrt(n) per component; the threshold is far above
    // its tail so that noise alone triggers with negligible probability.
    const double thr = opt.threshold_sigma * sigma / std::sqrt(avg_n);
    double ri, rq;
    mean_iq(blocks, R, k, 0, nw, ri, rq);
    const std::size_t b0 = first_displaced(blocks, nb, R, k, h, ri, rq, thr, false);
    if (b0 < nb) det.start_block = std::min(det.start_block, b0 > h ? b0 - h : 0);
    mean_iq(blocks, R, k, nb - nw, nb, ri, rq);
    const std::size_t b1 = first_displaced(blocks, nb, R, k, h, ri, rq, thr, true);
    if (b1 < nb) det.stop_block = std::max(det.stop_block, std::min(nb, b1 + h + 1));
  }
  det.found = det.start_block < nb && det.stop_block > det.start_block;
  if (!det.found) {
    det.start_block = det.stop_block = 0;
    return det;
  }
  // Detection fires once the displacement is well above the noise, after the release: keep
  // the reference clear of the first, slow part of the motion.
  det.reference_blocks = std::size_t(opt.reference_fraction * det.start_block);
  // Now that the rests are known, learn the noise from all of them: the vertical model's
  // adequacy test compares a misfit with this variance, so its precision matters.
  for (std::size_t k = 0; k < R; ++k) {
    double s2 = 0;
    std::size_t n = 0;
    for (auto [b0, b1] : {std::pair{std::size_t(1), det.reference_blocks}, std::pair{det.stop_block + 1, nb}})
      for (std::size_t b = b0; b < b1; ++b, n += 2)
        for (int c = 0; c < 2; ++c) s2 += std::pow(blocks[(b * R + k) * 2 + c] - blocks[((b - 1) * R + k) * 2 + c], 2);
    if (n > 4 * nw) det.noise_sigma_v[k] = std::sqrt(s2 / (2.0 * n));
    det.noise_samples = std::max(det.noise_samples, n > 4 * nw ? n : 2 * (nw - 1));
  }
  return det;
}

}  // namespace radar
