#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/locate.h"
#include "libradar/locate/rts_smoother.h"
#include "tests/support.h"

using namespace radar;

namespace {

// Positions with correlated Gaussian noise of covariance C (x y z), from a Cholesky factor.
std::vector<Vec3> noisy(const std::vector<Vec3>& truth, const Eigen::Matrix3d& C, std::uint64_t seed) {
  const Eigen::Matrix3d L = C.llt().matrixL();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0, 1);
  std::vector<Vec3> out(truth.size());
  for (std::size_t n = 0; n < truth.size(); ++n) out[n] = truth[n] + L * Vec3(nd(rng), nd(rng), nd(rng));
  return out;
}

// A track the white-jerk model holds exactly: a constant acceleration from a moving start.
std::vector<Vec3> ballistic(std::size_t n, double fs) {
  std::vector<Vec3> t(n);
  const Vec3 p0(0.01, -0.02, 0.2), v0(0.05, 0.02, -0.5), a(0.0, 0.0, -9.81);
  for (std::size_t i = 0; i < n; ++i) {
    const double s = double(i) / fs;
    t[i] = p0 + v0 * s + 0.5 * a * s * s;
  }
  return t;
}

// A track drawn from the white-jerk model itself (per axis, exact discretisation): the exact
// process noise is sqrt(q) D L xi with D = diag(h^2.5, h^1.5, h^0.5) and L the Cholesky factor
// of the well-conditioned [[1/20, 1/8, 1/6], [1/8, 1/3, 1/2], [1/6, 1/2, 1]].
std::vector<Vec3> white_jerk(std::size_t n, double fs, double q, std::uint64_t seed, std::vector<Vec3>* vel) {
  const double h = 1 / fs;
  Eigen::Matrix3d Qn;
  Qn << 1.0 / 20, 1.0 / 8, 1.0 / 6, 1.0 / 8, 1.0 / 3, 1.0 / 2, 1.0 / 6, 1.0 / 2, 1.0;
  const Eigen::Matrix3d L = std::sqrt(q) * Eigen::Vector3d(std::pow(h, 2.5), std::pow(h, 1.5), std::sqrt(h)).asDiagonal() *
                            Eigen::Matrix3d(Qn.llt().matrixL());
  Eigen::Matrix3d F;
  F << 1, h, h * h / 2, 0, 1, h, 0, 0, 1;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0, 1);
  std::vector<Vec3> t(n);
  vel->resize(n);
  Eigen::Matrix3d x;  // columns: axes; rows: p, v, a
  x << 0.01, -0.02, 0.2, 0.05, 0.02, -0.5, 0.0, 0.0, -9.81;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0)
      for (int a = 0; a < 3; ++a) x.col(a) = F * x.col(a) + L * Eigen::Vector3d(nd(rng), nd(rng), nd(rng));
    t[i] = x.row(0).transpose();
    (*vel)[i] = x.row(1).transpose();
  }
  return t;
}

}  // namespace

TEST_CASE("RTS: filtering in blocks equals one call") {
  const double fs = 200e3;
  const std::vector<Vec3> truth = ballistic(5000, fs);
  Eigen::Matrix3d C;
  C << 4e-8, 1e-8, -2e-8, 1e-8, 9e-8, 3e-8, -2e-8, 3e-8, 1.6e-7;
  const std::vector<Vec3> z = noisy(truth, C, 21);
  for (bool vertical : {false, true}) {
    RtsOptions opt;
    opt.vertical = vertical;
    RtsSmoother one(opt, fs), blocks(opt, fs);
    RtsStorage s1(z.size(), vertical), s2(z.size(), vertical);
    one.reset(z[0], C, s1);
    blocks.reset(z[0], C, s2);
    one.filter(z.data(), &C, 0, z.size(), s1);
    for (std::size_t a = 0, len = 1; a < z.size(); a += len, len = len * 3 % 1777 + 1)
      blocks.filter(z.data() + a, &C, 0, std::min(len, z.size() - a), s2);
    std::vector<Vec3> p1(z.size()), p2(z.size()), v1(z.size()), v2(z.size());
    one.smooth(s1, p1.data(), v1.data(), nullptr, nullptr);
    blocks.smooth(s2, p2.data(), v2.data(), nullptr, nullptr);
    bool same = true;
    for (std::size_t n = 0; n < z.size(); ++n) same = same && p1[n] == p2[n] && v1[n] == v2[n];
    CHECK(same);  // the same operations in the same order: bit-identical
    CHECK(one.summary().samples == blocks.summary().samples);
  }
}

