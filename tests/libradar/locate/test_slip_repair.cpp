// Cycle slips of a vertical fall with three or more receivers (libradar/locate/slip_repair.h).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/locate/slip_repair.h"
#include "tests/support.h"

using namespace radar;

namespace {

constexpr double kLambda = 0.0299792458;
constexpr double kNoise_m = 20e-6;  // the smoothed paths' noise at about 10 dB

struct Fall {
  Geometry g;
  std::vector<double> t, truth, paths;  // [M], [M * R]
  std::size_t M = 0, R = 0;
};

// The bundled rig (optionally with a fourth receiver below the others): a 0.2 m fall at 10 kHz
// output rate, exact paths plus white noise.
Fall fall(std::size_t receivers, unsigned seed) {
  Fall f;
  f.g = test::bundled_geometry();
  if (receivers == 4) f.g.rx.push_back(Vec3(1.3, -0.1, 0.4));
  f.R = f.g.rx.size(), f.M = 3000;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, kNoise_m);
  for (std::size_t n = 0; n < f.M; ++n) {
    const double t = n * 1e-4, fall_t = std::max(0.0, t - 0.04);
    const Vec3 p(0, 0, std::max(0.005, 0.205 - 0.5 * 9.81 * fall_t * fall_t));
    f.t.push_back(t);
    for (std::size_t k = 0; k < f.R; ++k) {
      f.truth.push_back(bistatic_path(p, f.g.tx, f.g.rx[k], BedModel{}));
      f.paths.push_back(f.truth.back() + noise(rng));
    }
  }
  return f;
}

// Receiver k gains `turns` from sample c on, through a smoothed ramp of `ramp` samples.
void slip(Fall& f, std::size_t k, std::size_t c, int turns, std::size_t ramp = 5) {
  for (std::size_t n = c; n < f.M; ++n)
    f.paths[n * f.R + k] += turns * kLambda * std::min(1.0, double(n - c + 1) / double(ramp + 1));
}

SlipRepairResult repair(Fall& f) {
  SlipRepairOptions o;
  o.wavelength_m = kLambda;
  LocateOptions lo;
  lo.vertical = true;
  return repair_vertical_slips(f.g, BedModel{}, lo, Vec3(0, 0, 0.205), f.t.data(), f.M, f.paths.data(), o);
}

// Worst path error outside [c, c + ramp]: what a repair leaves is the noise (5 sigma bounds
// 9000 draws with probability 1 - 5e-3) plus the spoiled samples' prediction (z from the
// other receivers: a few sigma too).
double worst_error(const Fall& f, std::size_t c, std::size_t ramp) {
  double worst = 0;
  for (std::size_t n = 0; n < f.M; ++n) {
    if (n >= c && n <= c + ramp) continue;
    for (std::size_t k = 0; k < f.R; ++k) worst = std::max(worst, std::abs(f.paths[n * f.R + k] - f.truth[n * f.R + k]));
  }
  return worst;
}

}  // namespace

TEST_CASE("Slip repair: a fall without slips is left as it is") {
  Fall f = fall(3, 1);
  const std::vector<double> before = f.paths;
  const SlipRepairResult r = repair(f);
  CHECK(r.repaired == 0);
  CHECK_FALSE(r.unrepaired);
  CHECK(r.notes.empty());
  CHECK(f.paths == before);
}

TEST_CASE("Slip repair: one turn lost by one of three receivers is found and undone") {
  for (std::size_t k = 0; k < 3; ++k) {
    Fall f = fall(3, 2 + unsigned(k));
    slip(f, k, 2200, -1);  // near the impact, where the phase runs fastest
    const SlipRepairResult r = repair(f);
    INFO("receiver " << k);
    REQUIRE(r.repaired == 1);
    CHECK(r.notes.front().find("receiver " + std::to_string(k)) != std::string::npos);
    CHECK(r.spoiled_samples <= 7);
    CHECK(worst_error(f, 2200, 6) < 5 * kNoise_m);
  }
}

TEST_CASE("Slip repair: two turns, and two receivers slipping apart, with four receivers") {
  Fall f = fall(4, 7);
  slip(f, 3, 1500, 2);
  slip(f, 1, 2500, -1);
  const SlipRepairResult r = repair(f);
  CHECK(r.repaired == 2);
  CHECK_FALSE(r.unrepaired);
  double worst = 0;
  for (std::size_t n = 0; n < f.M; ++n) {
    if ((n >= 1500 && n <= 1506) || (n >= 2500 && n <= 2506)) continue;
    for (std::size_t k = 0; k < f.R; ++k) worst = std::max(worst, std::abs(f.paths[n * f.R + k] - f.truth[n * f.R + k]));
  }
  CHECK(worst < 5 * kNoise_m);
}

TEST_CASE("Slip repair: a step that is no whole turn is reported, not repaired") {
  // Half a wavelength (an echo's jump, a lateral kick): no slip can explain it.
  Fall f = fall(3, 11);
  for (std::size_t n = 2000; n < f.M; ++n) f.paths[n * f.R + 2] += 0.5 * kLambda;
  const std::vector<double> before = f.paths;
  const SlipRepairResult r = repair(f);
  CHECK(r.repaired == 0);
  CHECK(r.unrepaired);
  CHECK(f.paths == before);
}

TEST_CASE("Slip repair: paths too noisy to tell a turn are not touched") {
  Fall f = fall(3, 13);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 0.05 * kLambda);  // unsmoothed paths at 0 dB
  for (double& d : f.paths) d += noise(rng);
  const std::vector<double> before = f.paths;
  const SlipRepairResult r = repair(f);
  CHECK(r.repaired == 0);
  CHECK(f.paths == before);
  REQUIRE(r.notes.size() == 1);
  CHECK(r.notes.front().find("too noisy") != std::string::npos);
}
