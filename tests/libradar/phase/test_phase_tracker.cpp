#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/phase/phase_tracker.h"
#include "tests/support.h"

using radar::PhaseTracker;

namespace {
// Worst |unwrapped - truth| [rad] over n samples of a steady ramp of `step` rad per sample,
// given in blocks of 65536 (the wrapped input made exactly from the true phase).
double ramp_worst_error(PhaseTracker& t, double step, std::size_t n) {
  const std::size_t block = 65536;
  std::vector<std::complex<double>> z(block);
  std::vector<double> out(block);
  double worst = 0;
  for (std::size_t first = 0; first < n; first += block) {
    const std::size_t count = std::min(block, n - first);
    for (std::size_t i = 0; i < count; ++i) z[i] = std::polar(1.0, std::remainder(step * double(first + i), 2 * M_PI));
    t.process(z.data(), count, 1, out.data(), 1);
    for (std::size_t i = 0; i < count; ++i) worst = std::max(worst, std::abs(out[i] - step * double(first + i)));
  }
  return worst;
}
}  // namespace

TEST_CASE("PhaseTracker: blocks equal one batch call") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  const std::size_t n = 50000;
  std::vector<std::complex<double>> z(n);
  for (std::size_t i = 0; i < n; ++i) z[i] = std::polar(1.0, 0.3 * std::sin(1e-3 * i) * 40 + noise(rng));
  std::vector<double> batch(n), blocks(n);
  PhaseTracker a, b;
  a.process(z.data(), n, 1, batch.data(), 1);
  for (std::size_t first = 0; first < n; first += 777) b.process(&z[first], std::min<std::size_t>(777, n - first), 1, &blocks[first], 1);
  REQUIRE(blocks == batch);  // the same arithmetic per sample: bit-identical
}

TEST_CASE("PhaseTracker: 10^7 samples of a steady ramp do not drift") {
  // 0.9 rad per sample for 10^7 samples: 1.4 million turns. The unwrapped phase is formed
  // from an integer count and the wrapped phase, so its error stays at the rounding of one
  // atan2 and of 2 pi k (k ~ 1.4e6: ~1e-9 rad), not a sum over 10^7 increments.
  PhaseTracker t;
  CHECK(ramp_worst_error(t, 0.9, 10000000) < 1e-6);
}

TEST_CASE("PhaseTracker: steps just below pi per sample (a path rate near lambda fs / 2) unwrap exactly") {
  // The conjugate-product limit: any true step below pi is unwrapped right; above it the
  // phase aliases to the other sense (DESIGN.md §3), which this also pins down.
  for (double step : {0.99 * M_PI, -0.99 * M_PI}) {
    std::vector<std::complex<double>> z(1000);
    for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::polar(1.0, std::remainder(step * double(i), 2 * M_PI));
    std::vector<double> out(z.size());
    PhaseTracker t;
    t.process(z.data(), z.size(), 1, out.data(), 1);
    CHECK(out.back() - out.front() == Approx(step * 999).epsilon(1e-9));
  }
  std::vector<std::complex<double>> z(100);
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::polar(1.0, std::remainder(1.01 * M_PI * double(i), 2 * M_PI));
  std::vector<double> out(z.size());
  PhaseTracker t;
  t.process(z.data(), z.size(), 1, out.data(), 1);
  CHECK(out.back() - out.front() == Approx(-0.99 * M_PI * 99).epsilon(1e-9));  // aliased
}

// ---- the fast rungs: polynomial arctangent and conjugate-product increments ----

namespace {
using radar::PhaseOptions;

PhaseOptions fast_options(PhaseOptions::Method m, std::size_t anchor = 4096) {
  PhaseOptions o;
  o.method = m;
  o.arctan = PhaseOptions::Arctan::Polynomial;
  o.anchor_interval = anchor;
  return o;
}

// A noisy wandering phase (SNR per sample A^2 / (2 sigma^2) = 1 / (2 * 0.05^2) = 23 dB).
std::vector<std::complex<double>> noisy_trace(std::size_t n, std::uint64_t seed, double sigma = 0.05) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<std::complex<double>> z(n);
  for (std::size_t i = 0; i < n; ++i)
    z[i] = std::polar(1.0 + 0.3 * std::sin(1e-4 * i), 12.0 * std::sin(1e-3 * i) + 3e-3 * i) +
           std::complex<double>(noise(rng), noise(rng));
  return z;
}
}  // namespace

