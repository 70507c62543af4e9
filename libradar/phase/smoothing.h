#pragma once
// Savitzky-Golay smoothing: a least-squares polynomial over a sliding window, evaluated (or
// differentiated) at each sample; at the ends the window stops at the data and the fit is
// evaluated off-centre. A degree-2 fit is exact on a free-fall parabola, so smoothing the
// paths loses nothing in flight while the noise falls as 1.5 / sqrt(window).
#include <cstddef>
#include <vector>

#include "libradar/base/option_fields.h"

namespace radar {

struct SmoothingOptions {
  double window_s = 2e-3;  // full window [s], [0, 1]; 0 = no smoothing
  int degree = 2;          // polynomial degree, [1, 6]
  static const std::vector<Field<SmoothingOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;
};

class SavitzkyGolay {
 public:
  // half: window half-width in samples; deriv: 0 value, 1 first derivative (per sample).
  SavitzkyGolay(std::size_t half, int degree, int deriv = 0);
  std::size_t half() const { return half_; }
  double noise_gain() const;  // sigma out / sigma in for white noise, centred part
  // out[n * os] = filtered in[n * is], n < count (count >= 1). in and out must not alias.
  // Thread-safe: the FFTW planner is guarded.
  void apply(const double* in, std::size_t count, std::size_t is, double* out, std::size_t os) const;

 private:
  friend class DecimatingSmoother;
  std::size_t half_;
  int degree_, deriv_;
  std::vector<double> centre_;              // 2 half + 1 weights
  std::vector<std::vector<double>> edge_;   // weights for the first `half` outputs
  void centre_fft(const double* in, std::size_t count, std::size_t is, double* out, std::size_t os) const;
  static std::vector<std::vector<double>> weights(std::size_t len, const std::vector<double>& at, int degree,
                                                 int deriv);
};

// The same filter on a stream that arrives in blocks, evaluated only at samples n = 0, D,
// 2D, ...: what SavitzkyGolay::apply gives there. Smoothing is a low-pass, so the decimated
// output keeps what the window passes when D is well below the window (the pipeline takes
// ~20 outputs per window). The centred weights are a polynomial of the filter's degree p, so
// on each block of D samples they are one in the block's own offset u: the window's sum is
// then a combination of the blocks' moments sum u^i x, i <= p, each computed once. That is
// p + 1 multiply-adds per input sample plus (p + 1) (2 half + 1) / D^2 for the outputs,
// instead of (2 half + 1) / D (6 instead of 20 in the pipeline).
class DecimatingSmoother {
 public:
  // max_block: the largest block process() is given (the buffer is sized once).
  DecimatingSmoother(std::size_t half, int degree, std::size_t decimation, std::size_t max_block);
  // The same with the filter's weights given (one filter's weights serve every receiver's stream).
  DecimatingSmoother(const SavitzkyGolay& sg, std::size_t decimation, std::size_t max_block);
  void reset();
  std::size_t decimation() const { return dec_; }
  // Takes in[n * is], n < count (count <= max_block); writes the outputs now complete to
  // out and returns how many.
  std::size_t process(const double* in, std::size_t count, std::size_t is, double* out);
  // The same without the copy in: the caller writes the block's `count` samples (count <=
  // max_block) at input(count), then commit(count, out) does what process() does.
  double* input(std::size_t count);
  std::size_t commit(std::size_t count, double* out);
  // After the last block: writes the remaining outputs (at most half / D + 2) and returns how many.
  std::size_t finish(double* out);

 private:
  SavitzkyGolay sg_;
  std::size_t dec_, max_block_;
  std::vector<double> buf_;  // a window + max_block; samples [base_, base_ + held_) of the stream
  std::size_t held_ = 0, base_ = 0, next_ = 0;  // samples held; index of buf_[0]; next output sample
  // Block moments (empty when D is too small for them to pay): block k holds the samples
  // [k D - shift_, (k + 1) D - shift_), so that a centred window starts at a block's start.
  std::size_t p1_ = 0, blocks_ = 0, shift_ = 0;  // moments per block; whole blocks per window
  std::vector<double> powers_;                   // [p1][D]: (u / D)^i
  std::vector<double> beta_;                     // [blocks_][p1]: weights of the window's moments
  std::vector<double> moments_;                  // of blocks [mbase_, mnext_), p1 each
  std::size_t mbase_ = 0, mnext_ = 0;
  double dot(const std::vector<double>& w, std::size_t first) const;
  std::size_t centred(std::size_t total, double* out);  // the centred outputs complete among `total` samples
  void add_moments(std::size_t total);
};

}  // namespace radar
