#pragma once
// Low-pass filtering and decimation of corrected complex samples z = A e^{j phi}, before
// unwrapping: a linear-phase FIR (Kaiser-windowed sinc) applied by FFTW overlap-save, then
// every D-th output kept. White noise falls by the filter's noise bandwidth,
// sum h^2 ~ 2 (cutoff + transition / 2) / fs, while a tone inside the passband keeps its
// amplitude to within the ripple: the SNR per output sample rises by 1 / sum h^2.
//
// Timing (group delay compensated): output j belongs to input time j * D, i.e. it is
//   y[j] = sum_k h[k] x[j D + (taps - 1) / 2 - k],
// the filter centred on input j D. Before the first input the signal is taken to hold the
// first sample, after the last (flush) to hold the last one, so the ends have no zero-padding
// dip. Outputs are emitted once the input up to j D + (taps - 1) / 2 has arrived (latency
// (taps - 1) / 2 samples plus the internal FFT frame); flush() emits the rest, so a stream of
// N inputs gives ceil(N / D) outputs in all. Blocks give exactly (bit for bit) what one call
// gives: the internal frames do not depend on the caller's block sizes.
#include <complex>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace radar {

struct IqDecimatorOptions {
  double sample_rate_hz = 200e3;  // input rate [Hz], [1, 1e9]
  double cutoff_hz = 1000;        // passband edge [Hz], (0, fs / (2 D)); |gain - 1| <= ripple below it
  double transition_hz = 1000;    // passband edge to stopband edge [Hz], > 0, with
                                  // cutoff + transition <= fs / (2 D): no aliasing onto the output
  double stopband_db = 80;        // stopband attenuation = passband ripple (Kaiser) [dB], [20, 150]
  int factor = 10;                // decimation factor D, [1, 1000]
  void validate() const;          // also requires the filter to have at most kMaxTaps taps
  static constexpr std::size_t kMaxTaps = 1 << 18;
};

// The designed filter (for tests and reports).
struct LowPassDesign {
  std::vector<double> taps;   // odd length, symmetric, sum 1 (unit gain at DC)
  double kaiser_beta = 0;
  double ripple = 0;          // design passband/stopband ripple 10^(-stopband_db / 20)
  double noise_gain = 0;      // sum h^2: output / input white-noise variance
};
// Kaiser-windowed sinc with the cut at cutoff + transition / 2 (Kaiser's length formula).
LowPassDesign design_low_pass(const IqDecimatorOptions& opt);

class IqDecimator {
 public:
  explicit IqDecimator(const IqDecimatorOptions& opt);  // validates, designs, plans (guarded)
  ~IqDecimator();
  IqDecimator(const IqDecimator&) = delete;
  IqDecimator& operator=(const IqDecimator&) = delete;

  const LowPassDesign& design() const { return design_; }
  double output_rate_hz() const { return opt_.sample_rate_hz / opt_.factor; }
  // Capacity that out must have for process(in, n, out) / flush(out).
  std::size_t max_output(std::size_t n) const;
  std::size_t max_flush() const;

  void reset();  // a new stream (history, counters)
  // Feeds in[0..n) (caller-owned), writes the outputs that became complete into out and
  // returns their count (<= max_output(n)). No allocation.
  std::size_t process(const std::complex<double>* in, std::size_t n, std::complex<double>* out);
  // End of stream: the remaining outputs (input held at its last sample), count returned.
  // After flush only reset() is allowed.
  std::size_t flush(std::complex<double>* out);
  std::uint64_t inputs() const { return inputs_; }
  std::uint64_t outputs() const { return next_out_; }

 private:
  IqDecimatorOptions opt_;
  LowPassDesign design_;
  std::size_t taps_, half_, L_, step_;  // FFT length L, new samples per frame step = L - taps + 1
  std::vector<std::complex<double>> H_;  // filter spectrum / L
  std::complex<double>* buf_ = nullptr;  // frame: taps - 1 history, then step new samples
  std::complex<double>* spec_ = nullptr;
  void* fwd_ = nullptr;
  void* inv_ = nullptr;
  std::size_t fill_ = 0;       // samples in buf_
  std::uint64_t frame_pos_ = 0;  // input index of buf_[taps - 1]
  std::uint64_t inputs_ = 0, next_out_ = 0;
  bool started_ = false, flushed_ = false;
  std::complex<double> last_{0.0, 0.0};
  std::size_t run_frame(std::complex<double>* out, std::uint64_t limit);
};

}  // namespace radar
