#include "libradar/phase/phase_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "libradar/base/errors.h"
#include "libradar/base/simd.h"
#include "libradar/base/unwrap.h"

namespace radar {
namespace {
constexpr double kTwoPi = 2.0 * M_PI;
// Marks an increment outside the small-angle range in the scratch buffer (|increment| < pi).
constexpr double kExactMark = 100.0;
// Samples per group of the increments' sum (block_increments).
constexpr std::uint64_t kGroup = 8;


// The kernels are written once over the lane type (libradar/base/simd.h): double (scalar), V2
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

// inc[i] = increment of (re, im)[i] -> [i + 1], i < count, those outside the small-angle
// range marked (kExactMark); returns how many are marked. They are counted in the lanes, not
// tested per vector: in a clean trace they are rare, and resolve_lanes runs only if any are.
template <class V>
RADAR_LANES std::size_t increment_lanes(const double* re, const double* im, std::size_t count, double* inc) {
  constexpr std::size_t L = lanes<V>();
  using M = typename MaskOf<V>::type;
  std::size_t i = 0, marked = 0;
  M marks{};  // minus the marks per lane (a true comparison is -1)
  for (; i + L <= count; i += L) {
    const V q = increment_kernel(load<V>(re + i + 1), load<V>(im + i + 1), load<V>(re + i), load<V>(im + i));
    marks += q == splat<V>(kExactMark);
    store(inc + i, q);
  }
  for (std::size_t j = 0; j < L; ++j) marked -= std::size_t(marks[j]);
  for (; i < count; ++i) {
    inc[i] = increment_kernel(re[i + 1], im[i + 1], re[i], im[i]);
    marked += inc[i] == kExactMark;
  }
  return marked;
}

// The marked increments of increment_lanes computed by the polynomial atan2 (what
// PhaseTracker::wrapped gives them, lane for lane), tested per vector.
template <class V>
RADAR_LANES void resolve_lanes(const double* re, const double* im, std::size_t count, double* inc) {
  constexpr std::size_t L = lanes<V>();
  std::size_t i = 0;
  for (; i + L <= count; i += L) {
    const V q = load<V>(inc + i);
    const auto m = q == splat<V>(kExactMark);
    bool any = false;
    for (std::size_t j = 0; j < L; ++j) any |= m[j] != 0;
    if (!any) continue;
    const V re1 = load<V>(re + i + 1), im1 = load<V>(im + i + 1), re0 = load<V>(re + i), im0 = load<V>(im + i);
    store(inc + i, sel(m, atan2_kernel(im1 * re0 - re1 * im0, re1 * re0 + im1 * im0), q));
  }
  for (; i < count; ++i)
    if (inc[i] == kExactMark)
      inc[i] = atan2_kernel(im[i + 1] * re[i] - re[i + 1] * im[i], re[i + 1] * re[i] + im[i + 1] * im[i]);
}

RADAR_AVX2 void atan2_avx2(const double* y, const double* x, std::size_t count, double* out) {
  atan2_lanes<V4>(y, x, count, out);
}
RADAR_AVX2 std::size_t increments_avx2(const double* re, const double* im, std::size_t count, double* inc) {
  return increment_lanes<V4>(re, im, count, inc);
}
RADAR_AVX2 void resolve_avx2(const double* re, const double* im, std::size_t count, double* inc) {
  resolve_lanes<V4>(re, im, count, inc);
}
}  // namespace

double fast_atan2(double y, double x) { return atan2_kernel(y, x); }

void fast_atan2_block(const double* y, const double* x, std::size_t count, double* out) {
  if (has_avx2()) return atan2_avx2(y, x, count, out);
  atan2_lanes<V2>(y, x, count, out);
}

const std::vector<Field<PhaseOptions>>& PhaseOptions::fields() {
  using O = PhaseOptions;
  static const std::vector<Field<O>> f = {
      choice("method", &O::method, "atan2 (every sample's wrapped phase, unwrapped) or increments (conjugate products)"),
      choice("arctan", &O::arctan, "the arctangent: std (exact to rounding) or polynomial (vectorised, error <= 1e-11 rad)"),
      number("anchor_interval", &O::anchor_interval, 1, 1e7, "samples",
             "increments: every this many samples the phase is snapped to the wrapped phase"),
      number("block_samples", &O::block_samples, 16, double(std::size_t(1) << 20), "samples",
             "the vectorised pass's internal block (results do not depend on it)")};
  return f;
}

void PhaseOptions::validate() const { validate_fields(*this, fields(), "phase"); }

PhaseTracker::PhaseTracker(const PhaseOptions& opt) : opt_(opt) {
  opt_.validate();
  re_.assign(opt_.block_samples, 0.0);
  im_.assign(opt_.block_samples, 0.0);
  scratch_.assign(opt_.block_samples, 0.0);
  strided_.assign(opt_.block_samples, 0.0);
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
  double *re = re_.data(), *im = im_.data();
  for (std::size_t first = 0; first < count; first += opt_.block_samples) {
    const std::size_t c = std::min(opt_.block_samples, count - first);
    for (std::size_t n = 0; n < c; ++n) re[n] = z[(first + n) * stride].real(), im[n] = z[(first + n) * stride].imag();
    if (out_stride == 1) {
      block(re, im, c, out + first);
    } else {
      block(re, im, c, strided_.data());
      for (std::size_t n = 0; n < c; ++n) out[(first + n) * out_stride] = strided_[n];
    }
  }
}

void PhaseTracker::process(const double* re, const double* im, std::size_t count, double* out) {
  for (std::size_t first = 0; first < count; first += opt_.block_samples)
    block(re + first, im + first, std::min(opt_.block_samples, count - first), out + first);
}

void PhaseTracker::block(const double* re, const double* im, std::size_t count, double* out) {
  if (opt_.method == PhaseOptions::Method::Atan2)
    block_atan2(re, im, count, out);
  else
    block_increments(re, im, count, out);
  total_ += count;
}

void PhaseTracker::block_atan2(const double* re, const double* im, std::size_t count, double* out) {
  double* w = scratch_.data();
  if (opt_.arctan == PhaseOptions::Arctan::Std) {
    for (std::size_t n = 0; n < count; ++n) w[n] = std::atan2(im[n], re[n]);
  } else {
    fast_atan2_block(im, re, count, w);  // the vectorised pass
  }
  std::size_t n = 0;
  if (!started_ && count > 0) {
    started_ = true;
    prev_ = w[0];
    out[0] = w[0];
    n = 1;
  }
  // The cycle counter the fits count turns with too (base/unwrap.h): a branch-free compare-and-add
  // per sample, inlined, its count and last phase in registers.
  CycleCounter counter{cycles_, prev_};
  counter.unwrap(w + n, count - n, out + n);
  cycles_ = counter.cycles;
  prev_ = counter.wrapped;
}

// Increments: inc[n] = arg(z[n] conj(z[n-1])). The vectorised pass computes the small-angle
// rational approximation where |tan(inc)| <= kIncrementMaxTan and marks the rest, which are
// then computed exactly; the scalar pass sums, and at every anchor (global index a multiple
// of anchor_interval) replaces the running offset by the wrapped phase, moving the 2 pi k it
// was away from it into the integer counter. So the result equals the Atan2 rung's to within
// anchor_interval * kIncrementMaxError (same cycle decisions: both take the step in (-pi, pi]).
// It keeps its own lanes rather than the shared CycleCounter: the counter compares successive
// wrapped phases, which would need the arctangent of every sample, the very cost this rung
// avoids; here the count changes only at the anchors, by the rounding of the summed offset.
void PhaseTracker::block_increments(const double* re, const double* im, std::size_t count, double* out) {
  if (count == 0) return;
  double* inc = scratch_.data();
  const bool poly = opt_.arctan == PhaseOptions::Arctan::Polynomial;
  auto exact = [&](double re1, double im1, double re0, double im0) {  // the lanes' arithmetic, for one
    const double b = im1 * re0 - re1 * im0, a = re1 * re0 + im1 * im0;
    return poly ? atan2_kernel(b, a) : std::atan2(b, a);
  };
  std::size_t n = 0;
  if (!started_) {  // the very first sample has no increment: an anchor (total_ == 0)
    started_ = true;
    prev_ = wrapped(im[0], re[0]);
    out[0] = prev_;
    n = 1;
  } else {
    const double pr = prev_z_.real(), pi = prev_z_.imag();
    inc[0] = increment_kernel(re[0], im[0], pr, pi);
    if (inc[0] == kExactMark) inc[0] = exact(re[0], im[0], pr, pi), ++exact_increments_;
  }
  // inc[i], 1 <= i < count: the vectorised pass, then the marked ones.
  const std::size_t marked =
      has_avx2() ? increments_avx2(re, im, count - 1, inc + 1) : increment_lanes<V2>(re, im, count - 1, inc + 1);
  exact_increments_ += marked;
  if (marked && poly) {
    if (has_avx2())
      resolve_avx2(re, im, count - 1, inc + 1);
    else
      resolve_lanes<V2>(re, im, count - 1, inc + 1);
  } else if (marked) {
    for (std::size_t i = 1; i < count; ++i)
      if (inc[i] == kExactMark) inc[i] = exact(re[i], im[i], re[i - 1], im[i - 1]);
  }
  // The offset is summed in groups of G samples aligned to the global index: within a group
  // the partial sum L runs from zero, and the group's base O takes one addition per group.
  // The groups' chains are independent, so the processor overlaps them (a plain running sum
  // waits one addition latency per sample). Aligned to the global index, the arithmetic does
  // not depend on the blocks; anchors must then fall on group starts (G divides M).
  const std::uint64_t M = opt_.anchor_interval, G = M % kGroup == 0 ? kGroup : 1;
  std::uint64_t r = (total_ + n) % M;  // the global index modulo M; r & (G - 1): its place in the group
  double O = prev_, L = group_sum_;
  std::int64_t k = cycles_;
  double base = kTwoPi * double(k);
  auto sum = [&](std::size_t i) {
    L += inc[i];
    out[i] = base + (O + L);
  };
  while (n < count) {
    if ((r & (G - 1)) == 0) O += L, L = 0;
    if (r == 0) {  // o += d, then snapped to the wrapped phase; the count takes the difference
      const double w = wrapped(im[n], re[n]);
      k += std::llround((O + inc[n] - w) / kTwoPi);
      base = kTwoPi * double(k);
      O = w;
      out[n] = base + O;
      ++n, r = 1 % M;
      continue;
    }
    const std::size_t len = std::min<std::size_t>(count - n, std::size_t(G - (r & (G - 1))));  // to the group's end
    if (len == kGroup)  // the common case, unrolled
      for (std::size_t j = 0; j < kGroup; ++j) sum(n + j);
    else
      for (std::size_t j = 0; j < len; ++j) sum(n + j);
    n += len, r += len;  // a group never passes an anchor: they fall on group starts
    if (r == M) r = 0;
  }
  cycles_ = k;
  prev_ = O;
  group_sum_ = L;
  prev_z_ = {re[count - 1], im[count - 1]};
}

}  // namespace radar
