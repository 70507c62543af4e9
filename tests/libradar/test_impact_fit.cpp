#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/impact_fit.h"

using namespace radar;

namespace {
// Free fall from rest at z0 released at tr, then a stop at the contact height.
Trajectory parabola(double z0, double tr, double zc, double g, double fs, double dur, double sigma, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  Trajectory t;
  for (std::size_t n = 0; n < std::size_t(dur * fs); ++n) {
    const double time = n / fs, tau = std::max(0.0, time - tr);
    const double z = std::max(zc - 0.02, z0 - 0.5 * g * tau * tau);
    t.time_s.push_back(time);
    t.position_m.push_back(Vec3(0, 0, z + noise(rng)));
    t.velocity_mps.push_back(Vec3(0, 0, z > zc - 0.02 ? -g * tau : 0.0));
  }
  return t;
}
}  // namespace

TEST_CASE("ImpactFit: recovers a known parabola's speed at contact") {
  Scene s;
  s.initial_position_m = {0, 0, 0.305};
  s.projectile_radius_m = 0.005;
  const double g = 9.81, h = 0.3, truth = std::sqrt(2 * g * h), sigma = 1e-4;
  int within = 0;
  const int runs = 20;
  for (int seed = 0; seed < runs; ++seed) {
    const Trajectory t = parabola(0.305, 0.05, 0.005, g, 20000, 0.35, sigma, seed);
    const ImpactResult r = fit_impact(t, 0.05, s, 1, ImpactFitOptions{});
    REQUIRE(r.found);
    CHECK(r.time_s == Approx(0.05 + std::sqrt(2 * h / g)).margin(1e-5));
    // sigma_v = sqrt(12 sigma^2 / (N T^2)) with g known (DESIGN.md §3): ~2.3e-5 m/s here.
    CHECK(r.speed_sigma_mps < 4e-5);
    within += std::abs(r.speed_mps - truth) < 2 * r.speed_sigma_mps;
  }
  // An honest sigma covers the truth at 2 sigma in ~95 % of runs: at least 15 of 20 (the
  // binomial tail below 15 is under 1 %).
  CHECK(within >= 15);
}

TEST_CASE("ImpactFit: release at the surface gives a speed near zero, not an error") {
  Scene s;
  s.initial_position_m = {0, 0, 0.005};
  s.projectile_radius_m = 0.005;
  const Trajectory t = parabola(0.005, 0.05, 0.005, 9.81, 20000, 0.2, 1e-5, 1);
  const ImpactResult r = fit_impact(t, 0.05, s, 1, ImpactFitOptions{});
  REQUIRE(r.found);
  CHECK(r.speed_mps < 0.0025);
}

TEST_CASE("ImpactFit: no contact is reported as not found") {
  Scene s;
  s.initial_position_m = {0, 0, 0.3};
  s.bed_surface_z_m = -1.0;
  const Trajectory t = parabola(0.3, 0.01, -2, 9.81, 20000, 0.1, 1e-5, 2);
  CHECK_FALSE(fit_impact(t, 0.01, s, 1, ImpactFitOptions{}).found);
}
