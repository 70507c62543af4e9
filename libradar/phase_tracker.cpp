#include "libradar/phase_tracker.h"

#include <cmath>

namespace radar {

void PhaseTracker::process(const std::complex<double>* z, std::size_t count, std::size_t stride, double* out,
                           std::size_t out_stride) {
  for (std::size_t n = 0; n < count; ++n) {
    const double w = std::atan2(z[n * stride].imag(), z[n * stride].real());
    if (started_) {
      const double d = w - prev_;
      if (d > M_PI) --cycles_;
      else if (d < -M_PI) ++cycles_;
    }
    started_ = true;
    prev_ = w;
    out[n * out_stride] = 2.0 * M_PI * double(cycles_) + w;
  }
}

}  // namespace radar
