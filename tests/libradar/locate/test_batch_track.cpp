#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/locate/batch_track.h"
#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/locate.h"
#include "tests/support.h"

using namespace radar;

namespace {

// A drop with known truth: the simulator's motion (rest, free fall, the seed's penetration,
// rest), paths from model_paths() plus white noise of the CRB path sigma at the scene's SNR.
struct Drop {
  SimOptions sim;
  std::vector<double> paths;
  std::vector<Vec3> truth, fast;  // truth and the per-sample Gauss-Newton locate
  std::vector<double> sigma;      // per receiver [m]
  std::size_t N = 0, release = 0;
  double contact_s = 0, speed = 0, lambda = 0;
};

Drop make_drop(double height_m, std::uint64_t seed, double fs = 200e3, Vec3 lateral = Vec3::Zero(),
               double duration_s = 0.0, bool vertical_locate = true, double gravity_mps2 = 9.81) {
  Drop d;
  d.sim = test::sample_scene(height_m, seed);
  d.sim.scene.gravity_mps2 = gravity_mps2;  // the data's g; the fits are given the scene's 9.81
  d.sim.sample_rate_hz = fs;
  d.sim.lateral_velocity_mps = lateral;
  if (duration_s > 0) d.sim.duration_s = duration_s;
  const MotionModel motion(d.sim);
  const Geometry& g = d.sim.geometry;
  const BedModel bed = BedModel::from_scene(d.sim.scene);
  const std::size_t R = g.rx.size();
  d.N = std::size_t(std::llround(d.sim.duration_s * fs));
  d.release = std::size_t(std::ceil(d.sim.release_time_s * fs));
  d.contact_s = motion.contact_time_s();
  d.speed = motion.impact_speed_mps();
  d.lambda = wavelength_m(d.sim.carrier_frequency_hz, d.sim.scene);
  const double snr = std::pow(10.0, d.sim.snr_db / 10);
  d.sigma.assign(R, d.lambda / (2 * M_PI) / std::sqrt(2 * snr));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  d.paths.resize(d.N * R);
  d.truth.resize(d.N);
  for (std::size_t n = 0; n < d.N; ++n) {
    d.truth[n] = motion.at(double(n) / fs).position_m;
    model_paths(g, bed, d.truth[n], &d.paths[n * R]);
    for (std::size_t k = 0; k < R; ++k) d.paths[n * R + k] += d.sigma[k] * noise(rng);
  }
  LocateOptions lo;
  lo.vertical = vertical_locate;
  d.fast.resize(d.N);
  Locator(g, bed, lo).locate_all(d.paths.data(), d.N, d.sim.scene.initial_position_m, d.fast.data());
  d.sim.scene.gravity_mps2 = 9.81;
  return d;
}

BatchTrackInput input_of(const Drop& d, bool with_positions = true) {
  BatchTrackInput in;
  in.paths_m = d.paths.data();
  in.samples = d.N;
  in.path_sigma_m = d.sigma;
  in.sample_rate_hz = d.sim.sample_rate_hz;
  in.release_index = d.release;
  in.positions_m = with_positions ? d.fast.data() : nullptr;
  return in;
}

// RMS of one coordinate's error over [from, to).
double rmse(const std::vector<Vec3>& a, const std::vector<Vec3>& b, int axis, std::size_t from, std::size_t to) {
  double s = 0;
  for (std::size_t n = from; n < to; ++n) s += std::pow(a[n][axis] - b[n][axis], 2);
  return std::sqrt(s / double(to - from));
}

double fall_time(const Drop& d) { return d.contact_s - d.sim.release_time_s; }

}  // namespace

