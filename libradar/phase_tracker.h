#pragma once
// Phase tracking: unwrapping with an integer cycle counter. The wrapped phase and the count
// are kept apart and the unwrapped phase is formed from them per sample, so rounding does not
// accumulate over long recordings (no running sum of increments).
#include <complex>
#include <cstddef>
#include <cstdint>

namespace radar {

class PhaseTracker {
 public:
  void reset() { started_ = false; cycles_ = 0; prev_ = 0.0; }
  // Unwrapped phase [rad] of z[n * stride] into out[n * out_stride], n < count. Blocks given
  // one after another give exactly what one call on the whole sequence gives.
  void process(const std::complex<double>* z, std::size_t count, std::size_t stride, double* out,
               std::size_t out_stride);
  std::int64_t cycles() const { return cycles_; }

 private:
  bool started_ = false;
  std::int64_t cycles_ = 0;
  double prev_ = 0.0;
};

}  // namespace radar
