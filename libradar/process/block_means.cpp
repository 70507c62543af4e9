#include "libradar/process/block_means.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>

#include "libradar/base/errors.h"
#include "libradar/process/block_reader.h"
#include "libradar/process/thread_pool.h"

namespace radar {
namespace {

// Sums of `block` samples of C channels, each channel's in sample order (as the online
// tracker's). With C known at compile time the sums stay in registers instead of going
// through memory at every sample: the 2-5 receivers a rig has.
template <std::size_t C>
void channel_sums_fixed(const double* in, std::size_t block, double* sum) {
  double s[C] = {};
  for (std::size_t j = 0; j < block; ++j)
    for (std::size_t c = 0; c < C; ++c) s[c] += in[j * C + c];
  std::copy(s, s + C, sum);
}

void channel_sums(const double* in, std::size_t block, std::size_t C, double* sum) {
  switch (C) {
    case 4: return channel_sums_fixed<4>(in, block, sum);
    case 6: return channel_sums_fixed<6>(in, block, sum);
    case 8: return channel_sums_fixed<8>(in, block, sum);
    case 10: return channel_sums_fixed<10>(in, block, sum);
    default:
      std::fill(sum, sum + C, 0.0);
      for (std::size_t j = 0; j < block; ++j)
        for (std::size_t c = 0; c < C; ++c) sum[c] += in[j * C + c];
  }
}

// Means of consecutive blocks over samples [first, first + count); refuses non-finite
// samples, naming the offset.
BlockMeans read_block_means(RecordingReader& rd, std::size_t first, std::size_t count, std::size_t block,
                            const ProcessOptions& opt) {
  const std::size_t R = rd.info().num_receivers(), C = R * 2;
  BlockMeans bm;
  bm.block = block, bm.first = first;
  const std::size_t chunk = std::max(block, opt.read_samples / block * block);
  bm.means.reserve(count / block * C);
  const RecordingInfo& info = rd.info();
  const bool int16 = info.sample_type == SampleType::Int16;
  const double rail_hi = 32767 * info.scale, rail_lo = -32768 * info.scale;  // exactly as read() converts
  if (int16) bm.clipped.reserve(count / block * R);
  BlockReader blocks(rd, first, count / block * block, chunk, opt.threads() > 1);
  std::vector<double> sum(C);
  for (BlockReader::Block blk; (blk = blocks.next()).count;) {
    const double* buf = blk.data;
    if (opt.progress) opt.progress(0.4 * double(blk.first + blk.count - first) / double(count));
    for (std::size_t b = 0; b < blk.count / block; ++b) {
      channel_sums(buf + b * block * C, block, C, sum.data());  // a non-finite sample makes its sum one
      for (std::size_t c = 0; c < C; ++c) {
        if (!std::isfinite(sum[c]))
          for (std::size_t j = 0; j < block; ++j)
            if (!std::isfinite(buf[(b * block + j) * C + c]))
              throw DataError(rd.path(), fmt::format("/iq sample {} receiver {}: not a finite number",
                                                     blk.first + b * block + j, c / 2));
        bm.means.push_back(sum[c] / double(block));
      }
      for (std::size_t k = 0; k < R && int16; ++k) {
        bool at_rail = false;
        for (std::size_t j = 0; j < block && !at_rail; ++j)
          for (std::size_t c = 2 * k; c < 2 * k + 2; ++c) {
            const double x = buf[(b * block + j) * C + c];
            at_rail = at_rail || x >= rail_hi || x <= rail_lo;
          }
        bm.clipped.push_back(at_rail);
      }
    }
  }
  return bm;
}

}  // namespace

BlockMeans read_block_means(RecordingReader& rd, const ProcessOptions& opt) {
  constexpr std::size_t kCoarse = 20;          // fine blocks per coarse one
  constexpr double kRestMargin_s = 0.1;        // rest kept each side of the motion (or a tenth of it)
  const RecordingInfo& info = rd.info();
  const std::size_t N = info.num_samples, R = info.num_receivers();
  const double fs = info.sample_rate_hz;
  const std::size_t fine = std::max<std::size_t>(1, std::size_t(std::lround(opt.block_s * fs)));
  if (N <= opt.fine_means_max_samples) return read_block_means(rd, 0, N, fine, opt);
  const BlockMeans coarse = read_block_means(rd, 0, N, fine * kCoarse, opt);
  MotionDetectOptions mo = opt.motion;
  mo.noise_window_s = std::max(mo.noise_window_s, 0.02);  // enough coarse blocks to learn the noise from
  const double cb_s = double(coarse.block) / fs;
  const MotionDetection cd = detect_motion(coarse.means, R, cb_s, mo);
  if (!cd.found) return BlockMeans{fine, 0, {}, {}};  // nothing moves: the caller says so
  const double margin_s = std::max(kRestMargin_s, 0.1 * (cd.stop_block - cd.start_block) * cb_s);
  const std::size_t margin = std::size_t(margin_s * fs);
  const std::size_t s0 = (cd.start_block * coarse.block > margin ? cd.start_block * coarse.block - margin : 0) / fine * fine;
  const std::size_t s1 = std::min(N, cd.stop_block * coarse.block + margin);
  return read_block_means(rd, s0, s1 - s0, fine, opt);
}

namespace {

// Fit points of receiver k at their times: the motion's blocks, plus some of the rests
// before and after.
void fit_points(const BlockMeans& bm, std::size_t R, std::size_t k, const MotionDetection& det, double block_s,
                std::size_t max_points, std::vector<double>& t, std::vector<double>& i, std::vector<double>& q) {
  t.clear(), i.clear(), q.clear();
  const std::size_t nb = bm.means.size() / (2 * R);
  auto take = [&](std::size_t b0, std::size_t b1, std::size_t budget) {
    if (b1 <= b0 || budget == 0) return;
    const std::size_t step = std::max<std::size_t>(1, (b1 - b0 + budget - 1) / budget);
    for (std::size_t b = b0; b < b1; b += step) {
      if (bm.is_clipped(b, R, k)) continue;  // pulled inside the circle: would bias the fit
      t.push_back((b + 0.5) * block_s);
      i.push_back(bm.means[(b * R + k) * 2]);
      q.push_back(bm.means[(b * R + k) * 2 + 1]);
    }
  };
  take(0, det.reference_blocks, max_points / 20);
  take(det.start_block, det.stop_block, max_points);
  take(det.stop_block, nb, max_points / 20);
}

}  // namespace

std::vector<ReceiverCorrection> fit_receivers(const BlockMeans& bm, std::size_t R, const MotionDetection& det,
                                              double block_s, const ProcessOptions& opt, const std::string& path,
                                              std::vector<std::string>& short_arcs) {
  std::vector<ReceiverCorrection> iq(R);
  std::vector<std::string> notes(R);
  parallel_for(R, opt.threads(), [&](std::size_t k) {
    std::vector<double> ft, fi, fq;
    fit_points(bm, R, k, det, block_s, opt.max_fit_points, ft, fi, fq);
    EllipseFitOptions eo = opt.iq;
    if (!opt.receiver_constants.empty() && opt.receiver_constants[k]) eo.constants = opt.receiver_constants[k];
    EllipseFitResult fr = fit_iq_ellipse(ft, fi, fq, eo);
    if (!fr.ok && !eo.constants && opt.ideal_fallback) {
      notes[k] = fmt::format("receiver {}: {}", k, fr.message);
      eo.constants = ReceiverConstants{};
      fr = fit_iq_ellipse(ft, fi, fq, eo);
    }
    if (!fr.ok) throw ProcessingError(fmt::format("{}: receiver {}: {}", path, k, fr.message));
    iq[k] = fr.correction;
    // The fit's times count from the means' first block; the drift's, from the recording's start.
    const double t0 = double(bm.first) * block_s / double(bm.block);
    iq[k].dc_drift.t0_s += t0, iq[k].dc_drift.t1_s += t0;
  });
  for (auto& n : notes)
    if (!n.empty()) short_arcs.push_back(std::move(n));
  return iq;
}

const std::vector<double>& undrifted_means(const BlockMeans& bm, std::size_t R, double block_s,
                                           const std::vector<ReceiverCorrection>& iq, std::vector<double>& scratch) {
  if (std::none_of(iq.begin(), iq.end(), [](const ReceiverCorrection& c) { return c.dc_drift.degree > 0; }))
    return bm.means;
  scratch = bm.means;
  const std::size_t nb = bm.means.size() / (2 * R);
  const double t0 = double(bm.first) * block_s / double(bm.block);
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t k = 0; k < R; ++k) {
      double di, dq;
      iq[k].dc_drift.at(t0 + (double(b) + 0.5) * block_s, di, dq);
      scratch[(b * R + k) * 2] -= di, scratch[(b * R + k) * 2 + 1] -= dq;
    }
  return scratch;
}

