#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/locate/locate.h"
#include "libradar/locate/locate_closed_form.h"
#include "tests/support.h"

using namespace radar;

namespace {
// The bundled rig and a fourth receiver (test_locate.cpp's, above the others), cut to
// `receivers`.
Geometry drop_geometry(int receivers) {
  Geometry g = test::bundled_geometry();
  g.rx.push_back({1.3, -0.1, 1.2});
  g.rx.resize(std::size_t(receivers));
  return g;
}

// Corners, edges and centre of the box x, y in [-0.1, 0.1], z in [-0.2, 0.3].
std::vector<Vec3> field_of_view() {
  std::vector<Vec3> v;
  for (double x : {-0.1, 0.0, 0.1})
    for (double y : {-0.1, 0.0, 0.1})
      for (double z : {-0.2, 0.05, 0.3}) v.emplace_back(x, y, z);
  return v;
}

// The sample's release point: the hint of a first sample.
const Vec3 kRelease = test::bundled_sim().scene.initial_position_m;

std::vector<double> paths_at(const Geometry& g, const Vec3& p) {
  std::vector<double> d(g.rx.size());
  model_paths(g, BedModel{}, p, d.data());
  return d;
}

struct Comparison {
  double cf_rms_m = 0, gn_rms_m = 0, diff_rms_m = 0;  // closed form and GN against truth, and apart
};

// n noisy samples at truth, located by the closed form and by fast GN, both started at the
// truth (a warm start); vertical: x and y are the truth's for both.
Comparison compare_noisy(const Geometry& g, bool vertical, const Vec3& truth, double sigma, std::uint64_t seed, int n) {
  const ClosedFormLocator cf(g, vertical);
  LocateOptions opt;
  opt.vertical = vertical;
  const Locator gn(g, BedModel{}, opt);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  const std::vector<double> d0 = paths_at(g, truth);
  double cf2 = 0, gn2 = 0, diff2 = 0;
  for (int i = 0; i < n; ++i) {
    std::vector<double> d = d0;
    for (double& x : d) x += noise(rng);
    Vec3 p, q = truth;
    REQUIRE(cf.solve(d.data(), truth, p).ok);
    double res2;
    int it;
    gn.solve(d.data(), q, res2, it);
    cf2 += (p - truth).squaredNorm(), gn2 += (q - truth).squaredNorm(), diff2 += (p - q).squaredNorm();
  }
  return {std::sqrt(cf2 / n), std::sqrt(gn2 / n), std::sqrt(diff2 / n)};
}
}  // namespace

TEST_CASE("LocateClosedForm: exact on noise-free paths across the field of view, R = 3 and 4, and vertical") {
  struct Case {
    int receivers;
    bool vertical;
  };
  for (const Case c : {Case{3, false}, Case{4, false}, Case{1, true}, Case{3, true}, Case{4, true}}) {
    const Geometry g = drop_geometry(c.receivers);
    const ClosedFormLocator cf(g, c.vertical);
    for (const Vec3& truth : field_of_view()) {
      INFO("R " << c.receivers << (c.vertical ? " vertical" : "") << " at " << truth.transpose());
      const std::vector<double> d = paths_at(g, truth);
      // Vertical: x and y are known (the truth's), z is not.
      const Vec3 hint = c.vertical ? Vec3(truth.x(), truth.y(), kRelease.z()) : kRelease;
      Vec3 p;
      const ClosedFormStatus st = cf.solve(d.data(), hint, p);
      REQUIRE(st.ok);
      if (c.vertical) CHECK((p.x() == hint.x() && p.y() == hint.y()));
      // The pseudo-inverse of ~0.25 m baselines times ~3 m paths sums terms of up to ~1e2 m,
      // rounded to ~1e-14 m; the condition (< 1e3, 150 measured for R = 3, 6 for R = 4)
      // amplifies that to ~1e-11 m (1.5e-11 measured, from a hint 0.4 m away): 1e-9 is margin.
      CHECK(st.condition < 1e3);
      CHECK((p - truth).norm() < 1e-9);
    }
  }
}

