#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdio>
#include <random>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/phase/doppler.h"
#include "libradar/phase/phase_tracker.h"
#include "tests/support.h"

using radar::DopplerAnalyzer;
using radar::DopplerFrame;
using radar::DopplerOptions;
using cd = std::complex<double>;

namespace {
// Per-sample SNR A^2 / (2 sigma^2) (DESIGN.md §3) -> sigma per component for A = 1.
double sigma_for_snr_db(double snr_db) { return std::sqrt(0.5 / std::pow(10.0, snr_db / 10)); }

void add_noise(std::vector<cd>& z, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, sigma);
  for (auto& v : z) v += cd(g(rng), g(rng));
}

// A falling sphere seen by one receiver: path rate growing linearly, v(t) = a t, up to
// a T = 3 m/s; phase = 2 pi / lambda * a t^2 / 2 (grows as the path lengthens).
struct Fall {
  double fs = 200e3, lambda = 0.03, accel = 15, duration = 0.2;
  std::vector<double> phase;
  std::vector<cd> z;
  Fall() {
    const std::size_t n = std::size_t(duration * fs);
    phase.resize(n), z.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double t = i / fs;
      phase[i] = 2 * M_PI / lambda * 0.5 * accel * t * t + 0.3;
      z[i] = std::polar(1.0, phase[i]);
    }
  }
};
}  // namespace

TEST_CASE("Doppler: frequency, sign and path rate of a tone") {
  DopplerOptions o;
  for (double f : {-2345.6, 133.3, 40e3}) {
    std::vector<cd> z(4096);
    for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::polar(2.0, 2 * M_PI * f * double(i) / o.sample_rate_hz + 1.0);
    DopplerAnalyzer a(o);
    std::vector<DopplerFrame> fr(a.max_frames(z.size()));
    fr.resize(a.process(z.data(), z.size(), fr.data()));
    REQUIRE(fr.size() == (4096 - 1024) / 256 + 1);
    for (const auto& x : fr) {
      CHECK(x.frequency_hz == Approx(f).margin(1e-6));  // noiseless: ML is exact to rounding
      CHECK(x.path_rate_mps == Approx(o.wavelength_m * f).margin(1e-8));  // phase grows -> path lengthens
      CHECK(x.amplitude == Approx(2.0).epsilon(1e-9));
      // phase at the centre sample first + 511.5
      const double expect = std::remainder(2 * M_PI * f * x.centre_sample / o.sample_rate_hz + 1.0, 2 * M_PI);
      CHECK(std::abs(std::remainder(x.phase_rad - expect, 2 * M_PI)) < 1e-6);
      CHECK(x.reliable);
    }
  }
}

TEST_CASE("Doppler: blocks give the frames of one call") {
  Fall s;
  add_noise(s.z, sigma_for_snr_db(3), 31);
  DopplerOptions o;
  DopplerAnalyzer a(o), b(o);
  std::vector<DopplerFrame> fa(a.max_frames(s.z.size())), fb;
  fa.resize(a.process(s.z.data(), s.z.size(), fa.data()));
  std::vector<DopplerFrame> tmp(b.max_frames(1000));
  for (std::size_t first = 0; first < s.z.size(); first += 1000) {
    const std::size_t n = std::min<std::size_t>(1000, s.z.size() - first);
    const std::size_t w = b.process(&s.z[first], n, tmp.data());
    fb.insert(fb.end(), tmp.begin(), tmp.begin() + w);
  }
  REQUIRE(fa.size() == fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k) {
    CHECK(fa[k].frequency_hz == fb[k].frequency_hz);  // same frames, same arithmetic: bit-identical
    CHECK(fa[k].phase_rad == fb[k].phase_rad);
    CHECK(fa[k].centre_sample == fb[k].centre_sample);
  }
}

