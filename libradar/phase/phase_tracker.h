#pragma once
// Phase tracking: unwrapping with an integer cycle counter. The wrapped phase and the count
// are kept apart and the unwrapped phase is formed from them per sample, so rounding does not
// accumulate over long recordings (no running sum of increments over the whole recording).
//
// Two passes per internal block of `PhaseOptions::block_samples`: a branch-free vectorised
// pass (baseline SSE2, gcc -O2/-O3) writes wrapped phases or increments into a
// scratch buffer, then a scalar pass counts cycles (Atan2: base/unwrap.h's CycleCounter, the
// one the fits count with). The rungs (DESIGN.md §5, fast vs accurate):
//   Method::Atan2, Arctan::Std         std::atan2 per sample (the reference, the default)
//   Method::Atan2, Arctan::Polynomial  polynomial arctangent, |error| <= kFastAtan2MaxError
//   Method::Increments                 arg(z[n] conj(z[n-1])) summed between anchors to the
//                                      wrapped phase every anchor_interval samples
#include <complex>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "libradar/base/option_fields.h"

namespace radar {

// Max |fast_atan2(y, x) - atan2(y, x)| [rad] over all finite (x, y) (minimax fit error
// 4.1e-12 on the reduced range plus rounding; tested against long double on 10^7 points).
constexpr double kFastAtan2MaxError = 1e-11;

// Polynomial atan2 [rad] in [-pi, pi] (minimax degree 13 in u after reducing to
// |u| <= tan(pi/8)). atan2(0, 0) = 0; atan2(+-0, -0) = +-0 (std::atan2 gives +-pi); otherwise
// the signs of zeros as std::atan2. The same arithmetic as one lane of fast_atan2_block.
double fast_atan2(double y, double x);

// out[n] = fast_atan2(y[n], x[n]), n < count, bit for bit: the block form, explicitly
// vectorised with GCC/Clang generic vectors (2 doubles: SSE2 on baseline x86-64, NEON on
// arm64), no intrinsics. (gcc's auto-vectoriser refuses the selects of the range reduction
// under its default -ftrapping-math, so the block is written in vector form.)
void fast_atan2_block(const double* y, const double* x, std::size_t count, double* out);

// Max |error| [rad] of the increments' small-angle rational approximation
// atan(t) ~ t (15 + 4 t^2) / (15 + 9 t^2) for |t| = |tan(step)| <= kIncrementMaxTan: the Pade
// remainder is (1/7 - 0.12) t^7 = 0.0229 t^7 = 2.3e-9 at t = 0.1. Larger steps (noise, fast
// motion) are computed exactly instead, so any true step below pi stays exact.
constexpr double kIncrementMaxTan = 0.1;
constexpr double kIncrementMaxError = 2.3e-9;

struct PhaseOptions {
  enum class Method {
    Atan2,       // wrapped phase per sample, unwrapped by the cycle counter
    Increments,  // conjugate-product increments, re-anchored to the wrapped phase
  };
  enum class Arctan {
    Std,         // std::atan2 (exact to rounding, ~15-20 ns)
    Polynomial,  // fast_atan2, |error| <= kFastAtan2MaxError (vectorised, ~1-3 ns)
  };
  Method method = Method::Atan2;
  // Arctangent for the wrapped phase (Atan2: every sample; Increments: the anchors and the
  // increments outside the small-angle range).
  Arctan arctan = Arctan::Std;
  // Increments only: every anchor_interval-th sample (counted from the first sample ever
  // given) the phase is snapped to 2 pi k + wrapped phase, so the accumulated approximation
  // error stays below anchor_interval * kIncrementMaxError. [1, 10^7] samples.
  std::size_t anchor_interval = 4096;
  // Internal block for the vectorised pass (the scratch buffers are allocated once, at
  // construction). [16, 2^20] samples. Results do not depend on it.
  std::size_t block_samples = 1024;
  static const std::vector<Field<PhaseOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;
};

template <>
struct EnumNames<PhaseOptions::Method> {
  static constexpr const char* names[] = {"atan2", "increments"};
};
template <>
struct EnumNames<PhaseOptions::Arctan> {
  static constexpr const char* names[] = {"std", "polynomial"};
};

class PhaseTracker {
 public:
  PhaseTracker() : PhaseTracker(PhaseOptions{}) {}
  explicit PhaseTracker(const PhaseOptions& opt);  // validates
  const PhaseOptions& options() const { return opt_; }
  void reset();
  // Unwrapped phase [rad] of z[n * stride] into out[n * out_stride], n < count. Blocks given
  // one after another give exactly what one call on the whole sequence gives.
  void process(const std::complex<double>* z, std::size_t count, std::size_t stride, double* out,
               std::size_t out_stride);
  // The same with the real and imaginary parts in arrays of their own (the vectorised
  // passes' layout, so they take them without a copy), into out[n].
  void process(const double* re, const double* im, std::size_t count, double* out);
  std::int64_t cycles() const { return cycles_; }
  std::uint64_t samples() const { return total_; }  // samples processed since reset
  // Increments only: increments outside the small-angle range computed exactly (diagnostic:
  // a high share means noise or fast motion, where the rung is no cheaper than Atan2).
  std::uint64_t exact_increments() const { return exact_increments_; }

 private:
  PhaseOptions opt_;
  bool started_ = false;
  std::int64_t cycles_ = 0;
  double prev_ = 0.0;       // Atan2: previous wrapped phase; Increments: the current group's base offset
  double group_sum_ = 0.0;  // Increments: the current group's increments so far
  std::complex<double> prev_z_{1.0, 0.0};  // Increments: previous sample
  std::uint64_t total_ = 0;
  std::uint64_t exact_increments_ = 0;
  std::vector<double> re_, im_, scratch_;  // block_samples each
  std::vector<double> strided_;  // block_samples: the output before it goes to a strided destination
  double wrapped(double y, double x) const;
  void block(const double* re, const double* im, std::size_t count, double* out);  // contiguous out
  void block_atan2(const double* re, const double* im, std::size_t count, double* out);
  void block_increments(const double* re, const double* im, std::size_t count, double* out);
};

}  // namespace radar
