// Stability at the extremes: each case gives the right answer within a tolerance, or a clear
// error; never a silent wrong number, a NaN or a hang.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <limits>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/locate.h"
#include "libradar/locate/locate_closed_form.h"
#include "libradar/locate/rts_smoother.h"
#include "libradar/phase/phase_tracker.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

struct Run {
  bool ok = false;
  std::string error;
  ProcessResult result;
  Truth truth;
  double z_rmse_m = NAN;
};

Run run(const SimOptions& o) {
  test::TempDir tmp("radar-test-stability");
  const std::string rec = tmp.file("run.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  Run r;
  r.truth = RecordingReader(rec).read_truth();
  try {
    r.result = process_recording(rec, ProcessOptions{});
    r.ok = true;
  } catch (const ProcessingError& e) {
    r.error = e.what();
    return r;
  }
  r.z_rmse_m = test::z_rmse_m(r.result.trajectory, r.truth);
  return r;
}

bool all_finite(const ProcessResult& r) {
  for (const auto& p : r.trajectory.position_m)
    if (!p.allFinite()) return false;
  for (const auto& v : r.trajectory.velocity_mps)
    if (!v.allFinite()) return false;
  return std::isfinite(r.impact.speed_mps) && std::isfinite(r.impact.speed_sigma_mps);
}

bool warns(const ProcessResult& r, const std::string& what) {
  for (const auto& d : r.diagnostics)
    if (d.find(what) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST_CASE("Stability: DC offsets larger than the amplitude (the origin outside the ellipse)") {
  SimOptions o = test::sample_scene(0.15, 301);
  for (auto& rx : o.receivers) rx.dc_i = 1.6, rx.dc_q = -1.3;
  const Run r = run(o);
  REQUIRE(r.ok);
  REQUIRE(all_finite(r.result));
  // Offsets are removed by the fit whatever their size: the nominal tolerances hold
  // (see test_pipeline.cpp: 0.1 % of the speed, 0.1 mm).
  CHECK(r.result.impact.speed_mps == Approx(r.truth.impact_speed_mps).epsilon(1e-3));
  CHECK(r.z_rmse_m < 1e-4);
}

TEST_CASE("Stability: gain imbalance from 0.3 to 3 and skew up to 45 degrees") {
  SimOptions o = test::sample_scene(0.2, 302);
  o.receivers[0].gain = 0.3, o.receivers[0].skew_deg = 44;
  o.receivers[1].gain = 3.0, o.receivers[1].skew_deg = -44;
  o.receivers[2].gain = 1.0, o.receivers[2].skew_deg = 30;
  const Run r = run(o);
  REQUIRE(r.ok);
  REQUIRE(all_finite(r.result));
  CHECK(r.result.impact.speed_mps == Approx(r.truth.impact_speed_mps).epsilon(1e-3));
  CHECK(r.z_rmse_m < 2e-4);  // the weak Q channel of the 0.3 receiver has a third of the SNR
}

TEST_CASE("Stability: total motion under a quarter wavelength is measured or flagged") {
  SimOptions o = test::sample_scene(0.0, 303);
  o.kappa_n_per_m = 60;  // a stiff bed: the sphere sinks about 1.3 mm
  const Run r = run(o);
  if (!r.ok) {
    CHECK_THAT(r.error, Catch::Contains("run.h5"));
    return;
  }
  REQUIRE(all_finite(r.result));
  CHECK(r.result.impact.speed_mps < 0.0025);
  // Either within the lab's 0.5 mm, or the result says the depth is poorly determined.
  if (r.z_rmse_m >= 5e-4) CHECK(warns(r.result, "poorly determined"));
}

TEST_CASE("Stability: low SNR gives a result within its stated uncertainty, or a clear error") {
  for (double snr : {10.0, 0.0}) {
    INFO("SNR " << snr << " dB");
    SimOptions o = test::sample_scene(0.2, 304);
    o.snr_db = snr;
    const Run r = run(o);
    if (!r.ok) {
      CHECK_THAT(r.error, Catch::Contains("run.h5"));
      continue;
    }
    REQUIRE(all_finite(r.result));
    // The reported sigma must cover the error (5 sigma, or the 0.5 % requirement if larger).
    const double err = std::abs(r.result.impact.speed_mps - r.truth.impact_speed_mps);
    CHECK(err < std::max(5 * r.result.impact.speed_sigma_mps, 5e-3 * r.truth.impact_speed_mps));
  }
}

TEST_CASE("Stability: float32 and int16 recordings of the same signal agree") {
  SimOptions o = test::sample_scene(0.1, 305);
  const Run f = run(o);
  o.sample_type = SampleType::Int16;
  const Run i = run(o);
  REQUIRE(f.ok);
  REQUIRE(i.ok);
  // Quantisation to ~30000 counts adds noise 1/sqrt(12) counts, far below the 33 dB noise
  // (~60 counts): the two agree to a small fraction of the statistical sigma.
  CHECK(std::abs(f.result.impact.speed_mps - i.result.impact.speed_mps) < 0.5 * f.result.impact.speed_sigma_mps + 1e-6);
  CHECK(std::abs(f.z_rmse_m - i.z_rmse_m) < 2e-5);
}

TEST_CASE("Stability: antennas nearly coplanar with the target") {
  SimOptions o = test::sample_scene(0.1, 306);
  // Receivers and transmitter all at the height of the bed surface: z is barely seen at rest.
  o.geometry.tx.z() = 0.01;
  for (auto& rx : o.geometry.rx) rx.z() = 0.0 + 0.02 * (&rx - &o.geometry.rx[0]);
  const Run r = run(o);
  if (!r.ok) {
    CHECK_THAT(r.error, Catch::Contains("run.h5"));
    return;
  }
  REQUIRE(all_finite(r.result));
  const double err = std::abs(r.result.impact.speed_mps - r.truth.impact_speed_mps);
  CHECK(err < std::max(5 * r.result.impact.speed_sigma_mps, 5e-3 * r.truth.impact_speed_mps));
}

TEST_CASE("Stability: a target close to a transmitter-receiver baseline") {
  // The bundled rig with its first receiver moved forward across the bed, so that its
  // baseline with tx passes through pstar: there the unit vectors to tx and to that
  // receiver cancel, and its path is at its minimum.
  const Vec3 pstar(0.0, 0.0, 0.1);
  Geometry g = test::bundled_geometry();
  g.rx[0] = g.tx + 2 * (pstar - g.tx);
  const Vec3 axis = (g.rx[0] - g.tx).normalized();
  const Vec3 across = axis.cross(Vec3::UnitY()).normalized();  // one direction off the baseline
  const double sigma = 1e-4;  // path noise per sample at 33 dB (test_locate_closed_form.cpp)
  const double sig[3] = {sigma, sigma, sigma};
  // Off the baseline by rho the path is |tx - rx| + c rho^2 / 2, c = 1/|p - tx| + 1/|p - rx|
  // (pstar is the midpoint: both legs equal).
  const double c = 2 / (pstar - g.tx).norm();

  // (a) The diagnostics blow up, finitely, as 1/rho; on the baseline they are infinite, not NaN.
  const double g4 = gdop(g, pstar + 1e-4 * across), g6 = gdop(g, pstar + 1e-6 * across);
  REQUIRE(std::isfinite(g6));
  CHECK(g6 > 1e5);
  // The row of that receiver is c rho (the offset's direction) to first order, with relative
  // corrections of order rho / 1.6 m: the product gdop rho is constant to far better than 1 %.
  CHECK(g6 * 1e-6 == Approx(g4 * 1e-4).epsilon(0.01));
  CHECK(gdop(g, pstar) == std::numeric_limits<double>::infinity());
  const Eigen::Matrix3d on = locate_covariance(g, pstar, sig, false);
  CHECK_FALSE(on.array().isNaN().any());
  CHECK_THAT(poorly_determined(on, 1.0), Catch::Contains("rank-deficient"));
  CHECK_FALSE(poorly_determined(locate_covariance(g, pstar + 1e-4 * across, sig, false), 1.0).empty());

  // (b) Located from noisy paths: flagged, or within 5 sigma. Near the baseline the error is
  // not the linearised one: a path error delta moves the solution up to sqrt(2 |delta| / c)
  // across the baseline, far beyond the 1/rho linear sigma once rho < sqrt(sigma / c). So
  // the covariance is the CRB at the truth plus that second-order spread across the
  // baseline, 2 sigma / c on the plane normal to it.
  const Eigen::Matrix3d across_plane = Eigen::Matrix3d::Identity() - axis * axis.transpose();
  const Locator gn(g, BedModel{}, LocateOptions{});
  const ClosedFormLocator cf(g, false);
  std::mt19937_64 rng(307);
  std::normal_distribution<double> noise(0, sigma);
  for (double rho : {0.0, 1e-6, 1e-4, 1e-2, 3e-2}) {
    INFO("off the baseline by " << rho << " m");
    const Vec3 truth = pstar + rho * across;
    const Eigen::Matrix3d crb = locate_covariance(g, truth, sig, false);
    const Eigen::Matrix3d cov = crb.allFinite() ? Eigen::Matrix3d(crb + 2 * sigma / c * across_plane) : crb;
    const auto within_5_sigma = [&](const Vec3& p) {
      const Vec3 e = p - truth;
      return !cov.allFinite() || e.dot(cov.ldlt().solve(e)) < 25;
    };
    double d0[3];
    model_paths(g, BedModel{}, truth, d0);
    int gn_flagged = 0, cf_flagged = 0;
    const int n = 500;
    for (int i = 0; i < n; ++i) {
      double d[3];
      for (int k = 0; k < 3; ++k) d[k] = d0[k] + noise(rng);
      Vec3 p = truth, q;
      double res2;
      int iterations;
      const bool full_rank = gn.solve(d, p, res2, iterations);
      REQUIRE(p.allFinite());
      // GN flags these by rank or by running out of iterations (LocateSummary::not_converged).
      if (!full_rank || iterations >= LocateOptions{}.max_iterations)
        ++gn_flagged;
      else
        CHECK(within_5_sigma(p));
      const ClosedFormStatus st = cf.solve(d, truth, q);
      REQUIRE(q.allFinite());
      if (!st.ok)
        ++cf_flagged;
      else
        CHECK(within_5_sigma(q));
    }
    // Within sigma of the baseline half the draws make that path shorter than any position
    // allows (the minimum is |tx - rx|): no solution exists, and both must say so. 40 % is
    // 4.5 binomial sigmas (2.2 % for 500 draws) below one half.
    if (c * rho * rho / 2 < 0.1 * sigma) {
      CHECK(gn_flagged > 0.4 * n);
      CHECK(cf_flagged > 0.4 * n);
    }
  }
}

TEST_CASE("Stability: no motion at all is a clear error naming the file, not a trajectory") {
  SimOptions o = test::sample_scene(0.1, 31);
  o.release_time_s = o.duration_s - 1e-3;  // at rest until the last millisecond
  const Run r = run(o);
  CHECK_FALSE(r.ok);
  CHECK_THAT(r.error, Catch::Contains("run.h5") && Catch::Contains("no motion"));
}

TEST_CASE("Stability: path rates near the aliasing limit lambda fs / 2 unwrap exactly, both phase rungs") {
  // A step of 0.99 pi per sample is 1.5 km/s of path at 10 GHz and 200 kHz: far beyond any
  // drop, but the tracker must not slip below the limit (above it the sense is ambiguous in
  // the samples themselves: no method can tell). With 20 dB of noise (0.07 rad per sample)
  // a step of pi / 2 leaves a margin of 11 noise sigmas of the increment: no slip in 10^5.
  for (const auto method : {PhaseOptions::Method::Atan2, PhaseOptions::Method::Increments}) {
    PhaseOptions po;
    po.method = method;
    po.arctan = PhaseOptions::Arctan::Polynomial;
    for (const double step : {0.99 * M_PI, -0.99 * M_PI}) {
      std::vector<std::complex<double>> z(2000);
      for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::polar(1.0, std::remainder(step * double(i), 2 * M_PI));
      std::vector<double> out(z.size());
      PhaseTracker t(po);
      t.process(z.data(), z.size(), 1, out.data(), 1);
      CHECK(out.back() - out.front() == Approx(step * 1999).epsilon(1e-9));
      // The increments rung says these are outside its small-angle range (computed exactly).
      if (method == PhaseOptions::Method::Increments) CHECK(t.exact_increments() + 1 >= z.size() - 1);
    }
    std::mt19937_64 rng(7);
    std::normal_distribution<double> noise(0, 0.07);
    const std::size_t n = 100000;
    std::vector<std::complex<double>> z(n);
    for (std::size_t i = 0; i < n; ++i)
      z[i] = std::polar(1.0, std::remainder(M_PI / 2 * double(i), 2 * M_PI) + noise(rng));
    std::vector<double> out(n);
    PhaseTracker t(po);
    t.process(z.data(), n, 1, out.data(), 1);
    std::size_t slips = 0;
    for (std::size_t i = 1; i < n; ++i) slips += std::abs(out[i] - out[i - 1] - M_PI / 2) > M_PI;
    CHECK(slips == 0);
  }
}
