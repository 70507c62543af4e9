#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/fit/impact_fit.h"
#include "tests/support.h"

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
  // Against the truth (at rest: 0) within 3 of its own sigma, which must not be 0: a bound on
  // the speed alone passed a speed with no honest sigma.
  CHECK(r.speed_sigma_mps > 0);
  CHECK(r.speed_mps < 3 * r.speed_sigma_mps);
}

TEST_CASE("ImpactFit: no contact is reported as not found") {
  Scene s;
  s.initial_position_m = {0, 0, 0.3};
  s.bed_surface_z_m = -1.0;
  const Trajectory t = parabola(0.3, 0.01, -2, 9.81, 20000, 0.1, 1e-5, 2);
  CHECK_FALSE(fit_impact(t, 0.01, s, 1, ImpactFitOptions{}).found);
}

namespace {
struct MonteCarlo {
  double v_end_sigma = 0;                                // mean reported sigma of v_end
  double speed_sd = 0, speed_sigma = 0;                  // same for the contact speed
  double g_mean = 0, g_sd = 0, g_sigma = 0;
  std::size_t n = 0;
  double window = 0;
};
MonteCarlo monte_carlo(ImpactFitOptions::Gravity gravity, int runs, double sigma) {
  Scene s;
  s.initial_position_m = {0, 0, 0.305};
  s.projectile_radius_m = 0.005;
  ImpactFitOptions opt;
  opt.gravity = gravity;
  MonteCarlo mc;
  std::vector<double> sp, gs;
  for (int seed = 0; seed < runs; ++seed) {
    const Trajectory t = parabola(0.305, 0.05, 0.005, 9.81, 20000, 0.35, sigma, 1000 + seed);
    const ImpactResult r = fit_impact(t, 0.05, s, 1, opt);
    REQUIRE(r.found);
    sp.push_back(r.speed_mps);
    gs.push_back(r.fitted_gravity_mps2);
    mc.v_end_sigma += r.fit_end_velocity_sigma_mps / runs;
    mc.speed_sigma += r.speed_sigma_mps / runs;
    mc.g_sigma += r.fitted_gravity_sigma_mps2 / runs;
    mc.n = r.fit_samples;
    mc.window = r.fit_end_s - r.fit_start_s;
  }
  auto mean_sd = [](const std::vector<double>& v, double& m, double& sd) {
    m = 0, sd = 0;
    for (double x : v) m += x / v.size();
    for (double x : v) sd += (x - m) * (x - m) / (v.size() - 1);
    sd = std::sqrt(sd);
  };
  double m;
  mean_sd(sp, m, mc.speed_sd);
  mean_sd(gs, mc.g_mean, mc.g_sd);
  return mc;
}
}  // namespace

TEST_CASE("ImpactFit: g free, sigmas against the bounds and Monte Carlo") {
  const double sigma = 1e-4;
  const int runs = 300;
  const MonteCarlo known = monte_carlo(ImpactFitOptions::Gravity::Known, runs, sigma);
  const MonteCarlo free = monte_carlo(ImpactFitOptions::Gravity::Free, runs, sigma);
  const double nt2 = double(free.n) * free.window * free.window;
  // Measured (300 runs, h = 0.3 m, 20 kHz, sigma 0.1 mm, N = 4900, T = 0.243 s):
  //   reported sigma of v_end: g known 2.06e-5 (bound 2.04e-5), g free 8.25e-5 (bound 8.16e-5)
  //   m/s, ratio 4.00 = sqrt(192 / 12);
  //   contact speed: g known sd 1.18e-5, sigma 1.19e-5; g free sd 6.46e-5, sigma 6.85e-5 m/s
  //   (ratio of sigmas 5.8: the contact lies beyond the window, where g's error grows);
  //   g = 9.8101, sd 6.2e-4, sigma 6.6e-4 m/s^2.
  // The scatter of v_end itself is not compared: the window's end follows each run's fitted
  // contact time, so v_end scatters like the contact speed.
  // Reported sigma = the bound of DESIGN.md §3 for N samples over T: exact up to the
  // continuum approximation (O(1/N)) and the scatter of the estimated noise (sqrt(2/N) ~ 2 %,
  // averaged over the runs): 3 %.
  CHECK(known.v_end_sigma == Approx(std::sqrt(12 * sigma * sigma / nt2)).epsilon(0.03));
  CHECK(free.v_end_sigma == Approx(std::sqrt(192 * sigma * sigma / nt2)).epsilon(0.03));
  // The ratio sqrt(192 / 12) = 4: both from the same residuals' noise, so 2 %.
  CHECK(free.v_end_sigma / known.v_end_sigma == Approx(4.0).epsilon(0.02));
  // The scatter over 300 runs matches the reported sigma: a sample sd has relative sd
  // 1/sqrt(2 (runs - 1)) = 4.1 %, so 4 of those (16 %) bound it.
  CHECK(known.speed_sd == Approx(known.speed_sigma).epsilon(0.16));
  CHECK(free.speed_sd == Approx(free.speed_sigma).epsilon(0.16));
  CHECK(free.g_sd == Approx(free.g_sigma).epsilon(0.16));
  // The fitted g is unbiased: the mean of 300 runs lies within 4 of its standard errors.
  CHECK(std::abs(free.g_mean - 9.81) < 4 * free.g_sigma / std::sqrt(double(runs)));
  CHECK(known.g_mean == 0.0);  // g known: nothing fitted, nothing reported
}