TEST_CASE("LocateClosedForm: the same solution as Gauss-Newton on noisy paths when R = 3") {
  std::uint64_t seed = 11;
  for (const Vec3& truth : field_of_view()) {
    // 1e-4 m: the per-sample path noise at the sample's 33 dB (lambda / 2 pi / sqrt(2 SNR)).
    const Comparison c = compare_noisy(drop_geometry(3), false, truth, 1e-4, seed++, 1);
    // Three paths, three unknowns: both solve d(p) = paths exactly, so they agree to GN's
    // stopping step (1e-10 m, after which it converges quadratically) plus the closed
    // form's rounding (see the noise-free case): 1e-9 m.
    CHECK(c.diff_rms_m < 1e-9);
  }
}

TEST_CASE("LocateClosedForm: near Gauss-Newton's accuracy on noisy paths when R = 4") {
  const Geometry g = drop_geometry(4);
  const double sigma = 1e-4;
  for (const Vec3& truth : {Vec3(0, 0, 0.1), Vec3(0.1, -0.1, -0.2), Vec3(-0.1, 0.1, 0.3)}) {
    INFO("at " << truth.transpose());
    const Comparison c = compare_noisy(g, false, truth, sigma, 12, 2000);
    const double crb = sigma * gdop(g, truth);  // RMS error of the efficient estimate
    // GN is efficient here (test_locate.cpp: its RMS is sigma GDOP within 10 %).
    CHECK(c.gn_rms_m == Approx(crb).epsilon(0.1));
    // The closed form weights equation k by the receive leg |p - rx_k| (1.5 to 1.7 m) instead
    // of alike: a first-order difference from GN, measured at 4 to 8 % of the bound at any
    // sigma from 1e-5 to 1e-3 m (so not the step's second-order terms; without the step it
    // is 70 %); 0.15 is twice the measured.
    CHECK(c.diff_rms_m < 0.15 * crb);
    // To first order that difference is orthogonal to GN's error, so the RMS grows by
    // 1 + 0.15^2 / 2 at most: ~1 %; 2 % leaves room for the 2000 draws' spread of the ratio.
    CHECK(c.cf_rms_m < 1.02 * c.gn_rms_m);
  }
}

TEST_CASE("LocateClosedForm: vertical variant near vertical Gauss-Newton on noisy paths") {
  // Noisy, R = 3: z from three paths, by the closed form and by vertical GN (least squares).
  const Comparison c = compare_noisy(drop_geometry(3), true, Vec3(0, 0, 0.1), 1e-4, 13, 2000);
  // As in the R = 4 case: the leg weighting costs at most ~1 % of RMS, 2 % with the spread.
  CHECK(c.cf_rms_m < 1.02 * c.gn_rms_m);
}

TEST_CASE("LocateClosedForm: degenerate geometries report failure, never NaN") {
  const std::vector<double> paths(3, 3.0);
  SECTION("antennas coplanar with the target") {
    Geometry g = drop_geometry(3);
    for (auto& rx : g.rx) rx.z() = g.tx.z();
    const Vec3 truth(0.0, 0.05, g.tx.z());
    const std::vector<double> d = paths_at(g, truth);
    Vec3 p;
    const ClosedFormStatus st = locate_closed_form(g, d.data(), kRelease, false, p);
    CHECK_FALSE(st.ok);
    CHECK(st.rank_deficient);
    CHECK(st.condition > kClosedFormMaxCondition);  // reported, +inf when exactly singular
    CHECK(p == kRelease);
    CHECK_THAT(st.message, Catch::Contains("rank deficient"));
  }
  SECTION("coincident receivers: two rays the same") {
    Geometry g = drop_geometry(3);
    g.rx[1] = g.rx[0];
    const std::vector<double> d = paths_at(g, Vec3(0, 0, 0.1));
    std::vector<Vec3> pos(4);
    std::vector<double> many;
    for (int i = 0; i < 4; ++i) many.insert(many.end(), d.begin(), d.end());
    const LocateSummary s = locate_all_closed_form(g, many.data(), 4, kRelease, false, pos.data());
    CHECK(s.not_converged == 4);
    CHECK(s.rank_deficient == 4);
    for (const Vec3& p : pos) CHECK(p == kRelease);  // the start is kept, finite
    CHECK(std::isfinite(s.residual_rms_m));
  }
  SECTION("paths no position can have: shorter than the baselines, or not finite") {
    const Geometry g = drop_geometry(3);
    const double short_paths[3] = {0.1, 0.1, 0.1};
    const double nan_paths[3] = {3.0, NAN, 3.0};
    for (const double* d : {short_paths, nan_paths}) {
      Vec3 p;
      const ClosedFormStatus st = locate_closed_form(g, d, kRelease, false, p);
      CHECK_FALSE(st.ok);
      CHECK_FALSE(st.rank_deficient);
      CHECK_THAT(st.message, Catch::Contains("no real root"));
      CHECK(p.allFinite());
    }
  }
}

