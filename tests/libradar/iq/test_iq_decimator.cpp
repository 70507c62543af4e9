#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/iq/iq_decimator.h"
#include "tests/support.h"

using radar::IqDecimator;
using radar::IqDecimatorOptions;
using cd = std::complex<double>;

namespace {
IqDecimatorOptions options(int factor, double cutoff_hz, double transition_hz, double db = 80) {
  IqDecimatorOptions o;
  o.sample_rate_hz = 200e3;
  o.factor = factor;
  o.cutoff_hz = cutoff_hz;
  o.transition_hz = transition_hz;
  o.stopband_db = db;
  return o;
}

// All outputs of a stream given in blocks of `block` samples (0: one call), then flushed.
std::vector<cd> decimate(IqDecimator& d, const std::vector<cd>& x, std::size_t block = 0) {
  std::vector<cd> y;
  std::vector<cd> out;
  if (block == 0) block = x.size();
  for (std::size_t first = 0; first < x.size(); first += block) {
    const std::size_t n = std::min(block, x.size() - first);
    out.resize(d.max_output(n));
    const std::size_t w = d.process(&x[first], n, out.data());
    REQUIRE(w <= out.size());
    y.insert(y.end(), out.begin(), out.begin() + w);
  }
  out.resize(d.max_flush());
  const std::size_t w = d.flush(out.data());
  REQUIRE(w <= out.size());
  y.insert(y.end(), out.begin(), out.begin() + w);
  return y;
}

std::vector<cd> chirp(std::size_t n, double fs, double f0, double rate_hz_per_s, double amp = 1.0) {
  std::vector<cd> z(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = i / fs;
    z[i] = std::polar(amp, 2 * M_PI * (f0 * t + 0.5 * rate_hz_per_s * t * t) + 0.4);
  }
  return z;
}
}  // namespace

TEST_CASE("IqDecimator: blocks equal one call and the stream gives ceil(N / D) outputs") {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0, 0.3);
  const std::size_t n = 30011;
  std::vector<cd> x = chirp(n, 200e3, 50, 2000);
  for (auto& v : x) v += cd(g(rng), g(rng));
  for (int D : {1, 7, 100}) {
    IqDecimator a(options(D, 300, 600)), b(options(D, 300, 600));
    const auto batch = decimate(a, x);
    CHECK(batch.size() == (n + D - 1) / D);
    for (std::size_t block : {1, 97, 5000}) {
      b.reset();
      CHECK(decimate(b, x, block) == batch);  // internal frames do not depend on the blocks: bit-identical
    }
  }
}

TEST_CASE("IqDecimator: output j is the filter centred on input j D (direct convolution, held ends)") {
  const std::size_t n = 12345;
  const int D = 10;
  std::mt19937_64 rng(22);
  std::normal_distribution<double> g(0, 1);
  std::vector<cd> x(n);
  for (auto& v : x) v = cd(g(rng), g(rng));
  IqDecimator d(options(D, 1000, 2000, 60));
  const auto y = decimate(d, x, 1000);
  const auto& h = d.design().taps;
  const long half = long(h.size() - 1) / 2;
  double worst = 0;
  for (std::size_t j = 0; j < y.size(); ++j) {
    cd ref = 0;
    for (long k = 0; k < long(h.size()); ++k) {
      const long i = std::clamp<long>(long(j) * D + half - k, 0, long(n) - 1);
      ref += h[k] * x[i];
    }
    worst = std::max(worst, std::abs(y[j] - ref));
  }
  CHECK(worst < 1e-12);  // FFT rounding ~ eps log2(L) times the input size (~1): 1e-14
}

TEST_CASE("IqDecimator: a chirp inside the passband comes out at its own time, within the ripple") {
  // 20 Hz to 250 Hz in 0.5 s (a falling sphere's Doppler at lambda 3 cm), passband 300 Hz: the
  // output j must be z(j D) to within the passband ripple (1e-4 at 80 dB) plus the chirp's
  // curvature over the filter (h symmetric: second order, (2 pi rate) t^2 / 2 averaged over
  // the window, < 1e-5 here). The ends hold the first/last sample, which is exact only for
  // DC: skip one filter length at each end.
  const double fs = 200e3;
  const std::size_t n = 100000;
  const int D = 20;
  const auto x = chirp(n, fs, 20, 460);
  IqDecimator d(options(D, 300, 1500));
  const auto y = decimate(d, x, 4096);
  const std::size_t skip = d.design().taps.size() / D + 1;
  double worst = 0;
  for (std::size_t j = skip; j + skip < y.size(); ++j) worst = std::max(worst, std::abs(y[j] - x[j * D]));
  INFO("taps " << d.design().taps.size() << ", worst " << worst);
  CHECK(worst < 2 * d.design().ripple);
}