TEST_CASE("RTS: on tracks drawn from its model the errors match the sigmas, on constant acceleration they stay below") {
  const double fs = 200e3;
  const std::size_t N = 40000;
  Eigen::Matrix3d C;  // a one-sided geometry's shape: z sharp, x y poorer and correlated
  C << 4e-8, 2e-8, 2e-9, 2e-8, 9e-8, 3e-9, 2e-9, 3e-9, 2.5e-9;  // correlations 0.33, 0.2, 0.2
  RtsOptions opt;
  for (int drawn = 1; drawn >= 0; --drawn) {
    std::vector<Vec3> vt;
    const std::vector<Vec3> truth = drawn ? white_jerk(N, fs, opt.jerk_psd, 25, &vt) : ballistic(N, fs);
    if (!drawn)
      for (std::size_t n = 0; n < N; ++n) vt.push_back(Vec3(0.05, 0.02, -0.5 - 9.81 * double(n) / fs));
    const std::vector<Vec3> z = noisy(truth, C, 25);
    RtsSmoother rts(opt, fs);
    RtsStorage st(N, false);
    rts.reset(z[0], C, st);
    rts.filter(z.data(), &C, 0, N, st);
    std::vector<Vec3> p(N), v(N), sp(N), sv(N);
    const RtsSummary sum = rts.smooth(st, p.data(), v.data(), sp.data(), sv.data());
    // The middle half (away from the ends, where the sigmas grow): RMS error against the RMS
    // reported sigma per axis. Errors are correlated over the smoothing time (~100 samples for
    // the position, longer for the velocity), so 20000 samples hold ~100-200 independent ones:
    // the RMS is known to ~5-10 % (over seeds 24-27 the ratios spread 0.77-1.12 for the
    // velocity, 0.81-1.10 for the position); 25 % allows that.
    for (int a = 0; a < 3; ++a) {
      double e2 = 0, s2 = 0, ev2 = 0, sv2 = 0;
      for (std::size_t n = N / 4; n < 3 * N / 4; ++n) {
        e2 += std::pow(p[n][a] - truth[n][a], 2), s2 += sp[n][a] * sp[n][a];
        ev2 += std::pow(v[n][a] - vt[n][a], 2), sv2 += sv[n][a] * sv[n][a];
      }
      std::printf("RTS %s axis %d: position RMSE %.3e sigma %.3e (measurement %.3e); velocity RMSE %.3e sigma %.3e\n",
                  drawn ? "white jerk" : "constant acceleration", a, std::sqrt(e2 / (N / 2)), std::sqrt(s2 / (N / 2)),
                  std::sqrt(C(a, a)), std::sqrt(ev2 / (N / 2)), std::sqrt(sv2 / (N / 2)));
      if (drawn) {
        CHECK(std::sqrt(e2 / s2) == Approx(1.0).epsilon(0.25));
        CHECK(std::sqrt(ev2 / sv2) == Approx(1.0).epsilon(0.25));
      } else {
        // No jerk in the truth: only the noise part of the reported sigma is exercised.
        CHECK(std::sqrt(e2 / s2) < 1.2);
        CHECK(std::sqrt(ev2 / sv2) < 1.2);
      }
      CHECK(std::sqrt(e2 / (N / 2)) < 0.3 * std::sqrt(C(a, a)));  // smoothing over ~100 samples: ~1/sqrt(100)
    }
    // Innovations of the stated covariance: NIS per coordinate 1 +- sqrt(2 / (3 N)) ~ 0.004,
    // plus the prediction's share (small: the filter's gain is ~1/100).
    CHECK(sum.mean_nis == Approx(1.0).margin(0.05));
    CHECK(sum.skipped == 0);
  }
}

