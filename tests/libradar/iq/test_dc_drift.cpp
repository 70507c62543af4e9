// The IQ fit's drifting DC offsets (libradar/iq/ellipse_fit.h, DcDrift): found when the data
// hold one, left out when they do not (end to end: tests/libradar/process/test_bench_robustness.cpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/iq/ellipse_fit.h"

using namespace radar;

namespace {

struct Trace {
  std::vector<double> t, i, q, phi;
};

// The receiver model of DESIGN.md §3 over `turns` turns (accelerating, as in a fall) with the
// offsets drifting linearly by (di, dq) over the span, at snr_db per point.
Trace drifting_trace(double turns, double di, double dq, double snr_db, std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  const double a = 1.0, sigma = a / std::sqrt(2 * std::pow(10, snr_db / 10));
  std::normal_distribution<double> noise(0, sigma);
  Trace tr;
  for (std::size_t k = 0; k < n; ++k) {
    const double u = double(k) / double(n - 1);
    const double phi = 0.4 + 2 * M_PI * turns * u * u;
    tr.t.push_back(0.1 + 0.2 * u);
    tr.phi.push_back(phi);
    tr.i.push_back(a * std::cos(phi) + 0.2 + di * u + noise(rng));
    tr.q.push_back(1.1 * a * std::sin(phi + 0.1) - 0.1 + dq * u + noise(rng));
  }
  return tr;
}

// RMS phase error of the corrected trace, its drift taken off, against the truth (mean removed).
double phase_rms(const Trace& tr, const ReceiverCorrection& c) {
  const IqCorrector corr(c);
  std::vector<double> e;
  for (std::size_t k = 0; k < tr.i.size(); ++k) {
    double di, dq;
    c.dc_drift.at(tr.t[k], di, dq);
    e.push_back(std::remainder(std::arg(corr(tr.i[k] - di, tr.q[k] - dq)) - tr.phi[k], 2 * M_PI));
  }
  double mean = 0, s2 = 0;
  for (double x : e) mean += x / double(e.size());
  for (double x : e) s2 += (x - mean) * (x - mean) / double(e.size());
  return std::sqrt(s2);
}

}  // namespace

TEST_CASE("IQ fit: a drifting DC offset is modelled and its phase error removed") {
  // 10 % of the amplitude over 8 turns, 30 dB per point (sigma 0.022): constant offsets leave
  // a phase error of order the drift's half-span over the amplitude, ~0.03 rad; the noise's
  // own phase error per point is sigma / A = 0.022 rad, and fitting the drift costs a
  // few parameters of 500 points: the fitted trace must be within 10 % of that floor.
  const Trace tr = drifting_trace(8, 0.1, -0.08, 30, 500, 3);
  EllipseFitOptions constant;
  constant.dc_drift_degree = 0;
  const EllipseFitResult c0 = fit_iq_ellipse(tr.t, tr.i, tr.q, constant);
  const EllipseFitResult c1 = fit_iq_ellipse(tr.t, tr.i, tr.q, EllipseFitOptions{});
  REQUIRE(c0.ok);
  REQUIRE(c1.ok);
  CHECK(c0.correction.dc_drift.degree == 0);
  CHECK(c1.correction.dc_drift.degree >= 1);
  const double floor = 1 / std::sqrt(2 * std::pow(10, 30 / 10.0));
  CHECK(phase_rms(tr, c1.correction) < 1.1 * floor);
  CHECK(phase_rms(tr, c0.correction) > 1.2 * floor);
  // The fitted centre follows the true one: its RMS error over the trace within a tenth of
  // the drift (the offsets and the ellipse's shape share some of it where the phase turns slowly).
  double e2 = 0;
  for (std::size_t k = 0; k < tr.t.size(); ++k) {
    const double u = double(k) / double(tr.t.size() - 1);
    double di, dq;
    c1.correction.dc_drift.at(tr.t[k], di, dq);
    e2 += std::pow(c1.correction.dc_i_v + di - (0.2 + 0.1 * u), 2) + std::pow(c1.correction.dc_q_v + dq - (-0.1 - 0.08 * u), 2);
  }
  CHECK(std::sqrt(e2 / double(tr.t.size())) < 0.01);
}

TEST_CASE("IQ fit: offsets that do not drift keep the constant model") {
  // The information criterion's false-alarm rate for one degree (2 parameters) at n = 500 is
  // P(chi2_2 > 2 ln 500) = 500^-1 = 0.2 %: over 20 traces a choice of drift is a failure.
  int drifting = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Trace tr = drifting_trace(6, 0.0, 0.0, 30, 500, seed);
    const EllipseFitResult r = fit_iq_ellipse(tr.t, tr.i, tr.q, EllipseFitOptions{});
    REQUIRE(r.ok);
    drifting += r.correction.dc_drift.degree > 0;
  }
  CHECK(drifting == 0);
}

TEST_CASE("IQ fit: a short arc does not trade its shape for a drift") {
  // Under two turns the drift and the ellipse's centre and shape are not separable: none is tried.
  const Trace tr = drifting_trace(1.5, 0.1, 0.1, 30, 500, 5);
  const EllipseFitResult r = fit_iq_ellipse(tr.t, tr.i, tr.q, EllipseFitOptions{});
  REQUIRE(r.ok);
  CHECK(r.correction.dc_drift.degree == 0);
}
