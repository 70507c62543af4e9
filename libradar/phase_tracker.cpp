#include "libradar/phase_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "libradar/errors.h"
#include "libradar/simd.h"

namespace radar {
namespace {
constexpr double kTwoPi = 2.0 * M_PI;
// Marks an increment outside the small-angle range in the scratch buffer (|increment| < pi).
constexpr double kExactMark = 100.0;
// Samples per group of the increments' sum (block_increments).
constexpr std::uint64_t kGroup = 8;


// The kernels are written once over the lane type (libradar/simd.h): double (scalar), V2
// (SSE2) or V4 (AVX2 where the processor has it); the results are equal bit for bit.
using namespace simd;

template <class V>
RADAR_LANES V atan2_kernel(V y, V x) {
  constexpr double kPi = 3.14159265358979323846, kPi2 = 1.57079632679489661923, kPi4 = 0.78539816339744830962;
  constexpr double kTan8 = 0.41421356237309504880;  // tan(pi / 8)
  const V zero = splat<V>(0.0), one = splat<V>(1.0);
  const V ax = abs_of(x), ay = abs_of(y);
  const auto swap = ay > ax;
  const V mx = sel(swap, ay, ax), mn = sel(swap, ax, ay);
  // Reduce atan(mn / mx) in [0, pi/4] to atan(u), |u| <= tan(pi/8), with one division:
  // atan(t) = pi/4 + atan((t - 1) / (t + 1)).
  const auto up = mn > kTan8 * mx;
  const V num = sel(up, mn - mx, mn);
  const V den0 = sel(up, mn + mx, mx);
  const V den = sel(den0 == zero, one, den0);  // (0, 0): u = 0
  const V u = num / den, s = u * u;
  // atan(u) / u as a polynomial in s = u^2 on [0, tan^2(pi/8)]: minimax (iteratively
  // reweighted least squares), max error of u * P(s) 4.1e-12.
  V p = splat<V>(0.045558013746380695);
  p = p * s - 0.08371455101586998;
  p = p * s + 0.1102225538866396;
  p = p * s - 0.14279704049823094;
  p = p * s + 0.1999978905709366;
  p = p * s - 0.3333333005096622;
  p = p * s + 0.9999999998518697;
  V r = sel(up, splat<V>(kPi4), zero) + u * p;
  r = sel(swap, kPi2 - r, r);
  r = sel(x < zero, kPi - r, r);
  return with_sign_of(r, y);
}

// arg(z1 conj(z0)) by the small-angle rational approximation where |tan| <= kIncrementMaxTan,
// else kExactMark.
template <class V>
RADAR_LANES V increment_kernel(V re1, V im1, V re0, V im0) {
  const V zero = splat<V>(0.0);
  const V a = re1 * re0 + im1 * im0;
  const V b = im1 * re0 - re1 * im0;
  const V a2 = a * a, b2 = b * b;
  const V lim = kIncrementMaxTan * a;
  const auto small = (a > zero) & (b <= lim) & (-b <= lim);
  const V num = b * (15.0 * a2 + 4.0 * b2);
  const V den = a * (15.0 * a2 + 9.0 * b2);
  const V q = num / sel(small, den, splat<V>(1.0));
  return sel(small, q, splat<V>(kExactMark));
}

template <class V>
RADAR_LANES void atan2_lanes(const double* y, const double* x, std::size_t count, double* out) {
  constexpr std::size_t L = sizeof(V) / sizeof(double);
  std::size_t n = 0;
  for (; n + L <= count; n += L) store(out + n, atan2_kernel(load<V>(y + n), load<V>(x + n)));
  for (; n < count; ++n) out[n] = atan2_kernel(y[n], x[n]);
}

// inc[i] = increment of (re, im)[i] -> [i + 1], i < count. With `exact`, the increments
// outside the small-angle range are computed in the same pass by the polynomial atan2 (what
// PhaseTracker::wrapped gives them, lane for lane), and their number from index `from` on is
// returned; without, they are left marked (kExactMark). Rare, so tested per vector.
template <class V>
RADAR_LANES std::size_t increment_lanes(const double* re, const double* im, std::size_t count, double* inc, bool exact,
                                        std::size_t from) {
  constexpr std::size_t L = lanes<V>();
  std::size_t i = 0, marked = 0;
  for (; i + L <= count; i += L) {
    const V re1 = load<V>(re + i + 1), im1 = load<V>(im + i + 1), re0 = load<V>(re + i), im0 = load<V>(im + i);
    V q = increment_kernel(re1, im1, re0, im0);
    if (exact) {
      const auto m = q == splat<V>(kExactMark);
      bool any = false;
      for (std::size_t j = 0; j < L; ++j) any |= m[j] != 0, marked += m[j] != 0 && i + j >= from;
      if (any) q = sel(m, atan2_kernel(im1 * re0 - re1 * im0, re1 * re0 + im1 * im0), q);
    }
    store(inc + i, q);
  }
  for (; i < count; ++i) {
    double q = increment_kernel(re[i + 1], im[i + 1], re[i], im[i]);
    if (exact && q == kExactMark) {
      q = atan2_kernel(im[i + 1] * re[i] - re[i + 1] * im[i], re[i + 1] * re[i] + im[i + 1] * im[i]);
      marked += i >= from;
    }
    inc[i] = q;
  }
  return marked;
}

RADAR_AVX2 void atan2_avx2(const double* y, const double* x, std::size_t count, double* out) {
  atan2_lanes<V4>(y, x, count, out);
}
RADAR_AVX2 std::size_t increments_avx2(const double* re, const double* im, std::size_t count, double* inc, bool exact,
                                       std::size_t from) {
  return increment_lanes<V4>(re, im, count, inc, exact, from);
}
}  // namespace

double fast_atan2(double y, double x) { return atan2_kernel(y, x); }

void fast_atan2_block(const double* y, const double* x, std::size_t count, double* out) {
  if (has_avx2()) return atan2_avx2(y, x, count, out);
  atan2_lanes<V2>(y, x, count, out);
}

void PhaseOptions::validate() const {
  require(method == Method::Atan2 || method == Method::Increments, "phase.method", double(int(method)),
          "Atan2 or Increments");
  require(arctan == Arctan::Std || arctan == Arctan::Polynomial, "phase.arctan", double(int(arctan)),
          "Std or Polynomial");
  require(anchor_interval >= 1 && anchor_interval <= 10000000, "phase.anchor_interval", double(anchor_interval),
          "in [1, 10^7] samples");
  require(block_samples >= 16 && block_samples <= (std::size_t(1) << 20), "phase.block_samples",
          double(block_samples), "in [16, 2^20] samples");
}

PhaseTracker::PhaseTracker(const PhaseOptions& opt) : opt_(opt) {
  opt_.validate();
  re_.assign(opt_.block_samples + 1, 0.0);
  im_.assign(opt_.block_samples + 1, 0.0);
  scratch_.assign(opt_.block_samples + 1, 0.0);
}

void PhaseTracker::reset() {
  started_ = false;
  cycles_ = 0;
  prev_ = 0.0;
  group_sum_ = 0.0;
  prev_z_ = {1.0, 0.0};
  total_ = 0;
  exact_increments_ = 0;
}

double PhaseTracker::wrapped(double y, double x) const {
  return opt_.arctan == PhaseOptions::Arctan::Std ? std::atan2(y, x) : fast_atan2(y, x);
}

void PhaseTracker::process(const std::complex<double>* z, std::size_t count, std::size_t stride, double* out,
                           std::size_t out_stride) {
  for (std::size_t first = 0; first < count; first += opt_.block_samples) {
    const std::size_t c = std::min(opt_.block_samples, count - first);
    if (opt_.method == PhaseOptions::Method::Atan2)
      block_atan2(z + first * stride, c, stride, out + first * out_stride, out_stride);
    else
      block_increments(z + first * stride, c, stride, out + first * out_stride, out_stride);
    total_ += c;
  }
}

void PhaseTracker::block_atan2(const std::complex<double>* z, std::size_t count, std::size_t stride, double* out,
                               std::size_t out_stride) {
  double* w = scratch_.data();
  if (opt_.arctan == PhaseOptions::Arctan::Std) {
    for (std::size_t n = 0; n < count; ++n) w[n] = std::atan2(z[n * stride].imag(), z[n * stride].real());
  } else {
    double *re = re_.data(), *im = im_.data();
    for (std::size_t n = 0; n < count; ++n) re[n] = z[n * stride].real(), im[n] = z[n * stride].imag();
    fast_atan2_block(im, re, count, w);  // the vectorised pass
  }
  std::size_t n = 0;
  if (!started_ && count > 0) {
    started_ = true;
    prev_ = w[0];
    out[0] = w[0];
    n = 1;
  }
  std::int64_t k = cycles_;
  double prev = prev_;
  for (; n < count; ++n) {  // the cycle counter: branch-free compare-and-add
    const double d = w[n] - prev;
    k += std::int64_t(d < -M_PI) - std::int64_t(d > M_PI);
    prev = w[n];
    out[n * out_stride] = kTwoPi * double(k) + w[n];
  }
  cycles_ = k;
  prev_ = prev;
}

// Increments: inc[n] = arg(z[n] conj(z[n-1])). The vectorised pass computes the small-angle
// rational approximation where |tan(inc)| <= kIncrementMaxTan and marks the rest; the scalar
// pass computes the marked ones exactly, sums, and at every anchor (global index a multiple of
// anchor_interval) replaces the running offset by the wrapped phase, moving the 2 pi k it was
// away from it into the integer counter. So the result equals the Atan2 rung's to within
// anchor_interval * kIncrementMaxError (same cycle decisions: both take the step in (-pi, pi]).
void PhaseTracker::block_increments(const std::complex<double>* z, std::size_t count, std::size_t stride,
                                    double* out, std::size_t out_stride) {
  if (count == 0) return;
  double *re = re_.data(), *im = im_.data(), *inc = scratch_.data();
  re[0] = prev_z_.real(), im[0] = prev_z_.imag();
  for (std::size_t n = 0; n < count; ++n) re[n + 1] = z[n * stride].real(), im[n + 1] = z[n * stride].imag();
  std::size_t n = started_ ? 0 : 1;  // the very first sample has no increment: an anchor (total_ == 0)
  const bool poly = opt_.arctan == PhaseOptions::Arctan::Polynomial;  // then the vectorised pass resolves them
  exact_increments_ += has_avx2() ? increments_avx2(re, im, count, inc, poly, n)
                                  : increment_lanes<V2>(re, im, count, inc, poly, n);
  if (!started_) {
    started_ = true;
    prev_ = wrapped(im[1], re[1]);
    out[0] = prev_;
  }
  for (std::size_t i = n; !poly && i < count; ++i)  // std::atan2 for the marked ones, before the sums
    if (inc[i] == kExactMark) {
      const double a = re[i + 1] * re[i] + im[i + 1] * im[i];
      const double b = im[i + 1] * re[i] - re[i + 1] * im[i];
      inc[i] = wrapped(b, a);
      ++exact_increments_;
    }
  // The offset is summed in groups of G samples aligned to the global index: within a group
  // the partial sum L runs from zero, and the group's base O takes one addition per group.
  // The groups' chains are independent, so the processor overlaps them (a plain running sum
  // waits one addition latency per sample). Aligned to the global index, the arithmetic does
  // not depend on the blocks; anchors must then fall on group starts.
  const std::uint64_t M = opt_.anchor_interval, G = M % kGroup == 0 ? kGroup : 1;
  std::uint64_t rM = (total_ + n) % M, rG = (total_ + n) % G;  // the global index modulo M and G
  double O = prev_, L = group_sum_;
  std::int64_t k = cycles_;
  double base = kTwoPi * double(k);
  while (n < count) {
    if (rG == 0) O += L, L = 0;
    if (rM == 0) {  // o += d, then snapped to the wrapped phase; the count takes the difference
      const double w = wrapped(im[n + 1], re[n + 1]);
      k += std::llround((O + inc[n] - w) / kTwoPi);
      base = kTwoPi * double(k);
      O = w;
      out[n * out_stride] = base + O;
      ++n, rM = 1 % M, rG = 1 % G;
      continue;
    }
    const std::size_t len = std::min<std::size_t>(count - n, std::size_t(G - rG));  // to the group's end
    for (const std::size_t end = n + len; n < end; ++n) {
      L += inc[n];
      out[n * out_stride] = base + (O + L);
    }
    rG = rG + len == G ? 0 : rG + len;
    rM = rM + len == M ? 0 : rM + len;  // a group never passes an anchor: they fall on group starts
  }
  cycles_ = k;
  prev_ = O;
  group_sum_ = L;
  prev_z_ = {re[count], im[count]};
}

}  // namespace radar