TEST_CASE("PhaseTracker: polynomial atan2 stays within its stated error bound") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), logr(-30, 30);
  long double worst = 0;
  auto check = [&](double y, double x) {
    const long double e = std::fabs((long double)radar::fast_atan2(y, x) - std::atan2((long double)y, (long double)x));
    worst = std::max(worst, e);
  };
  for (int i = 0; i < 2000000; ++i) {
    const double r = std::pow(10.0, logr(rng)), a = angle(rng);
    check(r * std::sin(a), r * std::cos(a));
  }
  // The seams of the range reduction: axes, diagonals, tan(pi/8), and just beside them.
  for (double a0 : {0.0, M_PI / 8, M_PI / 4, 3 * M_PI / 8, M_PI / 2, 5 * M_PI / 8, 3 * M_PI / 4, 7 * M_PI / 8, M_PI})
    for (double s : {-1.0, 1.0})
      for (double d : {0.0, 1e-15, -1e-15, 1e-9, -1e-9, 1e-4, -1e-4}) {
        const double a = s * a0 + d;
        check(std::sin(a), std::cos(a));
      }
  check(0.0, 1.0), check(1.0, 0.0), check(0.0, -1.0), check(-1.0, 0.0), check(1e-300, 1.0), check(1.0, 1e-300);
  CHECK(radar::fast_atan2(0.0, 0.0) == 0.0);
  INFO("max |fast_atan2 - atan2| = " << double(worst));
  CHECK(worst <= radar::kFastAtan2MaxError);  // the minimax fit (4.1e-12) plus rounding
}

TEST_CASE("PhaseTracker: fast rungs give the same result in blocks as in one call") {
  const std::size_t n = 50000;
  const auto z = noisy_trace(n, 3, 0.4);  // SNR 5 dB: many increments take the exact path
  for (auto m : {PhaseOptions::Method::Atan2, PhaseOptions::Method::Increments}) {
    PhaseOptions o = fast_options(m, 1000);
    o.block_samples = 100;  // internal blocks that do not align with the caller's
    PhaseTracker a(o), b(o);
    std::vector<double> batch(n), blocks(n);
    a.process(z.data(), n, 1, batch.data(), 1);
    for (std::size_t first = 0; first < n; first += 777)
      b.process(&z[first], std::min<std::size_t>(777, n - first), 1, &blocks[first], 1);
    CHECK(blocks == batch);  // the same arithmetic per sample: bit-identical
    CHECK(a.cycles() == b.cycles());
    b.reset();
    std::vector<double> again(n);
    b.process(z.data(), n, 1, again.data(), 1);
    CHECK(again == batch);  // reset restores the initial state
  }
}

TEST_CASE("PhaseTracker: split real and imaginary arrays, and a strided output, give what the complex samples give") {
  const std::size_t n = 20000;
  const auto z = noisy_trace(n, 4, 0.4);  // SNR 5 dB: the exact increments in most vectors
  std::vector<double> re(n), im(n);
  for (std::size_t i = 0; i < n; ++i) re[i] = z[i].real(), im[i] = z[i].imag();
  for (auto m : {PhaseOptions::Method::Atan2, PhaseOptions::Method::Increments})
    for (auto a : {PhaseOptions::Arctan::Std, PhaseOptions::Arctan::Polynomial}) {
      PhaseOptions o = fast_options(m, 1000);
      o.arctan = a, o.block_samples = 100;
      PhaseTracker c(o), s(o), t(o);
      std::vector<double> complex(n), split(n), strided(2 * n);
      c.process(z.data(), n, 1, complex.data(), 1);
      for (std::size_t first = 0; first < n; first += 777) {
        const std::size_t count = std::min<std::size_t>(777, n - first);
        s.process(&re[first], &im[first], count, &split[first]);
        t.process(&z[first], count, 1, &strided[2 * first], 2);
      }
      CHECK(split == complex);  // the same arithmetic per sample: bit-identical
      CHECK(s.exact_increments() == c.exact_increments());
      bool same = true;
      for (std::size_t i = 0; i < n; ++i) same &= strided[2 * i] == complex[i];
      CHECK(same);
    }
}

