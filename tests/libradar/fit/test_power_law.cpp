#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <random>
#include <utility>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/fit/power_law.h"

using namespace radar;

namespace {

// A campaign of `runs` drops from h = 2 cm to 1 m (log-spaced), z_max = A h^b with relative
// noise `rel` (the sigma each run reports is rel of its measured value, as a lab would).
struct Campaign {
  std::vector<double> h, z, sigma;
};
Campaign campaign(double a, double b, double rel, int runs, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, rel);
  Campaign c;
  for (int i = 0; i < runs; ++i) {
    const double h = 0.02 * std::pow(50.0, double(i) / (runs - 1));
    const double z = a * std::pow(h, b) * (1 + noise(rng));
    c.h.push_back(h), c.z.push_back(z), c.sigma.push_back(rel * z);
  }
  return c;
}

// sum (ln h - mean)^2: with sigma(ln z) = rel for every run, sigma_b = rel / sqrt(Sxx) exactly.
double spread_ln(const std::vector<double>& h) {
  double m = 0, s = 0;
  for (double v : h) m += std::log(v) / double(h.size());
  for (double v : h) s += std::pow(std::log(v) - m, 2);
  return s;
}

std::vector<double> saturating(const std::vector<double>& v, double g_inf, double g_0, double v_c) {
  std::vector<double> g;
  for (double s : v) g.push_back(g_inf + (g_0 - g_inf) * std::exp(-s / v_c));
  return g;
}

}  // namespace

TEST_CASE("PowerLaw: exact data give the law back to rounding") {
  const Campaign c = campaign(0.05, 1.0 / 3, 0.0, 8, 1);
  std::vector<double> sigma(c.z.size(), 1e-3);
  const PowerLawFit f = fit_power_law(c.h, c.z, sigma);
  // Logs of 8 points, one QR of a 8x2 system: rounding at ~1e-15, 1e-12 leaves room.
  CHECK(f.A == Approx(0.05).epsilon(1e-12));
  CHECK(f.b == Approx(1.0 / 3).epsilon(1e-12));
  CHECK(f.quality.chi2 < 1e-20);
  CHECK(f.quality.points == 8);
  CHECK(f.quality.dof == 6);
  CHECK_FALSE(f.quality.covariance_scaled);
}

TEST_CASE("PowerLaw: a 1/3 campaign with 5 % noise recovers b, and the 1/2 law is rejected") {
  const Campaign c = campaign(0.05, 1.0 / 3, 0.05, 12, 2024);
  const PowerLawFit f = fit_power_law(c.h, c.z, c.sigma);
  // sigma_b = 0.05 / sqrt(Sxx) (~0.012 here), times sqrt(reduced chi2) when that exceeds 1.
  const double expected = 0.05 / std::sqrt(spread_ln(c.h)) *
                          (f.quality.covariance_scaled ? std::sqrt(f.quality.reduced_chi2) : 1.0);
  CHECK(f.sigma_b == Approx(expected).epsilon(1e-9));
  CHECK(f.sigma_b < 0.02);
  // Within 3 sigma: an honest sigma misses by more in 0.3 % of campaigns.
  CHECK(std::abs(f.b - 1.0 / 3) < 3 * f.sigma_b);
  CHECK(std::abs(f.A - 0.05) < 3 * f.sigma_A);

  const ExponentTest third = test_exponent(c.h, c.z, c.sigma, f, 1.0 / 3);
  const ExponentTest half = test_exponent(c.h, c.z, c.sigma, f, 0.5);
  CHECK(third.dof == 11);
  // The true law: |z| < 3, and chi2 / 11 below 2.84, the 99.9 % point of chi2 with 11 dof.
  CHECK(std::abs(third.z_score) < 3);
  CHECK(third.reduced_chi2 < 2.84);
  // 1/2 is (1/2 - 1/3) / 0.012 ~ 14 sigma away: rejected at 5 sigma, and its fixed-b fit is bad.
  CHECK(half.z_score < -5);
  CHECK(half.reduced_chi2 > 10);
  CHECK(half.A > 0);
}

