#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/ellipse_fit.h"

using namespace radar;

namespace {
struct Arc {
  std::vector<double> t, i, q, phi;
};
// Receiver model of DESIGN.md §3 over `turns` turns with the amplitude drifting by `drift`
// (relative) along the arc and white noise at `snr_db` (A^2 / 2 sigma^2).
Arc make_arc(double turns, double drift, double snr_db, double g, double psi, double i0, double q0,
             std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  const double a0 = 1.0, sigma = a0 / std::sqrt(2 * std::pow(10, snr_db / 10));
  std::normal_distribution<double> noise(0, sigma);
  Arc arc;
  for (std::size_t k = 0; k < n; ++k) {
    const double u = double(k) / (n - 1);
    const double phi = 0.4 + 2 * M_PI * turns * u * u;  // accelerating, as in a fall
    const double a = a0 * (1 + drift * u);
    arc.t.push_back(u * 0.2);
    arc.phi.push_back(phi);
    arc.i.push_back(a * std::cos(phi) + i0 + noise(rng));
    arc.q.push_back(g * a * std::sin(phi + psi) + q0 + noise(rng));
  }
  return arc;
}
}  // namespace

TEST_CASE("EllipseFit: direct fit is exact on a noise-free ellipse") {
  const Arc arc = make_arc(1.0, 0.0, 300, 1.2, 0.15, 0.3, -0.2, 500, 1);
  ReceiverCorrection c;
  REQUIRE(fit_ellipse_direct(arc.i, arc.q, c));
  // Noise-free points on a conic: the eigenvector is exact to rounding (~1e-12 after scaling).
  CHECK(c.gain == Approx(1.2).epsilon(1e-9));
  CHECK(c.skew_rad == Approx(0.15).epsilon(1e-9));
  CHECK(c.dc_i_v == Approx(0.3).epsilon(1e-9));
  CHECK(c.dc_q_v == Approx(-0.2).epsilon(1e-9));
  CHECK(c.amplitude_v == Approx(1.0).epsilon(1e-9));
}

TEST_CASE("EllipseFit: geometric fit recovers the receiver on full turns with a drifting amplitude") {
  for (unsigned seed : {11u, 12u, 13u}) {
    const Arc arc = make_arc(3.0, 0.15, 30, 0.8, -0.2, 0.35, 0.25, 8000, seed);
    EllipseFitOptions opt;
    const auto r = fit_iq_ellipse(arc.t, arc.i, arc.q, opt);
    REQUIRE(r.ok);
    const auto& c = r.correction;
    // Within 4 reported sigmas (a 1e-4 two-sided tail), and the sigmas are small: the
    // information from 8000 samples at 30 dB bounds gain and skew near 1e-3.
    CHECK(std::abs(c.gain - 0.8) < 4 * c.gain_sigma + 1e-4);
    CHECK(std::abs(c.skew_rad + 0.2) < 4 * c.skew_sigma_rad + 1e-4);
    CHECK(std::abs(c.dc_i_v - 0.35) < 4 * c.dc_i_sigma_v + 1e-4);
    CHECK(std::abs(c.dc_q_v - 0.25) < 4 * c.dc_q_sigma_v + 1e-4);
    CHECK(c.gain_sigma < 3e-3);
    CHECK(c.arc_turns == Approx(3.0).margin(0.05));
    // The residual is the noise: sigma = 1/sqrt(2 * 1000) = 0.0224 V.
    CHECK(c.residual_rms_v == Approx(0.02236).epsilon(0.05));
  }
}

TEST_CASE("EllipseFit: geometric fit beats the algebraic one on a drifting spiral") {
  const Arc arc = make_arc(1.0, 0.15, 30, 1.1, 0.1, -0.3, 0.2, 6000, 5);
  ReceiverCorrection alg;
  REQUIRE(fit_ellipse_direct(arc.i, arc.q, alg));
  const auto geo = fit_iq_ellipse(arc.t, arc.i, arc.q, EllipseFitOptions{});
  REQUIRE(geo.ok);
  auto phase_rms = [&](const ReceiverCorrection& c) {
    IqCorrector corr(c);
    double s2 = 0, mean = 0;
    std::vector<double> e;
    for (std::size_t k = 0; k < arc.i.size(); ++k)
      e.push_back(std::remainder(std::arg(corr(arc.i[k], arc.q[k])) - arc.phi[k], 2 * M_PI));
    for (double x : e) mean += x / e.size();
    for (double x : e) s2 += (x - mean) * (x - mean) / e.size();
    return std::sqrt(s2);
  };
  // Noise floor 1/sqrt(2 SNR) = 22 mrad; the geometric fit stays within 10 % of it, the
  // algebraic fit does not (the spiral biases it; DESIGN.md §3 measured 41 mrad).
  CHECK(phase_rms(geo.correction) < 0.0245);
  CHECK(phase_rms(alg) > phase_rms(geo.correction));
}

TEST_CASE("EllipseFit: 40 % arc with constant amplitude") {
  for (unsigned seed : {21u, 22u}) {
    const Arc arc = make_arc(0.4, 0.0, 35, 1.15, 0.12, 0.3, -0.25, 6000, seed);
    const auto r = fit_iq_ellipse(arc.t, arc.i, arc.q, EllipseFitOptions{});
    REQUIRE(r.ok);
    const auto& c = r.correction;
    // A short arc correlates centre, gain and skew: the reported sigmas grow, and the truth
    // lies within 4 of them.
    CHECK(std::abs(c.gain - 1.15) < 4 * c.gain_sigma);
    CHECK(std::abs(c.skew_rad - 0.12) < 4 * c.skew_sigma_rad);
    CHECK(std::abs(c.dc_i_v - 0.3) < 4 * c.dc_i_sigma_v);
    CHECK(std::abs(c.dc_q_v + 0.25) < 4 * c.dc_q_sigma_v);
    CHECK(c.gain_sigma < 0.05);
  }
}

TEST_CASE("EllipseFit: too short an arc is refused, and known constants fit the circle") {
  const Arc arc = make_arc(0.15, 0.0, 30, 1.2, 0.1, 0.2, 0.1, 3000, 3);
  const auto r = fit_iq_ellipse(arc.t, arc.i, arc.q, EllipseFitOptions{});
  CHECK_FALSE(r.ok);
  CHECK_THAT(r.message, Catch::Contains("min_arc_turns"));
  EllipseFitOptions with;
  with.constants = ReceiverConstants{1.2, 0.1};
  const auto c = fit_iq_ellipse(arc.t, arc.i, arc.q, with);
  REQUIRE(c.ok);
  CHECK(c.correction.gain == 1.2);
  // Circle fit on 0.15 turn: the centre is known to a few percent of the amplitude.
  CHECK(c.correction.dc_i_v == Approx(0.2).margin(4 * c.correction.dc_i_sigma_v + 1e-3));
  CHECK(c.correction.dc_q_v == Approx(0.1).margin(4 * c.correction.dc_q_sigma_v + 1e-3));
}

TEST_CASE("EllipseFit: options name the bad field") {
  EllipseFitOptions o;
  o.amplitude_degree = 12;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("iq.amplitude_degree"));
  o = {};
  o.min_arc_turns = 0;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("iq.min_arc_turns"));
}