TEST_CASE("ImpactFit: g free recovers a different g and the contact speed") {
  Scene s;
  s.initial_position_m = {0, 0, 0.305};
  s.projectile_radius_m = 0.005;
  s.gravity_mps2 = 9.81;
  // The data fall with 9.6 m/s^2 (say a drag, or a depth scale 2 % off): g known is biased,
  // g free is not.
  const double g = 9.6, h = 0.3, truth = std::sqrt(2 * g * h);
  const Trajectory t = parabola(0.305, 0.05, 0.005, g, 20000, 0.35, 1e-4, 7);
  ImpactFitOptions opt;
  opt.gravity = ImpactFitOptions::Gravity::Free;
  const ImpactResult fr = fit_impact(t, 0.05, s, 1, opt);
  const ImpactResult kr = fit_impact(t, 0.05, s, 1, ImpactFitOptions{});
  REQUIRE(fr.found);
  CHECK(fr.method == "free-fall fit (g free)");
  // Within 4 reported sigmas (a 6e-5 two-sided tail).
  CHECK(std::abs(fr.fitted_gravity_mps2 - g) < 4 * fr.fitted_gravity_sigma_mps2);
  CHECK(std::abs(fr.speed_mps - truth) < 4 * fr.speed_sigma_mps);
  // g known at 9.81 misses by far more than its sigma: the bias is ~ (9.81 - 9.6) T / 2 ~ 2.5 cm/s
  // (measured 2.2 cm/s; its sigma, inflated by the correlated misfit, 1.7 mm/s; g free: 9.6000
  // +- 6e-4 m/s^2 and a speed error of 2e-6 m/s, sigma 6.7e-5).
  CHECK(std::abs(kr.speed_mps - truth) > 4 * kr.speed_sigma_mps);
}

TEST_CASE("ImpactFit: options name the bad field") {
  auto bad = [](auto set) {
    ImpactFitOptions o;
    set(o);
    return radar::test::thrown_message<ConfigError>([&] { o.validate(); });
  };
  CHECK_THAT(bad([](auto& o) { o.guard_s = -1; }), Catch::Contains("impact.guard_s"));
  CHECK_THAT(bad([](auto& o) { o.max_window_s = 1000; }), Catch::Contains("impact.max_window_s"));
  CHECK_THAT(bad([](auto& o) { o.min_window_s = 0; }), Catch::Contains("impact.min_window_s"));
  CHECK_THAT(bad([](auto& o) { o.gravity = static_cast<ImpactFitOptions::Gravity>(7); }),
             Catch::Contains("impact.gravity"));
}

TEST_CASE("ImpactFit: the declared height's speed sigma, from a release at the surface to a long fall") {
  Scene s;
  s.projectile_radius_m = 0.005;
  s.initial_position_sigma_m = 1e-3;
  const double g = s.gravity_mps2;
  auto at = [&](double h) {
    s.initial_position_m.z() = s.contact_z_m() + h;
    return declared_speed_sigma(s);
  };
  CHECK(at(0.0) == Approx(std::sqrt(2 * g * 1e-3)).epsilon(1e-12));
  // Far above sigma_h: the first order g sigma_h / v, to the second order's (sigma_h / h) / 4.
  const double h = 0.2, v = std::sqrt(2 * g * h);
  CHECK(at(h) == Approx(g * 1e-3 / v).epsilon(1e-3 / h));
  // Never below the first order (v is concave in h: the low side's step is the larger), and
  // from h = sigma_h, where the low side reaches the surface (v to 0), falling as h grows.
  CHECK(at(1e-3) == Approx(std::sqrt(2 * g * 1e-3)).epsilon(1e-12));
  double last = at(1e-3);
  for (double x : {3e-3, 1e-2, 0.1}) {
    CHECK(at(x) < last);
    CHECK(at(x) >= g * 1e-3 / std::sqrt(2 * g * x));
    last = at(x);
  }
  s.initial_position_sigma_m = 0;  // a height declared exact: nothing to carry
  CHECK(at(0.1) == 0.0);
}

TEST_CASE("ImpactFit: a fall of three points: the rest's noise is the floor of its sigma") {
  // 1 mm fall (14.3 ms) at 20 kHz, points 2 ms apart (a smoothing window), 4 ms guards: 3
  // points for 2 parameters, 1 degree of freedom. The residuals' variance is then chi-square with one
  // degree of freedom: below a tenth of the truth in a quarter of the runs.
  Scene s;
  s.projectile_radius_m = 0.005;
  s.initial_position_m = {0, 0, 0.006};
  const double sigma = 2e-6, truth = std::sqrt(2 * 9.81 * 0.001);
  int outside = 0, runs = 300;
  for (int seed = 0; seed < runs; ++seed) {
    const Trajectory t = parabola(0.006, 0.05, 0.005, 9.81, 20000, 0.1, sigma, 5000 + seed);
    ImpactFitOptions opt;
    opt.guard_s = 4e-3;
    const ImpactResult r = fit_impact(t, 0.05, s, 40, opt);
    REQUIRE(r.speed_source == "fit");
    REQUIRE(r.fit_samples == 3);
    outside += std::abs(r.speed_mps - truth) > 3 * r.speed_sigma_mps;
  }
  // With the floor (the rest's scatter, 920 points: within 5 %) the pulls are about Gaussian:
  // 0.27 % beyond 3 sigma, 0.8 of 300; more than 5 has a probability below 1e-3. Without it a
  // t distribution of one degree of freedom leaves 20 % beyond 3.
  CHECK(outside <= 5);
}