TEST_CASE("PowerLaw: the sigma of b covers the truth as often as a 1-sigma interval should") {
  LinearLawOptions raw;
  raw.scale_covariance = false;  // the sigmas given are honest: the unscaled covariance is exact
  int within = 0;
  const int campaigns = 400;
  for (int seed = 0; seed < campaigns; ++seed) {
    const Campaign c = campaign(0.05, 1.0 / 3, 0.05, 10, 100 + seed);
    const PowerLawFit f = fit_power_law(c.h, c.z, c.sigma, raw);
    within += std::abs(f.b - 1.0 / 3) < f.sigma_b;
  }
  // Expected 68.3 %; the binomial sigma over 400 campaigns is 2.3 %: [0.6, 0.77] is +-3.5 sigma.
  CHECK(within > 0.60 * campaigns);
  CHECK(within < 0.77 * campaigns);
}

TEST_CASE("PowerLaw: the exponent test's chi-square and z-score have their distributions over 1000 campaigns") {
  // The one-seed checks above bound the true law's chi-square from above only: a reduced
  // chi-square divided by the wrong degrees of freedom, or a z-score from a sigma off by 20 %,
  // would pass them. Over many campaigns the means are pinned.
  LinearLawOptions raw;
  raw.scale_covariance = false;  // honest sigmas: z = (b - 1/3) / sigma_b is standard normal
  const int campaigns = 1000;
  double mean_chi2 = 0, mean_z2 = 0;
  for (int seed = 0; seed < campaigns; ++seed) {
    const Campaign c = campaign(0.05, 1.0 / 3, 0.05, 12, 5000 + seed);
    const ExponentTest t = test_exponent(c.h, c.z, c.sigma, fit_power_law(c.h, c.z, c.sigma, raw), 1.0 / 3);
    mean_chi2 += t.reduced_chi2 / campaigns, mean_z2 += t.z_score * t.z_score / campaigns;
  }
  // chi2/11 has variance 2/11: its mean over 1000 has sigma 0.0135, and ln(1 + 5 % noise) has
  // a variance 0.6 % above 0.05^2: 1 +- 0.06 is 4 sigma plus that bias. The wrong dof (12 or
  // 10) moves it by 0.09.
  CHECK(mean_chi2 == Approx(1.0).margin(0.06));
  // z^2 has variance 2: its mean has sigma 0.045; 1 +- 0.2 is 4.5 sigma. A sigma_b off by 20 %
  // moves it to 0.69 or 1.56.
  CHECK(mean_z2 == Approx(1.0).margin(0.2));
}

TEST_CASE("PowerLaw: sigmas given too small are scaled by the reduced chi-square, and flagged") {
  Campaign c = campaign(0.05, 1.0 / 3, 0.05, 12, 7);
  for (double& s : c.sigma) s /= 5;  // the runs claim 1 % while the scatter is 5 %
  const PowerLawFit f = fit_power_law(c.h, c.z, c.sigma);
  // Reduced chi2 ~ 25 (5^2); 8 leaves a wide margin for the chi2 scatter of 10 dof.
  CHECK(f.quality.reduced_chi2 > 8);
  CHECK(f.quality.covariance_scaled);
  CHECK(f.sigma_b == Approx(0.01 / std::sqrt(spread_ln(c.h)) * std::sqrt(f.quality.reduced_chi2)).epsilon(1e-9));
  LinearLawOptions raw;
  raw.scale_covariance = false;
  const PowerLawFit u = fit_power_law(c.h, c.z, c.sigma, raw);
  CHECK_FALSE(u.quality.covariance_scaled);
  CHECK(u.sigma_b == Approx(f.sigma_b / std::sqrt(f.quality.reduced_chi2)).epsilon(1e-12));
  CHECK(u.b == f.b);
}