TEST_CASE("Doppler: frequency error near the Cramer-Rao bound for a tone in a frame") {
  // 400 independent frames (hop = N) of a tone at per-sample SNR 0 and 10 dB: the RMS error
  // must be within 25 % of the bound (the RMS of 400 draws scatters by 1 / sqrt(800) = 3.5 %;
  // the ML estimate is efficient above the threshold, frame SNR here >= 24 dB), and the
  // reported per-frame sigma (from the estimated SNR) within 15 % of the true bound.
  for (double snr_db : {0.0, 10.0}) {
    for (std::size_t N : {256u, 1024u}) {
      DopplerOptions o;
      o.frame_samples = N, o.hop_samples = N;
      const std::size_t frames = 400, n = N * frames;
      const double f = 123.4;
      std::vector<cd> z(n);
      for (std::size_t i = 0; i < n; ++i) z[i] = std::polar(1.0, 2 * M_PI * f * double(i) / o.sample_rate_hz);
      add_noise(z, sigma_for_snr_db(snr_db), 32 + N);
      DopplerAnalyzer a(o);
      std::vector<DopplerFrame> fr(a.max_frames(n));
      fr.resize(a.process(z.data(), n, fr.data()));
      REQUIRE(fr.size() == frames);
      double se = 0, sig = 0;
      for (const auto& x : fr) se += (x.frequency_hz - f) * (x.frequency_hz - f), sig += x.frequency_sigma_hz;
      const double rms = std::sqrt(se / frames), crb = radar::tone_frequency_crb_hz(std::pow(10.0, snr_db / 10), N, o.sample_rate_hz);
      std::printf("Doppler: SNR %4.1f dB, N %4zu: RMS frequency error %.4f Hz, CRB %.4f Hz (efficiency %.2f)\n", snr_db,
                  N, rms, crb, (crb * crb) / (rms * rms));
      CHECK(rms < 1.25 * crb);
      CHECK(rms > 0.8 * crb);  // a bound: below it, the test itself would be wrong
      CHECK(sig / frames == Approx(crb).epsilon(0.15));
    }
  }
}

TEST_CASE("Doppler: aided unwrapping has no cycle slips where plain unwrapping slips (falling sphere, 0-10 dB)") {
  // Slips: the mean error over 200-sample windows jumping by whole turns (count_cycle_slips).
  // Aided: the frame phases have the coherent SNR of 1024 samples (>= 30 dB) and the Hermite
  // prediction between them is exact for a chirp, so the predicted phase is within ~0.05 rad
  // and the nearest cycle count never moves by a turn: 0 slips at every SNR. Plain
  // sample-to-sample unwrapping slips whenever the noise difference of two samples exceeds pi.
  for (double snr_db : {0.0, 3.0, 6.0, 10.0}) {
    Fall s;
    add_noise(s.z, sigma_for_snr_db(snr_db), 40 + std::uint64_t(snr_db));
    const std::size_t n = s.z.size();
    std::vector<double> plain(n), aided(n);
    radar::PhaseTracker t;
    t.process(s.z.data(), n, 1, plain.data(), 1);
    DopplerOptions o;
    o.wavelength_m = s.lambda;
    std::vector<DopplerFrame> frames;
    const auto sum = radar::doppler_unwrap(s.z.data(), n, o, aided.data(), &frames);
    REQUIRE(sum.ok);
    const std::size_t sp = radar::count_cycle_slips(plain.data(), s.phase.data(), n, 200);
    const std::size_t sa = radar::count_cycle_slips(aided.data(), s.phase.data(), n, 200);
    double rate_err = 0;
    for (const auto& f : frames) {
      const double t_s = f.centre_sample / s.fs;
      rate_err = std::max(rate_err, std::abs(f.path_rate_mps - s.accel * t_s));
    }
    std::printf("Doppler: SNR %4.1f dB: slips plain %zu, Doppler-aided %zu; frame SNR %.1f-%.1f dB; max path-rate error %.4f m/s\n",
                snr_db, sp, sa, sum.min_frame_snr_db, sum.max_frame_snr_db, rate_err);
    CHECK(sa == 0);
    if (snr_db <= 3) CHECK(sp > 0);  // where the plain rung fails
    CHECK(sum.unreliable_frames == 0);
    // path rate: frequency CRB at 0 dB, N 1024 is 2.4 Hz = 0.07 m/s; 5 sigma
    CHECK(rate_err < 5 * 0.07);
  }
}