// Clipped samples lie inside the circle (their phase is off by up to the clipped fraction of
// the amplitude, in radians): a few are left out of the IQ fit and reported, many refuse the run.
void check_clipping(const BlockMeans& bm, std::size_t R, const MotionDetection& det, const RecordingInfo& info,
                    double max_fraction, const std::string& path, std::vector<std::string>& diagnostics) {
  if (bm.clipped.empty()) return;
  const std::size_t blocks = det.stop_block - det.start_block;
  for (std::size_t k = 0; k < R; ++k) {
    std::size_t n = 0;
    for (std::size_t b = det.start_block; b < det.stop_block; ++b) n += bm.is_clipped(b, R, k);
    if (n == 0) continue;
    const double fraction = double(n) / double(std::max<std::size_t>(1, blocks));
    const std::string what = fmt::format("receiver {}: {:.3g} % of the motion's blocks hold samples clipped at the "
                                         "ADC's full scale (+-{:.4g} V)",
                                         k, 100 * fraction, 32767 * info.scale);
    if (fraction > max_fraction)
      throw ProcessingError(fmt::format("{}: {}: more than {:.3g} %; lower the receiver's gain or widen the input range",
                                        path, what, 100 * max_fraction));
    diagnostics.push_back(what + ": left out of its IQ fit");
  }
}

}  // namespace radar
