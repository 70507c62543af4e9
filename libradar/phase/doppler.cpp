#include "libradar/phase/doppler.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/base/fftw.h"
#include "libradar/phase/phase_tracker.h"

namespace radar {
namespace {
constexpr double kTwoPi = 2.0 * M_PI;
}  // namespace

void DopplerOptions::validate() const {
  require(sample_rate_hz >= 1 && sample_rate_hz <= 1e9, "doppler.sample_rate_hz", sample_rate_hz, "in [1, 1e9] Hz");
  require(wavelength_m > 0 && wavelength_m <= 10, "doppler.wavelength_m", wavelength_m, "in (0, 10] m");
  require(frame_samples >= 16 && frame_samples <= (std::size_t(1) << 20), "doppler.frame_samples",
          double(frame_samples), "in [16, 2^20]");
  require(hop_samples >= 1 && hop_samples <= frame_samples, "doppler.hop_samples", double(hop_samples),
          "in [1, frame_samples]");
  require(zero_pad >= 1 && zero_pad <= 16, "doppler.zero_pad", zero_pad, "in [1, 16]");
  require(refine_iterations >= 0 && refine_iterations <= 10, "doppler.refine_iterations", refine_iterations,
          "in [0, 10]");
  require(min_frame_snr_db >= -20 && min_frame_snr_db <= 60, "doppler.min_frame_snr_db", min_frame_snr_db,
          "in [-20, 60] dB");
}

double tone_frequency_crb_hz(double snr, std::size_t n, double sample_rate_hz) {
  const double N = double(n);
  return std::sqrt(6.0 / (snr * N * (N * N - 1))) / kTwoPi * sample_rate_hz;
}

DopplerAnalyzer::DopplerAnalyzer(const DopplerOptions& opt) : opt_(opt) {
  opt_.validate();
  fft_len_ = 16;
  while (fft_len_ < opt_.frame_samples * std::size_t(opt_.zero_pad)) fft_len_ *= 2;
  fft_ = reinterpret_cast<std::complex<double>*>(fftw_alloc_complex(fft_len_));
  auto* f = reinterpret_cast<fftw_complex*>(fft_);
  {
    const auto lock = fftw_planner_lock();
    plan_ = fftw_plan_dft_1d(int(fft_len_), f, f, FFTW_FORWARD, FFTW_ESTIMATE);
  }
  buf_.assign(opt_.frame_samples, 0.0);
}

DopplerAnalyzer::~DopplerAnalyzer() {
  {
    const auto lock = fftw_planner_lock();
    fftw_destroy_plan(static_cast<fftw_plan>(plan_));
  }
  fftw_free(fft_);
}

void DopplerAnalyzer::reset() {
  fill_ = 0;
  first_ = 0;
}

std::size_t DopplerAnalyzer::process(const std::complex<double>* z, std::size_t n, DopplerFrame* frames) {
  const std::size_t N = opt_.frame_samples, H = opt_.hop_samples;
  std::size_t used = 0, written = 0;
  while (used < n) {
    const std::size_t c = std::min(n - used, N - fill_);
    std::copy(z + used, z + used + c, buf_.begin() + fill_);
    fill_ += c, used += c;
    if (fill_ == N) {
      frames[written++] = analyse(buf_.data(), double(first_));
      std::copy(buf_.begin() + H, buf_.end(), buf_.begin());
      fill_ = N - H;
      first_ += H;
    }
  }
  return written;
}

// Coarse peak of the zero-padded FFT, then Newton steps on P(w) = |A(w)|^2 with
// A(w) = sum_n z_n e^{-j w (n - c)}, c the frame centre (so arg A is the phase at the centre):
// P' = 2 Re(conj(A) A'), P'' = 2 (|A'|^2 + Re(conj(A) A'')), A' = sum -j (n - c) ..., A'' =
// sum -(n - c)^2 .... The rotation e^{-j w (n - c)} is advanced by one complex product per
// sample (rounding ~ N eps, far below the estimate's spread).
DopplerFrame DopplerAnalyzer::analyse(const std::complex<double>* z, double first) {
  const std::size_t N = opt_.frame_samples, P = fft_len_;
  const double c = 0.5 * double(N - 1);
  std::copy(z, z + N, fft_);
  std::fill(fft_ + N, fft_ + P, std::complex<double>(0.0));
  fftw_execute(static_cast<fftw_plan>(plan_));
  std::size_t kmax = 0;
  double pmax = -1;
  for (std::size_t k = 0; k < P; ++k)
    if (std::norm(fft_[k]) > pmax) pmax = std::norm(fft_[k]), kmax = k;
  const double m0 = std::abs(fft_[kmax]), mm = std::abs(fft_[(kmax + P - 1) % P]), mp = std::abs(fft_[(kmax + 1) % P]);
  const double curv = mm - 2 * m0 + mp;
  const double delta = curv < 0 ? 0.5 * (mm - mp) / curv : 0.0;  // parabola through 3 bins
  double w = kTwoPi * (double(kmax) + delta) / double(P);
  if (w > M_PI) w -= kTwoPi;
  auto sums = [&](double om, std::complex<double>& A, std::complex<double>& A1, std::complex<double>& A2) {
    const std::complex<double> step = std::polar(1.0, -om);
    std::complex<double> rot = std::polar(1.0, om * c);
    A = A1 = A2 = 0.0;
    for (std::size_t n = 0; n < N; ++n, rot *= step) {
      const double t = double(n) - c;
      const std::complex<double> v = z[n] * rot;
      A += v;
      A1 += t * v;
      A2 += t * t * v;
    }
    A1 *= std::complex<double>(0, -1);
    A2 *= -1.0;
  };
  std::complex<double> A, A1, A2;
  for (int it = 0; it < opt_.refine_iterations; ++it) {
    sums(w, A, A1, A2);
    const double d1 = 2 * std::real(std::conj(A) * A1), d2 = 2 * (std::norm(A1) + std::real(std::conj(A) * A2));
    if (!(d2 < 0)) break;  // not at a maximum: keep the coarse estimate
    const double dw = -d1 / d2;
    if (std::abs(dw) > kTwoPi / double(P)) break;  // a Newton step beyond one padded bin: distrust
    w += dw;
  }
  sums(w, A, A1, A2);
  double energy = 0;
  for (std::size_t n = 0; n < N; ++n) energy += std::norm(z[n]);
  DopplerFrame f;
  f.centre_sample = first + c;
  f.frequency_hz = w / kTwoPi * opt_.sample_rate_hz;
  f.path_rate_mps = opt_.wavelength_m * f.frequency_hz;
  f.phase_rad = std::arg(A);
  f.amplitude = std::abs(A) / double(N);
  const double tone = std::norm(A) / double(N);                               // energy in the tone
  const double noise_var = std::max(energy - tone, 1e-300 * energy) / double(N - 1);  // 2 sigma^2
  f.snr = f.amplitude * f.amplitude / std::max(noise_var, 1e-300);
  f.frame_snr_db = 10 * std::log10(std::max(double(N) * f.snr, 1e-300));
  f.frequency_sigma_hz = tone_frequency_crb_hz(std::max(f.snr, 1e-300), N, opt_.sample_rate_hz);
  f.reliable = f.frame_snr_db >= opt_.min_frame_snr_db;
  return f;
}

DopplerUnwrapSummary doppler_unwrap(const std::complex<double>* z, std::size_t n, const DopplerOptions& opt,
                                    double* out, std::vector<DopplerFrame>* frames_out) {
  DopplerUnwrapSummary s;
  DopplerAnalyzer an(opt);
  std::vector<DopplerFrame> frames(an.max_frames(n));
  frames.resize(an.process(z, n, frames.data()));
  s.frames = frames.size();
  if (frames_out) *frames_out = frames;
  std::vector<DopplerFrame> good;
  good.reserve(frames.size());
  s.min_frame_snr_db = 1e300, s.max_frame_snr_db = -1e300;
  for (const auto& f : frames) {
    s.min_frame_snr_db = std::min(s.min_frame_snr_db, f.frame_snr_db);
    s.max_frame_snr_db = std::max(s.max_frame_snr_db, f.frame_snr_db);
    if (f.reliable) good.push_back(f);
  }
  if (frames.empty()) s.min_frame_snr_db = s.max_frame_snr_db = 0;
  s.unreliable_frames = frames.size() - good.size();
  if (good.empty()) {
    PhaseTracker plain;
    plain.process(z, n, 1, out, 1);
    s.ok = false;
    s.message = frames.empty() ? "shorter than one frame: plain unwrapping"
                               : "no frame above doppler.min_frame_snr_db: plain unwrapping";
    return s;
  }
  // Frame phases unwrapped with the Doppler-predicted advance: integer turns K and the
  // wrapped phase apart, as in PhaseTracker.
  const double fs = opt.sample_rate_hz;
  std::vector<std::int64_t> K(good.size(), 0);
  for (std::size_t k = 1; k < good.size(); ++k) {
    const double adv = M_PI * (good[k].centre_sample - good[k - 1].centre_sample) *
                       (good[k - 1].frequency_hz + good[k].frequency_hz) / fs;  // 2 pi dt (f0 + f1) / 2
    K[k] = K[k - 1] + std::llround((good[k - 1].phase_rad + adv - good[k].phase_rad) / kTwoPi);
  }
  // Per sample: psi relative to 2 pi K of the segment's left frame, nearest cycle count.
  std::size_t seg = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i);
    while (seg + 1 < good.size() && t > good[seg + 1].centre_sample) ++seg;
    const DopplerFrame& a = good[seg];
    const double wa = kTwoPi * a.frequency_hz / fs;
    double local;  // psi(i) - 2 pi K[seg]
    if (seg + 1 < good.size() && t >= a.centre_sample) {
      const DopplerFrame& b = good[seg + 1];
      const double h = b.centre_sample - a.centre_sample, u = (t - a.centre_sample) / h;
      const double pa = a.phase_rad, pb = b.phase_rad + kTwoPi * double(K[seg + 1] - K[seg]);
      const double wb = kTwoPi * b.frequency_hz / fs;
      const double u2 = u * u, u3 = u2 * u;  // cubic Hermite
      local = (2 * u3 - 3 * u2 + 1) * pa + (u3 - 2 * u2 + u) * h * wa + (-2 * u3 + 3 * u2) * pb + (u3 - u2) * h * wb;
    } else {  // before the first or after the last reliable centre: its frequency, linearly
      local = a.phase_rad + wa * (t - a.centre_sample);
    }
    const double w = fast_atan2(z[i].imag(), z[i].real());
    const std::int64_t k = K[seg] + std::llround((local - w) / kTwoPi);
    out[i] = kTwoPi * double(k) + w;
  }
  s.ok = true;
  s.message = s.unreliable_frames ? std::to_string(s.unreliable_frames) + " unreliable frames bridged" : "";
  return s;
}

std::size_t count_cycle_slips(const double* est, const double* truth, std::size_t n, std::size_t window) {
  std::size_t slips = 0;
  double ref = 0;
  std::int64_t prev = 0;
  for (std::size_t first = 0, w = 0; first + window <= n; first += window, ++w) {
    double m = 0;
    for (std::size_t i = first; i < first + window; ++i) m += est[i] - truth[i];
    m /= double(window);
    if (w == 0) ref = m;
    const std::int64_t c = std::llround((m - ref) / kTwoPi);
    if (w > 0) slips += std::size_t(std::llabs(c - prev));
    prev = c;
  }
  return slips;
}

}  // namespace radar