TEST_CASE("Doppler: shorter than a frame falls back to plain unwrapping") {
  std::vector<cd> z(100);
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::polar(1.0, 0.5 * double(i));
  std::vector<double> out(z.size());
  const auto s = radar::doppler_unwrap(z.data(), z.size(), DopplerOptions{}, out.data());
  CHECK_FALSE(s.ok);
  CHECK_THAT(s.message, Catch::Contains("shorter than one frame"));
  CHECK(out.back() == Approx(0.5 * 99).epsilon(1e-12));  // PhaseTracker's result
}

TEST_CASE("Doppler: every invalid option is a config error naming its field") {
  auto bad = [](auto change) { return radar::test::construction_error<DopplerAnalyzer, DopplerOptions>(change); };
  using O = DopplerOptions;
  CHECK_THAT(bad([](O& o) { o.sample_rate_hz = 0; }), Catch::Contains("doppler.sample_rate_hz"));
  CHECK_THAT(bad([](O& o) { o.wavelength_m = 0; }), Catch::Contains("doppler.wavelength_m"));
  CHECK_THAT(bad([](O& o) { o.wavelength_m = 11; }), Catch::Contains("doppler.wavelength_m"));
  CHECK_THAT(bad([](O& o) { o.frame_samples = 15; }), Catch::Contains("doppler.frame_samples"));
  CHECK_THAT(bad([](O& o) { o.frame_samples = (1u << 20) + 1; }), Catch::Contains("doppler.frame_samples"));
  CHECK_THAT(bad([](O& o) { o.hop_samples = 0; }), Catch::Contains("doppler.hop_samples"));
  CHECK_THAT(bad([](O& o) { o.hop_samples = 1025; }), Catch::Contains("doppler.hop_samples"));
  CHECK_THAT(bad([](O& o) { o.zero_pad = 0; }), Catch::Contains("doppler.zero_pad"));
  CHECK_THAT(bad([](O& o) { o.zero_pad = 17; }), Catch::Contains("doppler.zero_pad"));
  CHECK_THAT(bad([](O& o) { o.refine_iterations = -1; }), Catch::Contains("doppler.refine_iterations"));
  CHECK_THAT(bad([](O& o) { o.refine_iterations = 11; }), Catch::Contains("doppler.refine_iterations"));
  CHECK_THAT(bad([](O& o) { o.min_frame_snr_db = -21; }), Catch::Contains("doppler.min_frame_snr_db"));
  CHECK_THAT(bad([](O& o) { o.min_frame_snr_db = 61; }), Catch::Contains("doppler.min_frame_snr_db"));
  CHECK_NOTHROW(DopplerAnalyzer(DopplerOptions{}));
}

TEST_CASE("Doppler: the slip counter counts persistent whole-turn jumps only") {
  std::vector<double> truth(10000), est(10000);
  std::mt19937_64 rng(50);
  std::normal_distribution<double> g(0, 1.0);  // per-sample noise of 1 rad is not a slip
  for (std::size_t i = 0; i < truth.size(); ++i) {
    truth[i] = 1e-3 * double(i * i);
    est[i] = truth[i] + g(rng) + 0.7 + (i >= 3000 ? 2 * M_PI : 0) + (i >= 7000 ? -4 * M_PI : 0);
  }
  CHECK(radar::count_cycle_slips(est.data(), truth.data(), est.size(), 200) == 3);  // +1, then -2 turns
  CHECK(radar::count_cycle_slips(truth.data(), truth.data(), truth.size(), 200) == 0);
}