TEST_CASE("PhaseTracker: fast rungs agree with std::atan2 on a noisy trace") {
  const std::size_t n = 200000;
  for (double sigma : {0.05, 0.7}) {  // 23 dB and 0 dB per sample
    const auto z = noisy_trace(n, 5, sigma);
    std::vector<double> ref(n), poly(n), inc(n);
    PhaseTracker r, p(fast_options(PhaseOptions::Method::Atan2)), q(fast_options(PhaseOptions::Method::Increments));
    r.process(z.data(), n, 1, ref.data(), 1);
    p.process(z.data(), n, 1, poly.data(), 1);
    q.process(z.data(), n, 1, inc.data(), 1);
    double wp = 0, wi = 0;
    for (std::size_t i = 0; i < n; ++i) wp = std::max(wp, std::abs(poly[i] - ref[i])), wi = std::max(wi, std::abs(inc[i] - ref[i]));
    // Same cycle decisions (no 2 pi jumps) and errors within the stated bounds: per sample
    // for the polynomial; for increments the sum between anchors (4096 * 2.3e-9 = 9.4e-6) of
    // the small-angle errors plus the polynomial's on the exact ones, with rounding of the sum.
    CHECK(wp <= 2 * radar::kFastAtan2MaxError);
    CHECK(wi <= 4096 * (radar::kIncrementMaxError + radar::kFastAtan2MaxError) + 1e-9);
    CHECK(p.cycles() == r.cycles());
    if (sigma > 0.5) CHECK(q.exact_increments() > n / 2);  // noise beyond the small-angle range
  }
}

TEST_CASE("PhaseTracker: the small-angle increment stays within its stated error") {
  PhaseTracker t(fast_options(PhaseOptions::Method::Increments, 10000000));
  double worst = 0;
  const double tmax = std::atan(radar::kIncrementMaxTan);
  for (int i = -2000; i <= 2000; ++i) {
    const double step = tmax * i / 2000.0;
    const std::complex<double> z[2] = {std::polar(2.0, 0.3), std::polar(0.5, 0.3 + step)};
    double out[2];
    t.reset();
    t.process(z, 2, 1, out, 1);
    worst = std::max(worst, std::abs((out[1] - out[0]) - step));
    CHECK(t.exact_increments() == 0);  // all within the small-angle range
  }
  INFO("max small-angle increment error " << worst);
  CHECK(worst <= radar::kIncrementMaxError);  // Pade remainder 0.0229 tan^7(step), plus rounding
}

TEST_CASE("PhaseTracker: increments over 10^7 samples do not drift") {
  // 0.05 rad per sample (small-angle path, each increment 1.8e-11 off, always in the same
  // sense): without the anchors 10^7 of them would drift 1.8e-4 rad; with an anchor every
  // 4096 samples the error stays below 4096 * 1.8e-11 = 7.5e-8 plus the rounding of 2 pi k
  // (k ~ 8e4). 0.9 rad per sample takes the exact path.
  for (double step : {0.05, -0.9}) {
    PhaseTracker t(fast_options(PhaseOptions::Method::Increments));
    const double worst = ramp_worst_error(t, step, 10000000);
    INFO("step " << step << ": worst " << worst);
    CHECK(worst < 2e-7);
  }
}