TEST_CASE("BatchTrack: vertical drop, impact speed at the Cramer-Rao bound and heights far below the per-sample bound") {
  Drop d = make_drop(0.20, 11);
  // The motion detector reports the release late: 100 samples (0.5 ms) here.
  BatchTrackInput in = input_of(d);
  in.release_index += 100;
  BatchTrackOptions opt;
  opt.vertical = true;
  std::vector<Vec3> pos(d.N), vel(d.N);
  const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, in, opt, pos.data(), vel.data());
  INFO(r.brief());
  REQUIRE(r.ok);
  REQUIRE(r.impact_found);
  REQUIRE(r.flight_fitted);
  // Refinement moves the release to the parabola's vertex: within a few samples of the truth
  // (the vertex time has sigma ~ sigma_v / g ~ 1e-5 s = 2 samples).
  CHECK(std::abs(double(r.release_index) - d.sim.release_time_s * d.sim.sample_rate_hz) < 10);
  CHECK(std::abs(r.contact_time_s - d.contact_s) < 5e-6);  // sigma_t = sigma_z / v ~ 1e-7 s; 5 us is one sample
  // Truth within 3 sigma (fixed seed: a deterministic draw of a 0.3 % event).
  CHECK(std::abs(r.impact_speed_mps - d.speed) < 3 * r.impact_speed_sigma_mps);
  // The sigma against the bound for a free fall of the same length with independent height
  // noise of the per-sample vertical CRB at mid-fall: the bound's sigma_z varies by ~10 % along
  // the fall (geometry) and the knots after contact add a little information; 25 % covers both.
  const Vec3 mid = d.truth[(d.release + std::size_t(d.contact_s * d.sim.sample_rate_hz)) / 2];
  const std::vector<double> snr(3, std::pow(10.0, d.sim.snr_db / 10));
  const CramerRaoBound crb = cramer_rao(d.sim.geometry, mid, snr, d.lambda);
  const double bound = impact_speed_bound(crb.z_sigma_vertical_m, d.sim.sample_rate_hz, fall_time(d), -d.speed,
                                          d.speed, d.sim.scene.gravity_mps2);
  CHECK(r.impact_speed_sigma_mps == Approx(bound).epsilon(0.25));
  // White noise of the stated sigma: chi2/dof = 1 +- sqrt(2 / (N R)) ~ 0.003; 0.02 leaves room
  // for the prior's small smoothing bias after contact.
  CHECK(r.reduced_chi2 == Approx(1.0).margin(0.02));
  CHECK(r.flight_reduced_chi2 == Approx(1.0).margin(0.03));
  // Heights: the per-sample bound is the CRB of one sample; the batch, a handful of parameters
  // for the fall and knots with a prior after it, must be well below it everywhere.
  const std::size_t nc = r.contact_index;
  const double per_sample = crb.z_sigma_vertical_m;
  const double fall_rmse = rmse(pos, d.truth, 2, d.release, nc), pen_rmse = rmse(pos, d.truth, 2, nc, d.N);
  const double fast_rmse = rmse(d.fast, d.truth, 2, d.release, d.N);
  std::printf("BatchTrack vertical: speed %.6f +- %.6f (truth %.6f, bound %.6f) m/s; z RMSE fall %.2e, after contact "
              "%.2e, per-sample locate %.2e, CRB %.2e m; %d iterations, %.3f s\n",
              r.impact_speed_mps, r.impact_speed_sigma_mps, d.speed, bound, fall_rmse, pen_rmse, fast_rmse, per_sample,
              r.iterations, r.total_time_s);
  CHECK(fast_rmse == Approx(per_sample).epsilon(0.15));  // the fast locate sits at the bound (sanity of the scene)
  CHECK(fall_rmse < 0.05 * per_sample);  // N ~ 4e4 samples, 2 parameters: ~ sqrt(2 / N) ~ 0.007 of it
  CHECK(pen_rmse < 0.3 * per_sample);    // knots of K = 40 samples alone would give 1/sqrt(40) = 0.16
  // Velocity from the model: the fall's is exact to the parabola's sigma.
  const std::size_t before = nc - 200;
  CHECK(std::abs(vel[before].z() - (-d.sim.scene.gravity_mps2 * (before / d.sim.sample_rate_hz - d.sim.release_time_s))) <
        5 * r.impact_speed_sigma_mps);
}

