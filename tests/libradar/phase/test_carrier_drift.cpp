// The carrier's drift, fitted on the rests (phase/carrier_drift.h), on synthetic paths: three
// receivers at rest, a motion between the rests that the fit must not look at, white noise of
// a known sigma on every sample (independent = 1).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/phase/carrier_drift.h"

using namespace radar;

namespace {

constexpr std::size_t R = 3, N = 4000;
constexpr double kRate = 1e4, kRefTime = 0.01;  // output samples per second; the rest phase's middle
const double kLength[R] = {2.41, 2.55, 2.63};    // each receiver's path at rest [m]

MotionSummary motion() {
  MotionSummary m;
  m.found = true, m.start_time_s = 0.04, m.stop_time_s = 0.2;
  return m;
}

// Paths read through a carrier drifting at `rate` [1/s] from kRefTime, each receiver's own
// extra slope [m/s] at rest (offsets drifting), noise of `sigma` [m].
Trajectory paths(double rate, double sigma, std::uint32_t seed, const double* own_slope = nullptr) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Trajectory tr;
  const MotionSummary m = motion();
  for (std::size_t i = 0; i < N; ++i) {
    const double t = double(i) / kRate;
    tr.time_s.push_back(t);
    const double moved = t < m.start_time_s ? 0.0 : t < m.stop_time_s ? 0.05 * std::sin(40 * t) : -0.03;  // the fall: anything
    for (std::size_t k = 0; k < R; ++k) {
      const double d = kLength[k] + moved + (own_slope ? own_slope[k] * t : 0.0);
      tr.path_m.push_back(d * (1 + rate * (t - kRefTime)) + noise(rng));
    }
  }
  tr.position_m.resize(N);
  return tr;
}

}  // namespace

TEST_CASE("CarrierDrift: a ramp of the carrier is found on the rests and taken off the paths") {
  // 10 ppm/s over 0.4 s moves a 2.5 m path by 10 um, 10 times the noise. The rate's sigma is
  // sigma / (D sqrt(sum dt^2)) over both rests and the receivers: 1e-6 / (2.5 sqrt(3 x 1900 x
  // 0.19^2 / 12)) = 0.096 ppm/s here (the first rest adds 0.4 % of sum dt^2).
  const double rate = 10e-6, sigma = 1e-6;
  Trajectory tr = paths(rate, sigma, 1);
  CarrierDriftOptions o;
  const CarrierDrift d = fit_carrier_drift(tr, R, motion(), kRefTime, 1, o);
  REQUIRE(d.fitted);
  CHECK(d.applied);
  CHECK(d.sigma_per_s == Approx(0.096e-6).epsilon(0.1));
  CHECK(std::abs(d.rate_per_s - rate) < 3 * d.sigma_per_s);
  CHECK(d.reduced_chi2 < 3);
  CHECK(d.message.find("the carrier drifts") != std::string::npos);
  std::vector<double> raw;
  remove_carrier_drift(d, R, tr, raw, 0, 0);
  // The last rest's paths flat again: their change over it within its noise.
  const double first = tr.path_m[2100 * R], last = tr.path_m[(N - 1) * R];
  CHECK(std::abs(last - first) < 5 * sigma);
}

TEST_CASE("CarrierDrift: the rate's sigma covers its error over many runs") {
  const double rate = 3e-6, sigma = 2e-6;
  double sum2 = 0;
  int within2 = 0;
  const int runs = 200;
  for (int s = 0; s < runs; ++s) {
    const CarrierDrift d = fit_carrier_drift(paths(rate, sigma, std::uint32_t(100 + s)), R, motion(), kRefTime, 1, {});
    const double pull = (d.rate_per_s - rate) / d.sigma_per_s;
    sum2 += pull * pull, within2 += std::abs(pull) < 2;
  }
  // The RMS of 200 N(0, 1) pulls is within 1 +- 0.15 but once in ~10^4.
  CHECK(std::sqrt(sum2 / runs) == Approx(1).margin(0.15));
  CHECK(within2 >= 180);  // 95.4 % expected: 191; 180 is 3.4 binomial sigmas below
}

TEST_CASE("CarrierDrift: paths that drift each their own way at rest are not taken for a carrier drift") {
  // Offsets drifting in one receiver (its rest path moves by 20 um/s, the others not): no one
  // rate explains the three slopes, so nothing is taken off, and the note says so.
  const double own[R] = {20e-6, 0, 0};
  Trajectory tr = paths(0, 1e-6, 2, own);
  const std::vector<double> before = tr.path_m;
  const CarrierDrift d = fit_carrier_drift(tr, R, motion(), kRefTime, 1, {});
  CHECK(d.fitted);
  CHECK_FALSE(d.applied);
  CHECK(d.reduced_chi2 > 3);
  CHECK(d.message.find("not as one carrier drift") != std::string::npos);
  std::vector<double> raw;
  remove_carrier_drift(d, R, tr, raw, 0, 0);
  CHECK(tr.path_m == before);
}

TEST_CASE("CarrierDrift: a steady carrier is left alone, and the fit can be switched off") {
  Trajectory tr = paths(0, 1e-6, 3);
  CHECK_FALSE(fit_carrier_drift(tr, R, motion(), kRefTime, 1, {}).applied);
  CarrierDriftOptions off;
  off.model = false;
  CHECK_FALSE(fit_carrier_drift(paths(20e-6, 1e-6, 4), R, motion(), kRefTime, 1, off).fitted);
  // A recording with no rest long enough: nothing fitted.
  MotionSummary all = motion();
  all.start_time_s = 0.005, all.stop_time_s = 0.395;
  CHECK_FALSE(fit_carrier_drift(tr, R, all, kRefTime, 1, {}).fitted);
}

TEST_CASE("CarrierDrift: its options are validated by name") {
  CarrierDriftOptions o;
  o.min_significance = 1;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("carrier_drift.min_significance"));
  o = CarrierDriftOptions{};
  o.rest_margin_s = -1;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("carrier_drift.rest_margin_s"));
}
