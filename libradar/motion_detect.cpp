#include "libradar/motion_detect.h"

#include <algorithm>
#include <cmath>

#include "libradar/errors.h"

namespace radar {

void MotionDetectOptions::validate() const {
  require(noise_window_s >= 1e-4 && noise_window_s <= 10, "motion.noise_window_s", noise_window_s, "in [1e-4, 10] s");
  require(threshold_sigma >= 3 && threshold_sigma <= 1000, "motion.threshold_sigma", threshold_sigma, "in [3, 1000]");
  require(average_s >= 0 && average_s <= 0.1, "motion.average_s", average_s, "in [0, 0.1] s");
  require(reference_fraction > 0 && reference_fraction <= 1, "motion.reference_fraction", reference_fraction, "in (0, 1]");
}

namespace {

// Displacement of the moving average (half-width h blocks) from `ref`, per block, for one
// receiver, computed with a prefix sum so the cost does not grow with the window.
std::vector<double> displacement(const std::vector<double>& blocks, std::size_t nb, std::size_t R, std::size_t k,
                                 std::size_t h, double ref_i, double ref_q) {
  std::vector<double> ci(nb + 1, 0.0), cq(nb + 1, 0.0);
  for (std::size_t b = 0; b < nb; ++b) {
    ci[b + 1] = ci[b] + blocks[(b * R + k) * 2] - ref_i;
    cq[b + 1] = cq[b] + blocks[(b * R + k) * 2 + 1] - ref_q;
  }
  std::vector<double> d(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const std::size_t lo = b > h ? b - h : 0, hi = std::min(nb, b + h + 1);
    const double di = ci[hi] - ci[lo], dq = cq[hi] - cq[lo];  // volts: no overflow to guard against
    d[b] = std::sqrt(di * di + dq * dq) / double(hi - lo);
  }
  return d;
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
    const auto d0 = displacement(blocks, nb, R, k, h, ri, rq);
    for (std::size_t b = 0; b < nb; ++b)
      if (d0[b] > thr) {
        det.start_block = std::min(det.start_block, b > h ? b - h : 0);
        break;
      }
    mean_iq(blocks, R, k, nb - nw, nb, ri, rq);
    const auto d1 = displacement(blocks, nb, R, k, h, ri, rq);
    for (std::size_t b = nb; b-- > 0;)
      if (d1[b] > thr) {
        det.stop_block = std::max(det.stop_block, std::min(nb, b + h + 1));
        break;
      }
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