TEST_CASE("BatchTrack: g free recovers the data's g, a window observes the flight's end only") {
  // The data fall with 9.6 m/s^2 (a drag, or a depth scale 2 % off), the scene says 9.81.
  Drop d = make_drop(0.20, 19, 200e3, Vec3::Zero(), 0.0, true, 9.6);
  const BatchTrackInput in = input_of(d);
  BatchTrackOptions opt;
  opt.vertical = true;
  const BatchTrackResult known = batch_track(d.sim.geometry, d.sim.scene, in, opt, nullptr, nullptr);
  opt.free_gravity = true;
  const BatchTrackResult free = batch_track(d.sim.geometry, d.sim.scene, in, opt, nullptr, nullptr);
  INFO(known.brief() << "\n" << free.brief());
  REQUIRE(free.ok);
  REQUIRE(free.impact_found);
  CHECK(known.gravity_mps2 == 9.81);
  CHECK(known.gravity_sigma_mps2 == 0);
  // g within 4 of its sigmas, the speed within 3 (fixed seed); g known cannot fit the paths
  // (a parabola of the wrong curvature: chi2/dof far beyond 1) or, if it does, is biased.
  CHECK(std::abs(free.gravity_mps2 - 9.6) < 4 * free.gravity_sigma_mps2);
  CHECK(std::abs(free.impact_speed_mps - d.speed) < 3 * free.impact_speed_sigma_mps);
  CHECK(free.reduced_chi2 == Approx(1.0).margin(0.02));  // white noise of the stated sigma, as above
  CHECK((!known.ok || std::abs(known.impact_speed_mps - d.speed) > 10 * known.impact_speed_sigma_mps));
  // The window: the flight observed over its last 50 ms (10000 samples), the parabola before it
  // extrapolated; the speed still within 3 sigma, a larger sigma (fewer samples, shorter T).
  opt.max_window_s = 0.05;
  const BatchTrackResult window = batch_track(d.sim.geometry, d.sim.scene, in, opt, nullptr, nullptr);
  INFO(window.brief());
  REQUIRE(window.ok);
  CHECK(window.contact_index - window.window_start_index == 10000);
  CHECK(free.window_start_index == free.release_index);
  CHECK(std::abs(window.impact_speed_mps - d.speed) < 3 * window.impact_speed_sigma_mps);
  CHECK(window.impact_speed_sigma_mps > 2 * free.impact_speed_sigma_mps);
  CHECK(std::abs(window.gravity_mps2 - 9.6) < 4 * window.gravity_sigma_mps2);
  std::printf("BatchTrack g free: g %.5f +- %.5f, speed %.6f +- %.6f (truth %.6f); g known: %s, speed %.6f; "
              "50 ms window: g %.4f +- %.4f, speed %.6f +- %.6f\n",
              free.gravity_mps2, free.gravity_sigma_mps2, free.impact_speed_mps, free.impact_speed_sigma_mps, d.speed,
              known.ok ? "ok" : known.message.c_str(), known.impact_speed_mps, window.gravity_mps2,
              window.gravity_sigma_mps2, window.impact_speed_mps, window.impact_speed_sigma_mps);
}

