#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/iq/ellipse_fit.h"
#include "tests/support.h"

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
    const double a = a0 * (1 + drift * u * u);  // a function of where the target is: linear along the arc
    arc.t.push_back(u * 0.2);
    arc.phi.push_back(phi);
    arc.i.push_back(a * std::cos(phi) + i0 + noise(rng));
    arc.q.push_back(g * a * std::sin(phi + psi) + q0 + noise(rng));
  }
  return arc;
}

// RMS phase error of the corrected trace against the truth, its mean removed (a constant
// phase offset belongs to the unknown path reference).
double phase_rms(const Arc& arc, const ReceiverCorrection& c) {
  IqCorrector corr(c);
  std::vector<double> e;
  for (std::size_t k = 0; k < arc.i.size(); ++k)
    e.push_back(std::remainder(std::arg(corr(arc.i[k], arc.q[k])) - arc.phi[k], 2 * M_PI));
  double mean = 0, s2 = 0;
  for (double x : e) mean += x / e.size();
  for (double x : e) s2 += (x - mean) * (x - mean) / e.size();
  return std::sqrt(s2);
}

// Phase RMS per rung on one arc: direct, taubin, hyper (algebraic only), geometric (LM from
// hyper, short-arc refusal off), and the floor (the true correction).
struct Ladder {
  double direct, taubin, hyper, geometric, floor;
};
Ladder ladder(const Arc& arc, double g, double psi, double i0, double q0) {
  Ladder l{};
  ReceiverCorrection c;
  auto alg = [&](AlgebraicFit m) {
    const auto r = fit_ellipse_algebraic(arc.i, arc.q, m, c);
    return r.ok ? phase_rms(arc, c) : 1e9;
  };
  l.direct = alg(AlgebraicFit::Direct);
  l.taubin = alg(AlgebraicFit::Taubin);
  l.hyper = alg(AlgebraicFit::Hyper);
  EllipseFitOptions o;
  o.min_arc_turns = 0.05;
  o.max_gain = 100;
  o.min_snr = 1;
  const auto geo = fit_iq_ellipse(arc.t, arc.i, arc.q, o);
  l.geometric = geo.ok ? phase_rms(arc, geo.correction) : 1e9;
  ReceiverCorrection truth;
  truth.gain = g, truth.skew_rad = psi, truth.dc_i_v = i0, truth.dc_q_v = q0;
  l.floor = phase_rms(arc, truth);
  return l;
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

TEST_CASE("EllipseFit: taubin and hyper are exact on a noise-free ellipse") {
  const Arc arc = make_arc(0.6, 0.0, 300, 0.9, -0.25, -0.4, 0.7, 500, 2);
  for (AlgebraicFit m : {AlgebraicFit::Taubin, AlgebraicFit::Hyper}) {
    ReceiverCorrection c;
    const auto r = fit_ellipse_algebraic(arc.i, arc.q, m, c);
    REQUIRE(r.ok);
    CHECK_FALSE(r.fell_back);
    CHECK(r.discriminant < 0);
    CHECK(c.method == (m == AlgebraicFit::Taubin ? "taubin" : "hyper"));
    // Noise-free points on a conic: the design matrix's null vector, exact to rounding
    // (SNR 300 dB leaves 1e-15 V of noise).
    CHECK(c.gain == Approx(0.9).epsilon(1e-9));
    CHECK(c.skew_rad == Approx(-0.25).epsilon(1e-9));
    CHECK(c.dc_i_v == Approx(-0.4).epsilon(1e-9));
    CHECK(c.dc_q_v == Approx(0.7).epsilon(1e-9));
    CHECK(c.amplitude_v == Approx(1.0).epsilon(1e-9));
  }
}

TEST_CASE("EllipseFit: a hyperbola is reported and falls back to the direct fit") {
  // Points on x^2 - y^2 = 1 (both branches): Taubin and Hyper find the hyperbola exactly.
  std::vector<double> i, q;
  for (int k = -50; k <= 50; ++k)
    for (double sgn : {-1.0, 1.0}) {
      i.push_back(sgn * std::cosh(0.02 * k));
      q.push_back(std::sinh(0.02 * k));
    }
  for (AlgebraicFit m : {AlgebraicFit::Taubin, AlgebraicFit::Hyper}) {
    ReceiverCorrection c;
    const auto r = fit_ellipse_algebraic(i, q, m, c);
    CHECK(r.fell_back);
    CHECK(r.discriminant > 0);  // b^2 - 4ac of the exact hyperbola: 4 / 2 (normalised)
    CHECK_THAT(r.message, Catch::Contains("no ellipse") && Catch::Contains("b^2 - 4ac"));
    if (r.ok) CHECK(c.method == "algebraic");  // what Direct forced, if it could
  }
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
  auto bad = [](auto set) {
    EllipseFitOptions o;
    set(o);
    return radar::test::thrown_message<ConfigError>([&] { o.validate(); });
  };
  CHECK_THAT(bad([](auto& o) { o.amplitude_degree = 12; }), Catch::Contains("iq.amplitude_degree"));
  CHECK_THAT(bad([](auto& o) { o.min_arc_turns = 0; }), Catch::Contains("iq.min_arc_turns"));
  CHECK_THAT(bad([](auto& o) { o.max_iterations = 0; }), Catch::Contains("iq.max_iterations"));
  CHECK_THAT(bad([](auto& o) { o.max_gain = 1; }), Catch::Contains("iq.max_gain"));
  CHECK_THAT(bad([](auto& o) { o.min_snr = 0; }), Catch::Contains("iq.min_snr"));
  CHECK_THAT(bad([](auto& o) { o.algebraic = static_cast<AlgebraicFit>(5); }), Catch::Contains("iq.algebraic"));
  CHECK_THAT(bad([](auto& o) { o.hyper_iterations = 0; }), Catch::Contains("iq.hyper_iterations"));
  CHECK_THAT(bad([](auto& o) { o.constants = ReceiverConstants{0, 0}; }), Catch::Contains("iq.constants.gain"));
  CHECK_THAT(bad([](auto& o) { o.constants = ReceiverConstants{1, 1}; }), Catch::Contains("iq.constants.skew_rad"));
}

// The ladder on synthetic arcs (4000 samples, SNR 30 dB, gain 1.2, skew 0.15 rad, DC offsets,
// phase accelerating as in a fall), mean phase RMS over seeds 100..109 [mrad]:
//
//   amplitude drift   turns   direct   taubin   hyper   geometric   floor
//        15 %          0.25    397.5    146.0    148.8     147.7      20.4
//        15 %          0.50     54.8     39.4     39.8      39.6      19.8
//        15 %          1.00     35.9     36.1     34.8      19.7      19.7
//         0            0.25    416.8     30.1     30.3      29.8      21.9
//         0            0.50     34.0     21.4     21.4      21.4      21.1
//         0            1.00     21.1     21.1     21.1      21.1      21.1
//
// Direct (Halir-Flusser) is the rung DESIGN.md §3 measured at ~430 mrad on a quarter turn:
// its noise bias flattens short arcs. Taubin and Hyper remove it (equal here: at 30 dB the
// second-order bias that Hyper also removes is small). None models the drift; on short arcs
// the geometric fit keeps the amplitude constant too (degree lowered to the turns covered),
// so it gains only from a full turn on, where it reaches the floor.
TEST_CASE("EllipseFit: the ladder against the noise floor on quarter, half and full turns") {
  const double g = 1.2, psi = 0.15, i0 = 0.3, q0 = -0.2;
  auto mean_ladder = [&](double turns, double drift) {
    Ladder m{};
    const int seeds = 10;
    for (int seed = 0; seed < seeds; ++seed) {
      const Arc arc = make_arc(turns, drift, 30, g, psi, i0, q0, 4000, 100 + seed);
      const Ladder l = ladder(arc, g, psi, i0, q0);
      m.direct += l.direct / seeds, m.taubin += l.taubin / seeds, m.hyper += l.hyper / seeds;
      m.geometric += l.geometric / seeds, m.floor += l.floor / seeds;
    }
    return m;
  };
  // The margins below are a third or more of the measured gaps above (fixed seeds: the
  // numbers are reproducible; the margins guard against rounding and solver changes).
  const Ladder q = mean_ladder(0.25, 0.15), h = mean_ladder(0.5, 0.15), f = mean_ladder(1.0, 0.15);
  CHECK(q.hyper < 0.5 * q.direct);     // 149 vs 398
  CHECK(q.taubin < 0.5 * q.direct);    // 146 vs 398
  CHECK(h.hyper < 0.85 * h.direct);    // 40 vs 55
  CHECK(h.taubin < 0.85 * h.direct);   // 39 vs 55
  CHECK(f.geometric < 1.05 * f.floor);  // the drift modelled: at the floor
  CHECK(f.hyper > 1.5 * f.floor);      // the spiral does not close: 35 vs 20
  const Ladder q0d = mean_ladder(0.25, 0.0), f0d = mean_ladder(1.0, 0.0);
  CHECK(q0d.hyper < 1.6 * q0d.floor);  // 30 vs 22: a short arc's variance, not a bias
  CHECK(q0d.direct > 10 * q0d.floor);  // 417: Direct's bias
  // One full turn without drift: every rung at the floor (within 2 %).
  for (double x : {f0d.direct, f0d.taubin, f0d.hyper, f0d.geometric}) CHECK(x < 1.02 * f0d.floor);
}

TEST_CASE("EllipseFit: the correction of a strided block equals the correction of each sample") {
  radar::ReceiverCorrection c;
  c.dc_i_v = 0.2, c.dc_q_v = -0.1, c.gain = 1.1, c.skew_rad = 0.09;
  const radar::IqCorrector corr(c);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> volts(0.0, 0.4);
  // 3 receivers interleaved (stride 6), 103 samples: whole vectors and a remainder.
  const std::size_t n = 103, stride = 6;
  std::vector<double> iq(n * stride);
  for (double& v : iq) v = volts(rng);
  std::vector<double> re(n), im(n);
  corr.apply(iq.data() + 2, stride, n, re.data(), im.data());
  bool same = true;
  for (std::size_t k = 0; k < n; ++k) {
    const std::complex<double> z = corr(iq[k * stride + 2], iq[k * stride + 3]);
    same &= re[k] == z.real() && im[k] == z.imag();
  }
  CHECK(same);  // the same arithmetic per sample: bit-identical
}
