#pragma once
// Doppler rung: short-time spectrum of the corrected complex samples z = A e^{j phi}. Per
// frame: FFT (FFTW, zero-padded) peak, refined by Newton steps on the periodogram (the
// maximum-likelihood frequency of one tone, efficient down to the threshold frame SNR of
// about 10-15 dB), the tone's phase at the frame centre and the per-sample SNR. Frequency
// f [Hz] -> path rate = lambda * f [m/s], positive while the path lengthens (the phase grows).
//
// Doppler-aided unwrapping (doppler_unwrap): the frames' phases are unwrapped from frame to
// frame with the Doppler-predicted advance (trapezoid of the two frequencies over the hop,
// exact for a linear chirp); between frame centres a cubic Hermite curve through the frame
// phases and frequencies predicts the phase psi(n), and each sample's integer cycle count is
// the one that puts its wrapped phase nearest psi(n). The frame phases have the coherent SNR
// of a whole frame, so at per-sample SNR of 0-10 dB, where sample-to-sample unwrapping slips,
// the cycle count does not: the output is the measured wrapped phase + 2 pi k(n).
#include <complex>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace radar {

struct DopplerOptions {
  double sample_rate_hz = 200e3;     // input rate [Hz], [1, 1e9]
  double wavelength_m = 0.03;        // lambda [m], (0, 10]
  std::size_t frame_samples = 1024;  // N, samples per frame, [16, 2^20]
  std::size_t hop_samples = 256;     // frame step, [1, frame_samples]
  int zero_pad = 4;                  // FFT length >= zero_pad * N (power of 2), [1, 16]
  int refine_iterations = 3;         // Newton steps on the periodogram, [0, 10]; 0 = FFT peak + parabola
  double min_frame_snr_db = 12;      // frames with coherent SNR N * snr below are unreliable, [-20, 60] dB
  void validate() const;
};

struct DopplerFrame {
  double centre_sample = 0;       // input index of the frame centre, first + (N - 1) / 2
  double frequency_hz = 0;        // Doppler frequency, (-fs/2, fs/2]
  double path_rate_mps = 0;       // lambda * frequency_hz
  double phase_rad = 0;           // wrapped phase of the tone at the frame centre
  double amplitude = 0;           // tone amplitude A
  double snr = 0;                 // per-sample SNR estimate A^2 / (2 sigma^2)
  double frame_snr_db = 0;        // coherent SNR 10 log10(N snr)
  double frequency_sigma_hz = 0;  // Cramer-Rao sigma of frequency_hz at the estimated snr
  bool reliable = false;          // frame_snr_db >= min_frame_snr_db
};

// Cramer-Rao bound [Hz] for the frequency of a complex tone of N samples at per-sample SNR
// A^2 / (2 sigma^2): var(omega) >= 6 / (snr N (N^2 - 1)) [rad/sample]^2.
double tone_frequency_crb_hz(double snr, std::size_t n, double sample_rate_hz);

class DopplerAnalyzer {
 public:
  explicit DopplerAnalyzer(const DopplerOptions& opt);  // validates, plans (guarded)
  ~DopplerAnalyzer();
  DopplerAnalyzer(const DopplerAnalyzer&) = delete;
  DopplerAnalyzer& operator=(const DopplerAnalyzer&) = delete;
  const DopplerOptions& options() const { return opt_; }
  void reset();
  std::size_t max_frames(std::size_t n) const { return n / opt_.hop_samples + 1; }
  // Feeds z[0..n) (caller-owned); writes the frames completed into frames (capacity
  // max_frames(n)) and returns their count. Blocks give exactly what one call gives.
  std::size_t process(const std::complex<double>* z, std::size_t n, DopplerFrame* frames);
  // The estimate for one frame of N = frame_samples samples starting at input index `first`.
  DopplerFrame analyse(const std::complex<double>* frame, double first);

 private:
  DopplerOptions opt_;
  std::size_t fft_len_;
  std::complex<double>* fft_ = nullptr;
  void* plan_ = nullptr;
  std::vector<std::complex<double>> buf_;  // frame_samples
  std::size_t fill_ = 0;
  std::uint64_t first_ = 0;  // input index of buf_[0]
};

struct DopplerUnwrapSummary {
  bool ok = false;
  std::string message = "not run";
  std::size_t frames = 0, unreliable_frames = 0;
  double min_frame_snr_db = 0, max_frame_snr_db = 0;
};

// Doppler-aided unwrapped phase [rad] of z[0..n) into out[0..n). frames (optional) receives
// the frame estimates. Shorter than one frame, or with no reliable frame: plain unwrapping
// (PhaseTracker), ok = false with the reason. Allocates per call (the frames), not per sample.
DopplerUnwrapSummary doppler_unwrap(const std::complex<double>* z, std::size_t n, const DopplerOptions& opt,
                                    double* out, std::vector<DopplerFrame>* frames = nullptr);

// Cycle slips of an unwrapped phase est against truth [rad]: the mean error over consecutive
// windows of `window` samples, in whole turns relative to the first window; a slip is a change
// of that count between neighbouring windows (|error jump| ~ 2 pi, persistent).
std::size_t count_cycle_slips(const double* est, const double* truth, std::size_t n, std::size_t window);

}  // namespace radar
