#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/dem/pressure_profile.h"
#include "tests/libradar/dem/dem_support.h"

using namespace radar;

namespace {

constexpr double kR = 1.5e-3, kCell = 2.85e-3, kD = 10e-3;  // beads; the sphere's diameter
constexpr double kXi = 2 * kD / 5;                            // the study's decay length

// A sphere (type 2) falling at 1 m/s through a bed of fresh random packings, one every 2 ms:
// below its front the beads' velocities are Maxwellian with T = T0 exp(-(z_front - z) / xi)
// (p_k = 3 rho T: after the kernel, still exactly exponential once its support lies below the
// front), beside and above it T0.
std::vector<DumpFrame> falling_sphere(std::uint64_t seed, double xi) {
  std::vector<DumpFrame> frames;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  for (int n = 0; n <= 10; ++n) {
    const double t = 2e-3 * n, zi = 0.05 - 1.0 * t, front = zi - kD / 2, t0 = 0.05;  // T0 [m^2/s^2]
    std::vector<test::Particle> ps;
    for (auto p : test::stratified_packing(11 * kCell, 22 * kCell, kCell, kR, 92, seed * 100 + n)) {
      if (std::hypot(p.x, p.y, p.z - zi) < kD / 2 + kR) continue;  // inside the sphere
      const double s = std::sqrt(p.z < front ? t0 * std::exp(-(front - p.z) / xi) : t0);
      p.vx = s * g(rng), p.vy = s * g(rng), p.vz = s * g(rng);
      ps.push_back(p);
    }
    test::Particle sphere;
    sphere.id = 100000, sphere.type = 2, sphere.z = zi, sphere.vz = -1, sphere.radius = kD / 2, sphere.mass = 4e-3;
    ps.push_back(sphere);
    frames.push_back(test::to_frame(ps, t));
  }
  return frames;
}

FieldsFile pressure_fields(std::uint64_t seed, double xi = kXi) {
  FieldsOptions o;
  o.axis_x_m = o.axis_y_m = 0, o.intruder_type = 2;
  return test::fields_of(falling_sphere(seed, xi), o);
}

}  // namespace

TEST_CASE("DEM pressure: a known decay gives xi with an honest sigma") {
  double pull2 = 0;
  const int seeds = 4;
  for (int seed = 1; seed <= seeds; ++seed) {
    const FieldsFile f = pressure_fields(seed);
    const PressureProfile p = analyse_pressure(f, {});
    INFO("seed " << seed << ": xi " << p.decay_length_m << " +- " << p.decay_length_sigma_m << " over "
                 << p.frames_fitted << " frames, z' " << p.fit_from_m << " to " << p.fit_to_m);
    CHECK(p.sector_width_m == kD);  // the intruder's diameter, from its radius
    CHECK(p.frames_fitted == 11);
    CHECK(p.fit_from_m < -kD / 2);  // ahead of the sphere's front
    CHECK(p.fit_to_m < p.fit_from_m - kXi);  // over a decay length at least, to the floor
    CHECK(std::abs(p.decay_length_m - kXi) < 4 * p.decay_length_sigma_m);  // 4 sigma: 1 in 16 000
    pull2 += std::pow((p.decay_length_m - kXi) / p.decay_length_sigma_m, 2);
    const std::size_t nm = p.z_prime_m.size();
    REQUIRE(p.scaled.size() == f.frames() * nm);
    double top = 0;
    for (std::size_t i = 0; i < nm; ++i) top = std::max(top, std::isnan(p.scaled[i]) ? 0.0 : p.scaled[i]);
    CHECK(top == 1);  // scaled by each frame's largest value
  }
  // As for the cavity: the pulls' RMS over 4 seeds in (0.3, 2).
  const double rms = std::sqrt(pull2 / seeds);
  INFO("pull RMS " << rms);
  CHECK(rms > 0.3);
  CHECK(rms < 2.0);
}

TEST_CASE("DEM pressure: the decay length follows the truth, and bad input is named") {
  const PressureProfile a = analyse_pressure(pressure_fields(9, 3e-3), {});
  const PressureProfile b = analyse_pressure(pressure_fields(9, 6e-3), {});
  CHECK(b.decay_length_m / a.decay_length_m == Approx(2).epsilon(0.25));  // doubling xi doubles it (within 4 sigma)
  FieldsFile none = pressure_fields(9);
  none.intruder_position_m.clear();
  CHECK_THROWS_WITH(analyse_pressure(none, {}), Catch::Contains("no intruder"));
  PressureOptions bad;
  bad.floor = 1;
  CHECK_THROWS_WITH(analyse_pressure(pressure_fields(9), bad), Catch::Contains("pressure.floor = 1"));
}