TEST_CASE("BatchTrack: free mode with lateral drift") {
  const Vec3 lateral(0.04, -0.03, 0.0);
  Drop d = make_drop(0.10, 12, 200e3, lateral, 0.0, false);
  BatchTrackOptions opt;
  std::vector<Vec3> pos(d.N);
  const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, pos.data(), nullptr);
  INFO(r.brief());
  REQUIRE(r.ok);
  const double truth_speed = std::sqrt(d.speed * d.speed + lateral.squaredNorm());
  CHECK(std::abs(r.impact_speed_mps - truth_speed) < 3 * r.impact_speed_sigma_mps);
  CHECK((r.release_velocity_mps.head<2>() - lateral.head<2>()).norm() <
        3 * std::sqrt(r.flight_cov(3, 3) + r.flight_cov(4, 4)));  // lateral velocity within 3 sigma
  CHECK(r.reduced_chi2 == Approx(1.0).margin(0.02));               // as in the vertical case
  const std::vector<double> snr(3, std::pow(10.0, d.sim.snr_db / 10));
  const CramerRaoBound crb = cramer_rao(d.sim.geometry, d.sim.scene.initial_position_m, snr, d.lambda);
  for (int a = 0; a < 3; ++a) {
    const double per_sample = std::sqrt(crb.position_cov(a, a));
    const double e = rmse(pos, d.truth, a, d.release, d.N);
    std::printf("BatchTrack free: axis %d RMSE %.2e m, per-sample CRB %.2e m\n", a, e, per_sample);
    CHECK(e < 0.3 * per_sample);  // as in the vertical case, per axis
  }
  std::printf("BatchTrack free: speed %.6f +- %.6f (truth %.6f) m/s; %s\n", r.impact_speed_mps, r.impact_speed_sigma_mps,
              truth_speed, r.brief().c_str());
}

TEST_CASE("BatchTrack: release at the surface is not fitted as a fall") {
  Drop d = make_drop(0.0, 13);
  BatchTrackOptions opt;
  opt.vertical = true;
  std::vector<Vec3> pos(d.N);
  const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, pos.data(), nullptr);
  INFO(r.brief());
  REQUIRE(r.ok);
  CHECK_FALSE(r.flight_fitted);
  CHECK(r.impact_speed_mps == 0.0);  // at rest at the contact height: sqrt(2 g 0)
  const std::vector<double> snr(3, std::pow(10.0, d.sim.snr_db / 10));
  const double per_sample = cramer_rao(d.sim.geometry, d.sim.scene.initial_position_m, snr, d.lambda).z_sigma_vertical_m;
  CHECK(rmse(pos, d.truth, 2, d.release, d.N) < 0.3 * per_sample);  // as after contact in the drop
  CHECK(r.reduced_chi2 == Approx(1.0).margin(0.02));
}

TEST_CASE("BatchTrack: a 5 mm fall is fitted, at the bound") {
  Drop d = make_drop(0.005, 14);
  BatchTrackOptions opt;
  opt.vertical = true;
  const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, nullptr, nullptr);
  INFO(r.brief());
  REQUIRE(r.ok);
  REQUIRE(r.flight_fitted);
  CHECK(std::abs(r.impact_speed_mps - d.speed) < 3 * r.impact_speed_sigma_mps);
  const std::vector<double> snr(3, std::pow(10.0, d.sim.snr_db / 10));
  const double sz = cramer_rao(d.sim.geometry, d.sim.scene.initial_position_m, snr, d.lambda).z_sigma_vertical_m;
  const double bound = impact_speed_bound(sz, d.sim.sample_rate_hz, fall_time(d), -d.speed, d.speed, 9.81);
  CHECK(r.impact_speed_sigma_mps == Approx(bound).epsilon(0.25));  // as for the 20 cm drop
}

TEST_CASE("BatchTrack: every sample or K-sample means give the same fit") {
  // Averaging error bounded in batch_track.cpp at ~1e-8 m, far below the noise: the two fits
  // differ by a small part of sigma. 50 kHz keeps the per-sample fit quick.
  Drop d = make_drop(0.05, 15, 50e3);
  BatchTrackOptions opt;
  opt.vertical = true;
  opt.knot_spacing = 10;
  const BatchTrackResult a = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, nullptr, nullptr);
  opt.average_observations = false;
  const BatchTrackResult b = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, nullptr, nullptr);
  INFO(a.brief() << "\n" << b.brief());
  REQUIRE(a.ok);
  REQUIRE(b.ok);
  // Same data, same model: the fits differ only by what the within-block spread of the noise
  // adds (the per-sample fit sees the same information); 0.1 sigma is a loose cap.
  CHECK(std::abs(a.impact_speed_mps - b.impact_speed_mps) < 0.1 * a.impact_speed_sigma_mps);
  CHECK(a.impact_speed_sigma_mps == Approx(b.impact_speed_sigma_mps).epsilon(0.02));
  CHECK(b.residual_blocks > 5 * a.residual_blocks);
}

