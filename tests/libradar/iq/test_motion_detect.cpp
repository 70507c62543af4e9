#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/iq/motion_detect.h"

using namespace radar;

TEST_CASE("MotionDetect: finds the release and the stop of a fall") {
  // Block means every 50 us; phase of a free fall from 0.05 s, stopping at 0.3 s; noise as
  // 10-sample means at 30 dB.
  std::mt19937_64 rng(9);
  const double block = 50e-6, sigma = 0.5 / std::sqrt(2 * 1000.0) / std::sqrt(10.0);
  std::normal_distribution<double> noise(0, sigma);
  const std::size_t nb = std::size_t(0.4 / block), R = 3;
  std::vector<double> b(nb * R * 2);
  for (std::size_t i = 0; i < nb; ++i) {
    const double t = i * block, tau = std::clamp(t - 0.05, 0.0, 0.25);
    for (std::size_t k = 0; k < R; ++k) {
      const double phi = 2 * M_PI * (0.5 * 9.81 * tau * tau) / 0.03 * (1 + 0.2 * k);
      b[(i * R + k) * 2] = 0.5 * std::cos(phi) + 0.1 + noise(rng);
      b[(i * R + k) * 2 + 1] = 0.5 * std::sin(phi) - 0.2 + noise(rng);
    }
  }
  const auto d = detect_motion(b, R, block, MotionDetectOptions{});
  REQUIRE(d.found);
  // The first resolvable displacement comes a few ms after the release (the fall moves 5 um
  // in the first ms); the stop is abrupt.
  CHECK(d.start_block * block > 0.05);
  CHECK(d.start_block * block < 0.058);
  CHECK(d.stop_block * block == Approx(0.30).margin(1e-3));
  CHECK(d.reference_blocks * block < 0.05);
}

TEST_CASE("MotionDetect: a recording at rest has no motion") {
  std::mt19937_64 rng(10);
  std::normal_distribution<double> noise(0, 0.01);
  std::vector<double> b(8000 * 3 * 2);
  for (auto& v : b) v = 0.3 + noise(rng);
  CHECK_FALSE(detect_motion(b, 3, 50e-6, MotionDetectOptions{}).found);
}