TEST_CASE("PhaseTracker: increments unwrap steps just below pi and alias above it") {
  for (double step : {0.99 * M_PI, -0.99 * M_PI, 1.01 * M_PI}) {
    std::vector<std::complex<double>> z(1000);
    for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::polar(1.0, std::remainder(step * double(i), 2 * M_PI));
    std::vector<double> out(z.size());
    PhaseTracker t(fast_options(PhaseOptions::Method::Increments, 64));
    t.process(z.data(), z.size(), 1, out.data(), 1);
    const double expect = (step > M_PI ? step - 2 * M_PI : step) * 999;
    CHECK(out.back() - out.front() == Approx(expect).epsilon(1e-9));  // exact up to the polynomial's 1e-11
  }
}

TEST_CASE("PhaseTracker: every invalid option is a config error naming its field") {
  auto bad = [](auto change) { return radar::test::construction_error<PhaseTracker, PhaseOptions>(change); };
  CHECK_THAT(bad([](PhaseOptions& o) { o.method = PhaseOptions::Method(7); }), Catch::Contains("phase.method"));
  CHECK_THAT(bad([](PhaseOptions& o) { o.arctan = PhaseOptions::Arctan(7); }), Catch::Contains("phase.arctan"));
  CHECK_THAT(bad([](PhaseOptions& o) { o.anchor_interval = 0; }), Catch::Contains("phase.anchor_interval"));
  CHECK_THAT(bad([](PhaseOptions& o) { o.anchor_interval = 10000001; }), Catch::Contains("phase.anchor_interval"));
  CHECK_THAT(bad([](PhaseOptions& o) { o.block_samples = 15; }), Catch::Contains("phase.block_samples"));
  CHECK_THAT(bad([](PhaseOptions& o) { o.block_samples = (1u << 20) + 1; }), Catch::Contains("phase.block_samples"));
  CHECK_NOTHROW(PhaseTracker(PhaseOptions{}));
}

TEST_CASE("PhaseTracker: ns per sample of each rung", "[.bench]") {
  // Hidden (run with "[.bench]"): prints, never asserts on time. Budget for 300x real time
  // with 3 receivers at 200 kHz: 1 / (300 * 6e5) s = 5.6 ns per receiver-sample in total.
  // Blocks of 4096 samples (cache-resident, as the pipeline's read blocks), best of 7 runs.
  const std::size_t block = 4096, blocks = 512, reps = 7;
  const auto z = noisy_trace(block, 9, 0.01);
  std::vector<double> out(block), re(block), im(block);
  for (std::size_t i = 0; i < block; ++i) re[i] = z[i].real(), im[i] = z[i].imag();
  double sink = 0;
  auto time_ns = [&](auto&& run) {
    double best = 1e30;
    for (std::size_t k = 0; k < reps; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t b = 0; b < blocks; ++b) run();
      const auto t1 = std::chrono::steady_clock::now();
      best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / double(block * blocks));
      sink += out[block - 1];
    }
    return best;
  };
  struct Rung { const char* name; PhaseOptions opt; };
  const Rung rungs[] = {{"Atan2 + std::atan2", PhaseOptions{}},
                        {"Atan2 + polynomial", fast_options(PhaseOptions::Method::Atan2)},
                        {"Increments (polynomial anchors)", fast_options(PhaseOptions::Method::Increments)}};
  for (const auto& r : rungs) {
    PhaseTracker t(r.opt);
    const double ns = time_ns([&] { t.process(z.data(), block, 1, out.data(), 1); });
    std::printf("PhaseTracker bench: %-34s %6.2f ns/sample (%5.0fx real time for 3 x 200 kHz)\n", r.name, ns,
                1e9 / (ns * 6e5));
  }
  const double ns_block = time_ns([&] { radar::fast_atan2_block(im.data(), re.data(), block, out.data()); });
  const double ns_std = time_ns([&] {
    for (std::size_t i = 0; i < block; ++i) out[i] = std::atan2(im[i], re[i]);
  });
  std::printf("PhaseTracker bench: %-34s %6.2f ns/sample\n", "fast_atan2_block alone", ns_block);
  std::printf("PhaseTracker bench: %-34s %6.2f ns/sample\n", "std::atan2 loop alone", ns_std);
  CHECK(std::isfinite(sink));
}