TEST_CASE("LocateClosedForm: a geometry translated by 1 km still locates") {
  const Vec3 offset(1000.0, -1000.0, 1000.0);
  Geometry g = drop_geometry(4);
  g.tx += offset;
  for (auto& rx : g.rx) rx += offset;
  const ClosedFormLocator cf(g, false);
  for (const Vec3& local : field_of_view()) {
    const Vec3 truth = local + offset;
    const std::vector<double> d = paths_at(g, truth);
    Vec3 p;
    REQUIRE(cf.solve(d.data(), kRelease + offset, p).ok);
    // Coordinates of ~1 km are rounded to ~1.1e-13 m, so the paths computed from them are
    // off by a few 1e-13 m; centring at tx keeps the equations' own rounding at the 3 m
    // scale. Those few 1e-13 m times the condition (< 1e3) stay below 1e-9 m (measured
    // 4e-11 m).
    CHECK((p - truth).norm() < 1e-9);
  }
}

TEST_CASE("LocateClosedForm: the batch hints each sample with the previous solution, and splits into blocks") {
  const Geometry g = drop_geometry(4);
  const std::size_t n = 200, R = 4;
  std::vector<double> paths(n * R);
  std::vector<Vec3> truth(n);
  for (std::size_t i = 0; i < n; ++i) {  // a fall from the release point with a little drift
    const double t = 1e-3 * double(i);
    truth[i] = kRelease + Vec3(0.02 * t, -0.01 * t, -0.5 * 9.81 * t * t);
    model_paths(g, BedModel{}, truth[i], paths.data() + i * R);
  }
  std::vector<Vec3> whole(n), blocks(n);
  const LocateSummary s = locate_all_closed_form(g, paths.data(), n, kRelease, false, whole.data());
  CHECK(s.samples == n);
  CHECK(s.not_converged == 0);
  CHECK(s.rank_deficient == 0);
  CHECK(s.residual_rms_m < 1e-12);  // exact paths: rounding of the 3 m paths only
  for (std::size_t i = 0; i < n; ++i) CHECK((whole[i] - truth[i]).norm() < 1e-9);
  const ClosedFormLocator cf(g, false);
  cf.locate_all(paths.data(), n / 2, kRelease, blocks.data());
  cf.locate_all(paths.data() + n / 2 * R, n - n / 2, blocks[n / 2 - 1], blocks.data() + n / 2);
  for (std::size_t i = 0; i < n; ++i) CHECK(blocks[i] == whole[i]);  // the same arithmetic
}

TEST_CASE("LocateClosedForm: ignores the bed, so a deep sample is biased by about (n - 1) depth") {
  const Geometry g = drop_geometry(3);
  Scene s;
  s.bed_refractive_index = 1.03;
  const BedModel bed = BedModel::from_scene(s);
  const Vec3 truth(0.0, 0.0, -0.10);
  double d[3];
  model_paths(g, bed, truth, d);
  Vec3 p;
  REQUIRE(locate_closed_form(g, d, kRelease, false, p).ok);
  // Each leg is ~3 mm longer (0.03 times ~10 cm in the bed): the sphere is placed
  // centimetres away (DESIGN.md §3: ~2 cm apparent extra depth), which GN with the bed avoids.
  CHECK((p - truth).norm() > 5e-3);
  CHECK((p - truth).norm() < 5e-2);
}

TEST_CASE("LocateClosedForm: construction names the receiver count") {
  CHECK_THROWS_WITH(ClosedFormLocator(drop_geometry(2), false), Catch::Contains("needs 3 to 16 receivers"));
  Geometry many = drop_geometry(3);
  many.rx.resize(17, Vec3(1, 1, 1));
  CHECK_THROWS_WITH(ClosedFormLocator(many, true), Catch::Contains("vertical needs 1 to 16 receivers"));
  Geometry none = drop_geometry(3);
  none.rx.clear();
  CHECK_THROWS_AS(ClosedFormLocator(none, true), ConfigError);
  CHECK_THROWS_WITH(ClosedFormLocator(none, true), Catch::Contains("vertical needs 1 to 16 receivers"));
}