TEST_CASE("PowerLaw: a straight line equals the closed-form weighted least squares") {
  // kappa(v) = 0.4 + 0.02 v N/m with uneven sigmas; the closed form uses sums of weights.
  const std::vector<double> v{0.5, 1.0, 1.6, 2.1, 2.9, 3.4, 4.2};
  const std::vector<double> s{0.01, 0.02, 0.015, 0.03, 0.01, 0.02, 0.025};
  std::vector<double> k;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 1);
  for (std::size_t i = 0; i < v.size(); ++i) k.push_back(0.4 + 0.02 * v[i] + s[i] * noise(rng));
  LinearLawOptions raw;
  raw.scale_covariance = false;
  const LineFit f = fit_line(v, k, s, raw);
  double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double w = 1 / (s[i] * s[i]);
    sw += w, sx += w * v[i], sy += w * k[i], sxx += w * v[i] * v[i], sxy += w * v[i] * k[i];
  }
  const double d = sw * sxx - sx * sx;
  // Seven points, well conditioned: the two routes agree to rounding, 1e-10 relative.
  CHECK(f.intercept == Approx((sxx * sy - sx * sxy) / d).epsilon(1e-10));
  CHECK(f.slope == Approx((sw * sxy - sx * sy) / d).epsilon(1e-10));
  CHECK(f.sigma_intercept == Approx(std::sqrt(sxx / d)).epsilon(1e-10));
  CHECK(f.sigma_slope == Approx(std::sqrt(sw / d)).epsilon(1e-10));
  CHECK(f.covariance(0, 1) == Approx(-sx / d).epsilon(1e-10));
  // And near the truth: 3 sigma.
  CHECK(std::abs(f.slope - 0.02) < 3 * f.sigma_slope);
}

TEST_CASE("PowerLaw: the saturating gamma law recovers known parameters") {
  // gamma falls from 0.03 to 0.008 kg/m with v_c = 1 m/s; 16 runs from 0.3 to 4.5 m/s, 2 % noise.
  std::vector<double> v;
  for (int i = 0; i < 16; ++i) v.push_back(0.3 + 0.28 * i);
  const std::vector<double> truth = saturating(v, 0.008, 0.03, 1.0);
  int within = 0;
  const int campaigns = 50;
  for (int seed = 0; seed < campaigns; ++seed) {
    std::mt19937_64 rng(500 + seed);
    std::normal_distribution<double> noise(0, 0.02);
    std::vector<double> g, s;
    for (double t : truth) g.push_back(t * (1 + noise(rng))), s.push_back(0.02 * t);
    const SaturatingFit f = fit_saturating(v, g, s);
    REQUIRE_FALSE(f.at_bound);
    REQUIRE(f.quality.dof == 13);
    // Each parameter within 4 sigma in every campaign (1 in 16000 misses per parameter if the
    // linearised sigma is honest; v_c is nonlinear, 4 rather than 3 allows for it).
    CHECK(std::abs(f.g_inf - 0.008) < 4 * f.sigma_g_inf);
    CHECK(std::abs(f.g_0 - 0.03) < 4 * f.sigma_g_0);
    CHECK(std::abs(f.v_c_mps - 1.0) < 4 * f.sigma_v_c_mps);
    // The data determine v_c to better than 20 % (its linearised sigma is ~5 % here).
    CHECK(f.sigma_v_c_mps < 0.2);
    within += std::abs(f.v_c_mps - 1.0) < 2 * f.sigma_v_c_mps;
  }
  // 2 sigma covers 95 %; at least 42 of 50 (the binomial tail below 42 is under 1 %).
  CHECK(within >= 42);
}

TEST_CASE("PowerLaw: a gamma that does not change leaves v_c undetermined, and says so") {
  std::vector<double> v{0.5, 1, 1.5, 2, 2.5, 3}, g(6, 0.01), s(6, 1e-4);
  const SaturatingFit f = fit_saturating(v, g, s);
  CHECK(f.g_inf == Approx(0.01).epsilon(1e-6));
  // g_0 = g_inf: the v_c column vanishes, so the sigma is infinite (or v_c sits at a bound).
  CHECK((!std::isfinite(f.sigma_v_c_mps) || f.at_bound));
  CHECK_FALSE(f.message.empty());
}

