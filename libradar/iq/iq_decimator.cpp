#include "libradar/iq/iq_decimator.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/base/fftw.h"

namespace radar {

namespace {

double bessel_i0(double x) {  // power series, converges fast for the betas used (< 15)
  double sum = 1, term = 1;
  for (int k = 1; k < 200 && term > 1e-17 * sum; ++k) {
    term *= (x / (2 * k)) * (x / (2 * k));
    sum += term;
  }
  return sum;
}

// Kaiser (1974): length and beta for attenuation a [dB] and transition dw [rad/sample].
std::size_t kaiser_taps(double a, double dw) {
  const double m = std::ceil((a - 8.0) / (2.285 * dw));
  std::size_t taps = std::size_t(std::max(m, 2.0)) + 1;
  return taps % 2 ? taps : taps + 1;  // odd: integer group delay (taps - 1) / 2
}
double kaiser_beta(double a) {
  if (a > 50) return 0.1102 * (a - 8.7);
  if (a >= 21) return 0.5842 * std::pow(a - 21, 0.4) + 0.07886 * (a - 21);
  return 0;
}
double transition_rad(const IqDecimatorOptions& o) { return 2 * M_PI * o.transition_hz / o.sample_rate_hz; }
}  // namespace

void IqDecimatorOptions::validate() const {
  require(sample_rate_hz >= 1 && sample_rate_hz <= 1e9, "decimator.sample_rate_hz", sample_rate_hz,
          "in [1, 1e9] Hz");
  require(factor >= 1 && factor <= 1000, "decimator.factor", factor, "in [1, 1000]");
  const double nyq = 0.5 * sample_rate_hz / factor;
  require(cutoff_hz > 0 && cutoff_hz < nyq, "decimator.cutoff_hz", cutoff_hz,
          "in (0, sample_rate_hz / (2 factor)) = (0, " + std::to_string(nyq) + ") Hz");
  require(transition_hz > 0 && cutoff_hz + transition_hz <= nyq, "decimator.transition_hz", transition_hz,
          "> 0 with cutoff_hz + transition_hz <= sample_rate_hz / (2 factor) = " + std::to_string(nyq) + " Hz");
  require(stopband_db >= 20 && stopband_db <= 150, "decimator.stopband_db", stopband_db, "in [20, 150] dB");
  require(kaiser_taps(stopband_db, transition_rad(*this)) <= kMaxTaps, "decimator.transition_hz", transition_hz,
          "wide enough for at most 2^18 taps (about " +
              std::to_string((stopband_db - 8) / (2.285 * 2 * M_PI * double(kMaxTaps)) * sample_rate_hz) +
              " Hz at this stopband_db)");
}

LowPassDesign design_low_pass(const IqDecimatorOptions& opt) {
  opt.validate();
  LowPassDesign d;
  const std::size_t taps = kaiser_taps(opt.stopband_db, transition_rad(opt));
  d.kaiser_beta = kaiser_beta(opt.stopband_db);
  d.ripple = std::pow(10.0, -opt.stopband_db / 20);
  const double fc = (opt.cutoff_hz + 0.5 * opt.transition_hz) / opt.sample_rate_hz;  // cycles/sample
  const double half = 0.5 * double(taps - 1), i0b = bessel_i0(d.kaiser_beta);
  d.taps.resize(taps);
  double sum = 0;
  for (std::size_t k = 0; k < taps; ++k) {
    const double t = double(k) - half, r = t / half;
    const double sinc = t == 0 ? 2 * fc : std::sin(2 * M_PI * fc * t) / (M_PI * t);
    d.taps[k] = sinc * bessel_i0(d.kaiser_beta * std::sqrt(std::max(0.0, 1 - r * r))) / i0b;
    sum += d.taps[k];
  }
  d.noise_gain = 0;
  for (double& h : d.taps) h /= sum, d.noise_gain += h * h;
  return d;
}

IqDecimator::IqDecimator(const IqDecimatorOptions& opt) : opt_(opt), design_(design_low_pass(opt)) {
  taps_ = design_.taps.size();
  half_ = (taps_ - 1) / 2;
  L_ = 256;
  while (L_ < 4 * taps_) L_ *= 2;
  step_ = L_ - taps_ + 1;
  buf_ = reinterpret_cast<std::complex<double>*>(fftw_alloc_complex(L_));
  spec_ = reinterpret_cast<std::complex<double>*>(fftw_alloc_complex(L_));
  auto* s = reinterpret_cast<fftw_complex*>(spec_);
  {
    const auto lock = fftw_planner_lock();
    fwd_ = fftw_plan_dft_1d(int(L_), s, s, FFTW_FORWARD, FFTW_ESTIMATE);
    inv_ = fftw_plan_dft_1d(int(L_), s, s, FFTW_BACKWARD, FFTW_ESTIMATE);
  }
  std::fill(spec_, spec_ + L_, std::complex<double>(0.0));
  for (std::size_t k = 0; k < taps_; ++k) spec_[k] = design_.taps[k] / double(L_);
  fftw_execute(static_cast<fftw_plan>(fwd_));
  H_.assign(spec_, spec_ + L_);
  reset();
}

IqDecimator::~IqDecimator() {
  {
    const auto lock = fftw_planner_lock();
    fftw_destroy_plan(static_cast<fftw_plan>(fwd_));
    fftw_destroy_plan(static_cast<fftw_plan>(inv_));
  }
  fftw_free(buf_);
  fftw_free(spec_);
}

std::size_t IqDecimator::max_output(std::size_t n) const { return (step_ - 1 + n) / opt_.factor + 1; }
std::size_t IqDecimator::max_flush() const { return (half_ + step_) / opt_.factor + 1; }

void IqDecimator::reset() {
  fill_ = 0;
  frame_pos_ = 0;
  inputs_ = next_out_ = 0;
  started_ = flushed_ = false;
  last_ = 0.0;
}

// One full frame: circular convolution by FFT; entries taps - 1 .. L - 1 are the linear
// convolution at input positions frame_pos .. frame_pos + step - 1. Emits the outputs j with
// j D + half in that range (and j < limit), then keeps the last taps - 1 samples as history.
std::size_t IqDecimator::run_frame(std::complex<double>* out, std::uint64_t limit) {
  std::copy(buf_, buf_ + L_, spec_);
  fftw_execute(static_cast<fftw_plan>(fwd_));
  for (std::size_t k = 0; k < L_; ++k) spec_[k] *= H_[k];
  fftw_execute(static_cast<fftw_plan>(inv_));
  const std::uint64_t D = std::uint64_t(opt_.factor), end = frame_pos_ + step_;
  std::size_t written = 0;
  for (; next_out_ < limit && next_out_ * D + half_ < end; ++next_out_)
    out[written++] = spec_[next_out_ * D + half_ - frame_pos_ + taps_ - 1];
  std::copy(buf_ + L_ - (taps_ - 1), buf_ + L_, buf_);
  fill_ = taps_ - 1;
  frame_pos_ = end;
  return written;
}

std::size_t IqDecimator::process(const std::complex<double>* in, std::size_t n, std::complex<double>* out) {
  if (n == 0) return 0;
  if (!started_) {  // the signal before the first sample holds it
    std::fill(buf_, buf_ + taps_ - 1, in[0]);
    fill_ = taps_ - 1;
    started_ = true;
  }
  std::size_t written = 0, used = 0;
  while (used < n) {
    const std::size_t c = std::min(n - used, L_ - fill_);
    std::copy(in + used, in + used + c, buf_ + fill_);
    fill_ += c, used += c;
    if (fill_ == L_) written += run_frame(out + written, UINT64_MAX);
  }
  inputs_ += n;
  last_ = in[n - 1];
  return written;
}

std::size_t IqDecimator::flush(std::complex<double>* out) {
  if (flushed_ || !started_) return 0;
  flushed_ = true;
  const std::uint64_t D = std::uint64_t(opt_.factor), total = (inputs_ + D - 1) / D;
  std::size_t written = 0;
  while (next_out_ < total) {  // the signal after the last sample holds it
    std::fill(buf_ + fill_, buf_ + L_, last_);
    written += run_frame(out + written, total);
  }
  return written;
}

}  // namespace radar
