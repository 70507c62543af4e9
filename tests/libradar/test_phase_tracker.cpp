#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "libradar/phase_tracker.h"

using radar::PhaseTracker;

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
  const std::size_t n = 10000000, block = 65536;
  const double step = 0.9;
  std::vector<std::complex<double>> z(block);
  std::vector<double> out(block);
  PhaseTracker t;
  double worst = 0;
  for (std::size_t first = 0; first < n; first += block) {
    const std::size_t count = std::min(block, n - first);
    for (std::size_t i = 0; i < count; ++i) z[i] = std::polar(1.0, std::remainder(step * double(first + i), 2 * M_PI));
    t.process(z.data(), count, 1, out.data(), 1);
    for (std::size_t i = 0; i < count; ++i) worst = std::max(worst, std::abs(out[i] - step * double(first + i)));
  }
  CHECK(worst < 1e-6);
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