TEST_CASE("PowerLaw: degenerate inputs are refused, naming the problem") {
  const std::vector<double> x{0.1, 0.2, 0.4}, y{0.02, 0.025, 0.03}, s{1e-3, 1e-3, 1e-3};
  CHECK_THROWS_AS(fit_power_law({0.1, 0.2}, {0.02, 0.025}, {1e-3, 1e-3}), ProcessingError);
  CHECK_THROWS_WITH(fit_power_law({0.1, 0.2}, {0.02, 0.025}, {1e-3, 1e-3}), Catch::Contains("at least 3"));
  CHECK_THROWS_AS(fit_power_law({0.1, -0.2, 0.4}, y, s), ProcessingError);
  CHECK_THROWS_WITH(fit_power_law({0.1, -0.2, 0.4}, y, s), Catch::Contains("point 1: x = -0.2"));
  CHECK_THROWS_WITH(fit_power_law(x, {0.02, 0.025, 0}, s), Catch::Contains("point 2: y = 0"));
  CHECK_THROWS_WITH(fit_power_law(x, y, {1e-3, 0, 1e-3}), Catch::Contains("point 1: sigma = 0"));
  CHECK_THROWS_WITH(fit_power_law(x, {0.02, NAN, 0.03}, s), Catch::Contains("point 1: y = nan"));
  CHECK_THROWS_AS(fit_power_law({0.3, 0.3, 0.3}, y, s), ProcessingError);
  CHECK_THROWS_WITH(fit_power_law({0.3, 0.3, 0.3}, y, s), Catch::Contains("all 3 points have x = 0.3"));
  CHECK_THROWS_AS(fit_power_law(x, y, {1e-3, 1e-3}), ConfigError);
  CHECK_THROWS_WITH(fit_power_law(x, y, {1e-3, 1e-3}), Catch::Contains("3 x, 3 y and 2 sigma"));
  CHECK_THROWS_WITH(fit_line({1, 1, 1}, y, s), Catch::Contains("line: all 3 points"));
  // A line takes any finite values, negative included.
  CHECK_NOTHROW(fit_line({-1, 0, 1}, {-0.5, 0, 0.5}, s));

  const PowerLawFit f = fit_power_law(x, y, s);
  CHECK_THROWS_AS(test_exponent({0.1, 0.2, 0.4, 0.8}, {0.02, 0.025, 0.03, 0.04}, {1e-3, 1e-3, 1e-3, 1e-3}, f, 0.5),
                  ConfigError);
  CHECK_THROWS_WITH(test_exponent({0.1, 0.2, 0.4, 0.8}, {0.02, 0.025, 0.03, 0.04}, {1e-3, 1e-3, 1e-3, 1e-3}, f, 0.5),
                    Catch::Contains("4 points, the fit had 3"));

  const std::vector<double> v{0.5, 1, 2, 3}, g{0.03, 0.02, 0.012, 0.01}, gs{1e-3, 1e-3, 1e-3, 1e-3};
  CHECK_THROWS_WITH(fit_saturating({0.5, 1, 2}, {0.03, 0.02, 0.012}, {1e-3, 1e-3, 1e-3}), Catch::Contains("at least 4"));
  CHECK_THROWS_WITH(fit_saturating({1, 1, 2, 2}, g, gs), Catch::Contains("fewer than 3 distinct speeds"));
  SaturatingFitOptions o;
  o.min_scale_mps = 0;
  CHECK_THROWS_AS(fit_saturating(v, g, gs, o), ConfigError);
  CHECK_THROWS_WITH(fit_saturating(v, g, gs, o), Catch::Contains("saturating.min_scale_mps"));
  // Every invalid construction names its field (an inverted range names the lower bound first).
  const std::vector<std::pair<std::function<void(SaturatingFitOptions&)>, const char*>> bad{
      {[](auto& x) { x.max_scale_mps = 0.01; }, "saturating.min_scale_mps"},
      {[](auto& x) { x.max_scale_mps = 2e4; }, "saturating.max_scale_mps"},
      {[](auto& x) { x.start_grid = 2; }, "saturating.start_grid"},
      {[](auto& x) { x.max_iterations = 0; }, "saturating.max_iterations"}};
  for (const auto& [mutate, field] : bad) {
    SaturatingFitOptions x;
    mutate(x);
    CHECK_THROWS_WITH(x.validate(), Catch::Contains(field));
  }
}
