#pragma once
// Savitzky-Golay smoothing: a least-squares polynomial over a sliding window, evaluated (or
// differentiated) at each sample; at the ends the window stops at the data and the fit is
// evaluated off-centre. A degree-2 fit is exact on a free-fall parabola, so smoothing the
// paths loses nothing in flight while the noise falls as 1.5 / sqrt(window).
#include <cstddef>
#include <vector>

namespace radar {

struct SmoothingOptions {
  double window_s = 2e-3;  // full window [s], [0, 1]; 0 = no smoothing
  int degree = 2;          // polynomial degree, [1, 6]
  void validate() const;
};

class SavitzkyGolay {
 public:
  // half: window half-width in samples; deriv: 0 value, 1 first derivative (per sample).
  SavitzkyGolay(std::size_t half, int degree, int deriv = 0);
  std::size_t half() const { return half_; }
  // out[n * os] = filtered in[n * is], n < count (count >= 1). in and out must not alias.
  // Thread-safe: the FFTW planner is guarded.
  void apply(const double* in, std::size_t count, std::size_t is, double* out, std::size_t os) const;

 private:
  std::size_t half_;
  int degree_, deriv_;
  std::vector<double> centre_;              // 2 half + 1 weights
  std::vector<std::vector<double>> edge_;   // weights for the first `half` outputs
  void centre_fft(const double* in, std::size_t count, std::size_t is, double* out, std::size_t os) const;
  static std::vector<std::vector<double>> weights(std::size_t len, const std::vector<double>& at, int degree,
                                                 int deriv);
};

}  // namespace radar
