#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "libradar/fit/impact_fit.h"
#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/locate.h"
#include "tests/support.h"

using namespace radar;

namespace {
// Spread of the located z over n noisy draws of the paths of (0, 0, 0.1); the largest |x|.
double z_spread(const Geometry& g, const LocateOptions& lo, double sigma, std::mt19937_64& rng, double& max_x) {
  std::normal_distribution<double> noise(0, sigma);
  double d0[3];
  model_paths(g, BedModel{}, Vec3(0, 0, 0.1), d0);
  const Locator loc(g, BedModel{}, lo);
  double s2 = 0;
  max_x = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double d[3] = {d0[0] + noise(rng), d0[1] + noise(rng), d0[2] + noise(rng)};
    Vec3 p(0, 0, 0.1);
    double r2;
    int it;
    loc.solve(d, p, r2, it);
    max_x = std::max(max_x, std::abs(p.x()));
    s2 += std::pow(p.z() - 0.1, 2) / n;
  }
  return std::sqrt(s2);
}
}  // namespace

TEST_CASE("CramerRao: per-sample locate attains the position bound, free and vertical") {
  const Geometry g = test::bundled_geometry();
  const double lambda = 0.03, snr = 1000;  // 30 dB
  const CramerRaoBound b = cramer_rao(g, Vec3(0, 0, 0.1), {snr, snr, snr}, lambda);
  CHECK(b.path_sigma_m[0] == Approx(lambda / (2 * M_PI) / std::sqrt(2 * snr)));
  CHECK(b.z_sigma_vertical_m < b.z_sigma_free_m);  // knowing x and y can only help
  std::mt19937_64 rng(41);
  for (bool vertical : {false, true}) {
    LocateOptions lo;
    lo.vertical = vertical;
    double max_x;
    // Least squares on equal-noise paths is efficient (linear near the truth): the spread
    // equals the bound; 20000 draws estimate a sigma to 0.5 %, 3 % allows for it.
    CHECK(z_spread(g, lo, b.path_sigma_m[0], rng, max_x) ==
          Approx(vertical ? b.z_sigma_vertical_m : b.z_sigma_free_m).epsilon(0.03));
  }
}

TEST_CASE("CramerRao: the planar locate attains its bound, between the vertical and the free one") {
  const Geometry g = test::bundled_geometry();
  const double lambda = 0.03, snr = 1000, az = M_PI / 2;  // the plane across the line of sight
  const CramerRaoBound b = cramer_rao(g, Vec3(0, 0, 0.1), {snr, snr, snr}, lambda, az);
  CHECK(b.z_sigma_vertical_m <= b.z_sigma_planar_m);  // one more unknown than vertical,
  CHECK(b.z_sigma_planar_m <= b.z_sigma_free_m);      // one fewer than free
  std::mt19937_64 rng(43);
  LocateOptions lo;
  lo.plane_azimuth_rad = az;
  double max_x;
  const double spread = z_spread(g, lo, b.path_sigma_m[0], rng, max_x);
  REQUIRE(max_x == Approx(0).margin(1e-15));  // never leaves the plane x = 0
  CHECK(spread == Approx(b.z_sigma_planar_m).epsilon(0.03));  // as for free and vertical above
}

TEST_CASE("CramerRao: the impact fit on raw samples attains the speed bound") {
  Scene s;
  s.initial_position_m = {0, 0, 0.105};
  s.projectile_radius_m = 0.005;
  const double g = 9.81, fs = 5000, sigma = 2e-4, tr = 0.02;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0, sigma);
  double m = 0, m2 = 0, bound = 0, reported = 0;
  const int runs = 300;
  for (int k = 0; k < runs; ++k) {
    Trajectory t;
    for (std::size_t n = 0; n < std::size_t(0.2 * fs); ++n) {
      const double time = n / fs, tau = std::max(0.0, time - tr);
      t.time_s.push_back(time);
      t.position_m.push_back(Vec3(0, 0, std::max(0.0, 0.105 - 0.5 * g * tau * tau) + noise(rng)));
      t.velocity_mps.push_back(Vec3(0, 0, -g * tau));
    }
    const ImpactResult r = fit_impact(t, tr, s, 1, ImpactFitOptions{});
    REQUIRE(r.fit_samples > 100);
    m += r.speed_mps / runs;
    m2 += r.speed_mps * r.speed_mps / runs;
    bound = impact_speed_bound(sigma, fs, r.fit_end_s - r.fit_start_s, r.fit_end_velocity_mps, r.speed_mps, g);
    reported += r.speed_sigma_mps / runs;
  }
  const double spread = std::sqrt(m2 - m * m);
  // 300 runs estimate a sigma to 4 %: the scatter, the reported sigma and the bound agree
  // within 12 % (3 of those standard errors).
  CHECK(spread == Approx(bound).epsilon(0.12));
  CHECK(reported == Approx(bound).epsilon(0.12));
  CHECK(m == Approx(std::sqrt(2 * g * 0.1)).margin(4 * bound / std::sqrt(runs)));  // unbiased
}

TEST_CASE("CramerRao: a poorly determined direction is named in words, a well determined geometry is not") {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity() * 1e-8;  // 0.1 mm on every axis
  CHECK(radar::poorly_determined(cov, 1.0).empty());
  cov(1, 1) = 1e-5;  // y to 3.2 mm: 32 times the others
  const std::string s = radar::poorly_determined(cov, 1.0);
  CHECK_THAT(s, Catch::Contains("y to 3.2 mm") && Catch::Contains("worst along (0.00, 1.00, 0.00)"));
  CHECK_THAT(radar::poorly_determined(cov, 0.5), Catch::Contains("y to 1.6 mm"));  // the smoothing's gain
  cov(0, 0) = NAN;
  CHECK_THAT(radar::poorly_determined(cov, 1.0), Catch::Contains("rank-deficient"));
}