TEST_CASE("BatchTrack: the problem grows linearly with the recording") {
  // Same drop, three times the rest after it: knots, residual blocks and Jacobian nonzeros grow
  // in proportion to the samples after contact, the iterations do not grow.
  Drop a = make_drop(0.05, 16, 200e3, Vec3::Zero(), 0.2);
  Drop b = make_drop(0.05, 16, 200e3, Vec3::Zero(), 0.6);
  BatchTrackOptions opt;
  opt.vertical = true;
  const BatchTrackResult ra = batch_track(a.sim.geometry, a.sim.scene, input_of(a), opt, nullptr, nullptr);
  const BatchTrackResult rb = batch_track(b.sim.geometry, b.sim.scene, input_of(b), opt, nullptr, nullptr);
  INFO(ra.brief() << "\n" << rb.brief());
  REQUIRE(ra.ok);
  REQUIRE(rb.ok);
  // Linear: each added knot interval brings its K-sample mean (R residuals on 2 knots) and one
  // third difference (1 residual on 4 knots) in vertical mode, 3 x 2 + 4 = 10 nonzeros, and
  // nothing else grows.
  REQUIRE(rb.knots > ra.knots);
  CHECK(double(rb.jacobian_nonzeros - ra.jacobian_nonzeros) / double(rb.knots - ra.knots) == Approx(10.0).epsilon(1e-3));
  CHECK(double(rb.residual_blocks - ra.residual_blocks) / double(rb.knots - ra.knots) == Approx(2.0).epsilon(1e-3));
  CHECK(double(rb.knots) / double(ra.knots) == Approx(double(b.N - rb.contact_index) / double(a.N - ra.contact_index)).epsilon(0.01));
  CHECK(rb.iterations <= ra.iterations + 2);
  std::printf("BatchTrack scaling: %zu samples %.3f s (%d it), %zu samples %.3f s (%d it)\n", a.N, ra.total_time_s,
              ra.iterations, b.N, rb.total_time_s, rb.iterations);
}

TEST_CASE("BatchTrack: data it cannot fit give ok = false and a reason, never NaN") {
  Drop d = make_drop(0.05, 17);
  BatchTrackOptions opt;
  opt.vertical = true;
  std::vector<Vec3> pos(d.N), vel(d.N);
  auto all_finite = [&] {
    for (std::size_t n = 0; n < d.N; ++n)
      if (!pos[n].allFinite() || !vel[n].allFinite()) return false;
    return true;
  };
  SECTION("one iteration cannot converge from a start 5 cm off") {
    BatchTrackInput in = input_of(d);
    std::vector<Vec3> off(d.fast);
    for (auto& p : off) p.z() += 0.05;
    in.positions_m = off.data();
    opt.max_iterations = 1;
    const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, in, opt, pos.data(), vel.data());
    CHECK_FALSE(r.ok);
    CHECK_THAT(r.message, Catch::Contains("did not converge"));
    CHECK(std::isfinite(r.impact_speed_mps));
    CHECK(all_finite());
  }
  SECTION("paths of another geometry") {
    Geometry wrong = d.sim.geometry;
    wrong.rx[0].y() += 0.05;  // a receiver 5 cm from where the paths were made
    const BatchTrackResult r = batch_track(wrong, d.sim.scene, input_of(d, false), opt, pos.data(), vel.data());
    CHECK_FALSE(r.ok);
    CHECK_THAT(r.message, Catch::Contains("does not fit"));
    CHECK(all_finite());
  }
  SECTION("a non-finite path") {
    d.paths[1000 * 3 + 1] = NAN;
    const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, pos.data(), vel.data());
    CHECK_FALSE(r.ok);
    CHECK_THAT(r.message, Catch::Contains("receiver 1 at sample 1000"));
    CHECK(all_finite());
  }
}

