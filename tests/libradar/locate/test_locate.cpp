#include <catch2/catch.hpp>

#include <random>

#include "libradar/base/errors.h"
#include "libradar/locate/locate.h"
#include "tests/support.h"

using namespace radar;

namespace {
// The bundled rig (antennas 1.4 m to +x, elevated, as at the lab bench) and a fourth
// receiver above the others.
Geometry one_side() {
  Geometry g = test::bundled_geometry();
  g.rx.push_back({1.3, -0.1, 1.2});
  return g;
}
}  // namespace

TEST_CASE("Locate: recovers points across the field of view from exact paths") {
  const Geometry g = one_side();
  const BedModel air;
  for (int mode = 0; mode < 2; ++mode) {
    LocateOptions opt;
    opt.mode = mode ? LocateOptions::Mode::Accurate : LocateOptions::Mode::Fast;
    const Locator loc(g, air, opt);
    for (double x : {-0.1, 0.0, 0.12})
      for (double y : {-0.1, 0.1})
        for (double z : {-0.15, 0.0, 0.3}) {
          const Vec3 truth(x, y, z);
          double d[4];
          model_paths(g, air, truth, d);
          Vec3 p(0, 0, 0.1);  // a cold start 20 cm away
          double res2;
          int it;
          REQUIRE(loc.solve(d, p, res2, it));
          // Exact paths: the solution is exact to the GN tolerance (1e-10 m) times GDOP.
          CHECK((p - truth).norm() < 1e-8);
        }
  }
}

TEST_CASE("Locate: the planar model recovers points of its plane exactly, and only Gauss-Newton solves it") {
  const Geometry g = one_side();
  LocateOptions opt;
  opt.plane_azimuth_rad = M_PI / 6;
  const Vec3 u(std::cos(M_PI / 6), std::sin(M_PI / 6), 0), start(0.01, -0.02, 0.1);
  const Locator loc(g, BedModel{}, opt);
  for (double s : {-0.08, 0.0, 0.05})
    for (double z : {-0.15, 0.0, 0.25}) {
      const Vec3 truth = start + s * u + Vec3(0, 0, z - start.z());
      double d[4];
      model_paths(g, BedModel{}, truth, d);
      Vec3 p = start;
      double res2;
      int it;
      REQUIRE(loc.solve(d, p, res2, it));
      CHECK((p - truth).norm() < 1e-8);  // exact paths: the GN tolerance times the GDOP
    }
  opt.mode = LocateOptions::Mode::Accurate;
  CHECK_THROWS_AS(Locator(g, BedModel{}, opt), ConfigError);
  CHECK_THROWS_WITH(Locator(g, BedModel{}, opt), Catch::Contains("locate.mode fast"));
  opt.mode = LocateOptions::Mode::Fast, opt.plane_azimuth_rad = 4;
  CHECK_THROWS_WITH(Locator(g, BedModel{}, opt), Catch::Contains("locate.plane_azimuth_rad"));
}

TEST_CASE("Locate: the bed's slower wave is in the model, so a deep point is found where it is") {
  const Geometry g = one_side();
  Scene s;
  s.bed_refractive_index = 1.03;
  const BedModel bed = BedModel::from_scene(s);
  const Vec3 truth(0.01, -0.02, -0.10);
  double d[4];
  model_paths(g, bed, truth, d);
  const Locator with(g, bed, LocateOptions{}), without(g, BedModel{}, LocateOptions{});
  Vec3 p(0, 0, 0.05), q(0, 0, 0.05);
  double r2;
  int it;
  with.solve(d, p, r2, it);
  without.solve(d, q, r2, it);
  // Exact paths: the solution is exact to the tolerance times the GDOP.
  CHECK((p - truth).norm() < 1e-8);
  // Ignoring the index misplaces the sphere by centimetres (DESIGN.md §3: ~2 cm at 10 cm).
  CHECK((q - truth).norm() > 5e-3);
}

TEST_CASE("Locate: length in the bed follows the cylinder") {
  BedModel bed{0.0, 0.15, 0.23, 0.03};
  const double up[3] = {0.0, 0.0, 1.0};
  const double p[3] = {0.0, 0.0, -0.1};
  CHECK(length_in_bed(p, up, bed) == Approx(0.1));  // straight up through the surface
  const double side[3] = {1.0, 0.0, -0.1};
  CHECK(length_in_bed(p, side, bed) == Approx(0.15));  // out through the wall
  const double above[3] = {0.0, 0.0, 0.1};
  CHECK(length_in_bed(above, up, bed) == 0.0);
}

TEST_CASE("Locate: noise maps to position by the GDOP") {
  const Geometry g = one_side();
  const Locator loc(g, BedModel{}, LocateOptions{});
  std::mt19937_64 rng(3);
  const double sigma = 1e-4;
  std::normal_distribution<double> noise(0, sigma);
  const Vec3 truth(0, 0, 0.1);
  double d0[4];
  model_paths(g, BedModel{}, truth, d0);
  double s2 = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    double d[4];
    for (int k = 0; k < 4; ++k) d[k] = d0[k] + noise(rng);
    Vec3 p = truth;
    double r2;
    int it;
    loc.solve(d, p, r2, it);
    s2 += (p - truth).squaredNorm() / n;
  }
  // E|p - truth|^2 = sigma^2 GDOP^2 for a linear least-squares estimate; 4000 draws give
  // the RMS to about 2 % (chi-square with ~12000 dof), so 10 % is generous.
  CHECK(std::sqrt(s2) == Approx(sigma * gdop(g, truth)).epsilon(0.1));
}

TEST_CASE("Locate: options and geometry name the bad field") {
  LocateOptions o;
  o.max_iterations = 0;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("locate.max_iterations"));
  Geometry g = one_side();
  g.rx.resize(2);
  CHECK_THROWS_WITH(Locator(g, BedModel{}, LocateOptions{}), Catch::Contains("3 to 16 receivers"));
}