TEST_CASE("RTS: a drop located per sample is smoothed well below the per-sample bound") {
  SimOptions sim = test::sample_scene(0.10, 23);
  const MotionModel motion(sim);
  const Geometry& g = sim.geometry;
  const BedModel bed = BedModel::from_scene(sim.scene);
  const double fs = sim.sample_rate_hz, lambda = wavelength_m(sim.carrier_frequency_hz, sim.scene);
  const std::size_t N = std::size_t(std::llround(sim.duration_s * fs)), R = g.rx.size();
  const double snr = std::pow(10.0, sim.snr_db / 10), sd = lambda / (2 * M_PI) / std::sqrt(2 * snr);
  const std::vector<double> sigma(R, sd);
  std::mt19937_64 rng(23);
  std::normal_distribution<double> nd(0, sd);
  std::vector<double> paths(N * R);
  std::vector<Vec3> truth(N), vt(N), located(N);
  for (std::size_t n = 0; n < N; ++n) {
    const MotionState ms = motion.at(double(n) / fs);
    truth[n] = ms.position_m, vt[n] = ms.velocity_mps;
    model_paths(g, bed, truth[n], &paths[n * R]);
    for (std::size_t k = 0; k < R; ++k) paths[n * R + k] += nd(rng);
  }
  LocateOptions lo;
  lo.vertical = true;
  Locator(g, bed, lo).locate_all(paths.data(), N, sim.scene.initial_position_m, located.data());
  // Measurement covariance per sample, computed block by block into a small scratch (as a
  // pipeline would), and the filter fed the same blocks.
  RtsOptions opt;
  opt.vertical = true;
  RtsSmoother rts(opt, fs);
  RtsStorage st(N, true);
  const std::size_t B = 4096;
  std::vector<Eigen::Matrix3d> cov(B);
  rts.reset(located[0], locate_covariance(g, located[0], sigma.data(), true), st);
  for (std::size_t a = 0; a < N; a += B) {
    const std::size_t n = std::min(B, N - a);
    for (std::size_t i = 0; i < n; ++i) cov[i] = locate_covariance(g, located[a + i], sigma.data(), true);
    rts.filter(located.data() + a, cov.data(), 1, n, st);
  }
  std::vector<Vec3> p(N), v(N), sp(N);
  rts.smooth(st, p.data(), v.data(), sp.data(), nullptr);
  const std::vector<double> snrs(R, snr);
  const double per_sample = cramer_rao(g, sim.scene.initial_position_m, snrs, lambda).z_sigma_vertical_m;
  double e2 = 0, el2 = 0, ev2 = 0;
  for (std::size_t n = 0; n < N; ++n) {
    e2 += std::pow(p[n].z() - truth[n].z(), 2) / N;
    el2 += std::pow(located[n].z() - truth[n].z(), 2) / N;
    ev2 += std::pow(v[n].z() - vt[n].z(), 2) / N;
  }
  std::printf("RTS drop: z RMSE %.3e m (per-sample locate %.3e, CRB %.3e), vz RMSE %.3e m/s, reported sigma %.3e m\n",
              std::sqrt(e2), std::sqrt(el2), per_sample, std::sqrt(ev2), sp[N / 2].z());
  CHECK(std::sqrt(el2) == Approx(per_sample).epsilon(0.15));  // the locate sits at the bound (sanity)
  // The smoothing time (r / q)^(1/6) ~ 0.5 ms ~ 100 samples: ~1/sqrt(100) of the per-sample
  // error where the model holds; the jumps of acceleration at contact and stop add a little.
  CHECK(std::sqrt(e2) < 0.25 * per_sample);
  // Velocity: noise of the white-jerk smoother ~ sigma / (T^1.5 sqrt(fs)) ~ 1e-3 m/s; the
  // acceleration jumps bias it briefly. 0.01 m/s is 0.5 % of the 1.4 m/s impact.
  CHECK(std::sqrt(ev2) < 0.01);
}

TEST_CASE("RTS: options and storage name the problem") {
  RtsOptions o;
  o.jerk_psd = 0;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { o.validate(); }), Catch::Contains("rts.jerk_psd"));
  o = RtsOptions{};
  o.initial_velocity_sigma_mps = -1;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { o.validate(); }), Catch::Contains("rts.initial_velocity_sigma_mps"));
  o = RtsOptions{};
  o.initial_accel_sigma_mps2 = 0;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { o.validate(); }), Catch::Contains("rts.initial_accel_sigma_mps2"));
  CHECK_THAT(test::thrown_message<ConfigError>([] { RtsSmoother(RtsOptions{}, 0.0); }),
             Catch::Contains("rts.sample_rate_hz"));
  RtsSmoother rts(RtsOptions{}, 1e3);
  RtsStorage small(4, false), vertical(4, true);
  const Eigen::Matrix3d C = Eigen::Matrix3d::Identity() * 1e-8;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { rts.reset(Vec3::Zero(), C, vertical); }),
             Catch::Contains("other mode"));
  rts.reset(Vec3::Zero(), C, small);
  const std::vector<Vec3> z(5, Vec3::Zero());
  CHECK_THAT(test::thrown_message<ConfigError>([&] { rts.filter(z.data(), &C, 0, 5, small); }),
             Catch::Contains("storage for 4 samples"));
}