TEST_CASE("IqDecimator: passband ripple and stopband attenuation of the designed filter") {
  for (double db : {40.0, 80.0, 120.0}) {
    const auto opt = options(10, 2000, 3000, db);
    const auto des = radar::design_low_pass(opt);
    double pass = 0, stop = 0;
    for (int i = 0; i <= 400; ++i) {
      const double f = 0.5 * opt.sample_rate_hz * i / 400.0;  // [0, fs/2]
      cd H = 0;
      const double half = 0.5 * double(des.taps.size() - 1);
      for (std::size_t k = 0; k < des.taps.size(); ++k)
        H += des.taps[k] * std::polar(1.0, -2 * M_PI * f / opt.sample_rate_hz * (double(k) - half));
      if (f <= opt.cutoff_hz) pass = std::max(pass, std::abs(std::abs(H) - 1));
      if (f >= opt.cutoff_hz + opt.transition_hz) stop = std::max(stop, std::abs(H));
    }
    INFO(db << " dB: " << des.taps.size() << " taps, passband ripple " << pass << ", stopband " << stop);
    // Kaiser's length formula is empirical (about +-1 dB); the DC normalisation moves the
    // passband ripple by up to one ripple: allow twice the design ripple.
    CHECK(pass <= 2 * des.ripple);
    CHECK(stop <= 2 * des.ripple);
  }
}

TEST_CASE("IqDecimator: white noise variance falls by the filter's bandwidth ratio") {
  // Complex white noise sigma^2 per component: the output variance per component is
  // sigma^2 sum h^2, and sum h^2 lies between the passband and stopband bandwidth ratios
  // 2 cutoff / fs and 2 (cutoff + transition) / fs (ideal brick-wall at either edge).
  const double fs = 200e3, sigma = 1.0;
  const int D = 50;
  const auto opt = options(D, 800, 1000);
  std::mt19937_64 rng(23);
  std::normal_distribution<double> g(0, sigma);
  const std::size_t n = 4000000;
  std::vector<cd> x(n);
  for (auto& v : x) v = cd(g(rng), g(rng));
  IqDecimator d(opt);
  const auto y = decimate(d, x, 65536);
  const std::size_t skip = d.design().taps.size() / D + 1;
  double var = 0;
  std::size_t m = 0;
  for (std::size_t j = skip; j + skip < y.size(); ++j, ++m) var += 0.5 * std::norm(y[j]);
  var /= double(m);
  const double expect = sigma * sigma * d.design().noise_gain;
  INFO("noise gain " << d.design().noise_gain << " (SNR gain " << -10 * std::log10(d.design().noise_gain)
                     << " dB), measured variance ratio " << var / (sigma * sigma) << " over " << m << " outputs");
  // The outputs (rate fs / D = 4 kHz, bandwidth 2 x 1.3 kHz) are nearly independent: the
  // variance estimate of 2m components has relative std sqrt(1 / m); allow 5 of them.
  CHECK(std::abs(var / expect - 1) < 5 / std::sqrt(double(m)));
  CHECK(d.design().noise_gain >= 2 * opt.cutoff_hz / fs);
  CHECK(d.design().noise_gain <= 2 * (opt.cutoff_hz + opt.transition_hz) / fs);
}

TEST_CASE("IqDecimator: every invalid option is a config error naming its field") {
  auto bad = [](auto change) { return radar::test::construction_error<IqDecimator, IqDecimatorOptions>(change); };
  using O = IqDecimatorOptions;
  CHECK_THAT(bad([](O& o) { o.sample_rate_hz = 0.5; }), Catch::Contains("decimator.sample_rate_hz"));
  CHECK_THAT(bad([](O& o) { o.sample_rate_hz = 2e9; }), Catch::Contains("decimator.sample_rate_hz"));
  CHECK_THAT(bad([](O& o) { o.factor = 0; }), Catch::Contains("decimator.factor"));
  CHECK_THAT(bad([](O& o) { o.factor = 1001; }), Catch::Contains("decimator.factor"));
  CHECK_THAT(bad([](O& o) { o.cutoff_hz = 0; }), Catch::Contains("decimator.cutoff_hz"));
  CHECK_THAT(bad([](O& o) { o.cutoff_hz = 10e3; }), Catch::Contains("decimator.cutoff_hz"));  // >= fs / 2D
  CHECK_THAT(bad([](O& o) { o.transition_hz = 0; }), Catch::Contains("decimator.transition_hz"));
  CHECK_THAT(bad([](O& o) { o.transition_hz = 9500; }), Catch::Contains("decimator.transition_hz"));
  CHECK_THAT(bad([](O& o) { o.transition_hz = 0.01; }), Catch::Contains("decimator.transition_hz"));  // > 2^18 taps
  CHECK_THAT(bad([](O& o) { o.stopband_db = 19; }), Catch::Contains("decimator.stopband_db"));
  CHECK_THAT(bad([](O& o) { o.stopband_db = 151; }), Catch::Contains("decimator.stopband_db"));
  CHECK_NOTHROW(IqDecimator(IqDecimatorOptions{}));
}