TEST_CASE("BatchTrack: options and inputs name the bad field") {
  auto bad = [](auto set) {
    BatchTrackOptions o;
    set(o);
    return test::thrown_message<ConfigError>([&] { o.validate(); });
  };
  CHECK_THAT(bad([](BatchTrackOptions& o) { o.knot_spacing = 1; }), Catch::Contains("batch.knot_spacing"));
  CHECK_THAT(bad([](BatchTrackOptions& o) { o.smoothing_order = 4; }), Catch::Contains("batch.smoothing_order"));
  CHECK_THAT(bad([](BatchTrackOptions& o) { o.smoothing_psd = 0; }), Catch::Contains("batch.smoothing_psd"));
  CHECK_THAT(bad([](BatchTrackOptions& o) { o.min_flight_samples = 1; }), Catch::Contains("batch.min_flight_samples"));
  CHECK_THAT(bad([](BatchTrackOptions& o) { o.max_iterations = 0; }), Catch::Contains("batch.max_iterations"));
  CHECK_THAT(bad([](BatchTrackOptions& o) { o.max_reduced_chi2 = 0.5; }), Catch::Contains("batch.max_reduced_chi2"));
  const SimOptions sim = test::sample_scene(0.05, 1);
  std::vector<double> paths(300, 2.0);
  BatchTrackInput in;
  in.paths_m = paths.data();
  in.samples = 100;
  in.sample_rate_hz = 1e3;
  in.path_sigma_m = {1e-4, 1e-4};
  auto run = [&] {
    return test::thrown_message<ConfigError>(
        [&] { batch_track(sim.geometry, sim.scene, in, BatchTrackOptions{}, nullptr, nullptr); });
  };
  CHECK_THAT(run(), Catch::Contains("batch.path_sigma_m.size"));
  in.path_sigma_m = {1e-4, 0.0, 1e-4};
  CHECK_THAT(run(), Catch::Contains("batch.path_sigma_m[1]"));
  in.path_sigma_m = {1e-4, 1e-4, 1e-4};
  in.release_index = 100;
  CHECK_THAT(run(), Catch::Contains("batch.release_index"));
}

TEST_CASE("Bench: BatchTrack throughput on 500k samples x 3 receivers", "[.bench]") {
  // Not a unit test (hidden: run by name): the rate the brief asks for, printed.
  Drop d = make_drop(0.20, 18, 200e3, Vec3::Zero(), 2.5);
  BatchTrackOptions opt;
  opt.vertical = true;
  for (int run = 0; run < 3; ++run) {
    const bool vertical = run < 2;
    opt.vertical = vertical;
    opt.knot_spacing = run == 1 ? 20 : 40;  // the default, and 20 for comparison
    if (!vertical) d = make_drop(0.20, 18, 200e3, Vec3(0.02, 0.01, 0), 2.5, false);
    std::vector<Vec3> pos(d.N), vel(d.N);
    const BatchTrackResult r = batch_track(d.sim.geometry, d.sim.scene, input_of(d), opt, pos.data(), vel.data());
    const double rmse_z = rmse(pos, d.truth, 2, d.release, d.N);
    std::printf("BatchTrack bench (%s, K = %d): %zu samples, z RMSE %.2e m, %s\n  solve %.3f s, covariance %.3f s, total %.3f s = %.1f x real time\n",
                vertical ? "vertical" : "free", opt.knot_spacing, d.N, rmse_z, r.brief().c_str(), r.solve_time_s, r.covariance_time_s,
                r.total_time_s, d.sim.duration_s / r.total_time_s);
    CHECK(r.ok);
  }
}
