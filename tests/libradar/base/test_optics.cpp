// The optical leg's derivatives (optical_leg_gradient) against central differences of its
// value and against Ceres' Jet derivative of the templated leg, at random points and
// antennas: grazing legs from low antennas, legs out through the side wall, in through the
// wall or the floor from outside, points above the bed, antennas exactly at the surface.
#include <catch2/catch.hpp>

#include <ceres/jet.h>

#include <Eigen/Eigenvalues>

#include <array>
#include <cmath>
#include <random>

#include "libradar/base/optics.h"

using namespace radar;

namespace {

const BedModel kBed{0.0, 0.15, 0.23, 0.05};  // n_bed = 1.05

// A leg's chord code at p and at p +- 2h along each axis: equal when a central difference of
// step h (and 2h, for its error estimate) stays on one side of every kink.
bool smooth_around(const Vec3& p, const Vec3& a, double h) {
  const unsigned c = chord_code(p, a, kBed);
  for (int i = 0; i < 3; ++i)
    for (double s : {-2 * h, 2 * h})
      if (chord_code(p + s * Vec3::Unit(i), a, kBed) != c) return false;
  return true;
}

double value(const Vec3& p, const Vec3& a) { return optical_leg(p.data(), a.data(), kBed); }
Vec3 gradient(const Vec3& p, const Vec3& a) {
  Vec3 g;
  double c;
  optical_leg_gradient(p, a, kBed, g, c);
  return g;
}

// Central differences of f (scalar or vector) along each axis with step h.
template <class F>
auto central(const F& f, const Vec3& p, double h, int i) {
  return (f(p + h * Vec3::Unit(i)) - f(p - h * Vec3::Unit(i))) / (2 * h);
}

struct Case {
  Vec3 p, a;
};

// Points in and around the bed (|x|, |y| < 0.25 m, z in [-0.3, 0.1] m: inside, beside, below and
// above it) and antennas 1.3 to 1.8 m from its axis, 0 (exactly at the surface) or 0.2 to 1 m
// high, plus some overhead (legs straight up through the surface) and some below the surface
// beside the bed (legs out through the wall, or in through it from outside).
std::vector<Case> cases() {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Case> out;
  for (int i = 0; i < 4000; ++i) {
    const Vec3 p(0.5 * u(rng) - 0.25, 0.5 * u(rng) - 0.25, -0.3 + 0.4 * u(rng));
    const double az = 2 * M_PI * u(rng), r = 1.3 + 0.5 * u(rng);
    double h;
    switch (i % 5) {
      case 0: h = 0.0; break;                          // antenna at the surface height
      case 1: h = -0.2 * u(rng); break;                // below it, beside the bed
      case 2: h = 0.2 + 0.3 * u(rng); break;           // low: grazing legs
      default: h = 0.2 + 0.8 * u(rng); break;
    }
    Vec3 a(r * std::cos(az), r * std::sin(az), h);
    if (i % 17 == 0) a = Vec3(0.3 * u(rng) - 0.15, 0.3 * u(rng) - 0.15, 1.0);  // overhead
    out.push_back({p, a});
  }
  return out;
}

}  // namespace

TEST_CASE("Optics: the leg's gradient is its central difference, within the difference's own error") {
  // Central differences err by h^2 f''' / 6 (truncation) plus eps |f| / h (rounding). The
  // truncation part is estimated from the same differences at h and 2h (Richardson: D(2h) -
  // D(h) = 3 c h^2 to leading order, so |D(h) - f'| ~ |D(2h) - D(h)| / 3); the tolerance is four
  // times that plus ten times the rounding bound, and a gradient wrong anywhere by more than the
  // differences' noise fails it. Points whose differences would straddle a kink (the chord's
  // end changes boundary within 2h) are left out: there the leg has no derivative.
  const double h = 1e-5, eps = 2.2e-16;
  std::array<int, 10> tested_codes{};
  int tested = 0, all = 0;
  for (const Case& c : cases()) {
    ++all;
    if (!smooth_around(c.p, c.a, h)) continue;
    ++tested, ++tested_codes[chord_code(c.p, c.a, kBed)];
    const Vec3 g = gradient(c.p, c.a);
    const auto f = [&](const Vec3& q) { return value(q, c.a); };
    for (int i = 0; i < 3; ++i) {
      const double d1 = central(f, c.p, h, i), d2 = central(f, c.p, 2 * h, i);
      const double tol = 4 * std::abs(d2 - d1) / 3 + 10 * eps * std::abs(f(c.p)) / h;
      INFO("p " << c.p.transpose() << " a " << c.a.transpose() << " axis " << i << " code "
                << chord_code(c.p, c.a, kBed));
      CHECK(std::abs(g[i] - d1) <= tol);
    }
  }
  CHECK(tested > 0.9 * all);  // kinks are rare: almost every point is tested
  // Every kind of chord was met (chord_code: 1 + 3 enter + leave, Leg 0, Slab 1, Wall 2):
  // missing the bed (0), from the point out through the top (2) or the wall (3), in through a
  // plane and out through the other (5) or the wall (6), in through the wall and out through a
  // plane (8) or the wall again (9).
  for (int code : {0, 2, 3, 5, 6, 8, 9}) {
    INFO("chord code " << code);
    CHECK(tested_codes[std::size_t(code)] > 10);
  }
}

TEST_CASE("Optics: the leg's gradient is Ceres' Jet derivative of the templated leg, everywhere") {
  // Both are exact derivatives of the same branch (bed_chord picks it for both), so they
  // differ by rounding only: a few eps times the largest term, which near a tangent to the wall
  // or a grazing leg is the gradient's own size.
  using Jet = ceres::Jet<double, 3>;
  for (const Case& c : cases()) {
    const Jet pj[3] = {Jet(c.p.x(), 0), Jet(c.p.y(), 1), Jet(c.p.z(), 2)};
    const Jet leg = optical_leg(pj, c.a.data(), kBed);
    Vec3 g;
    double curvature;
    CHECK(optical_leg_gradient(c.p, c.a, kBed, g, curvature) == Approx(leg.a).epsilon(1e-15));
    INFO("p " << c.p.transpose() << " a " << c.a.transpose());
    CHECK((g - Vec3(leg.v[0], leg.v[1], leg.v[2])).norm() <= 1e-12 * (1 + g.norm()));
  }
}

TEST_CASE("Optics: the leg's Hessian is its gradient's central difference, and the curvature bounds it") {
  // As the gradient's test, one derivative up: the analytic gradient differenced at h and 2h.
  const double h = 1e-6, eps = 2.2e-16;
  int tested = 0;
  for (const Case& c : cases()) {
    if (!smooth_around(c.p, c.a, h)) continue;
    ++tested;
    Vec3 g;
    double curvature;
    Eigen::Matrix3d H;
    optical_leg_gradient(c.p, c.a, kBed, g, curvature, &H);
    const auto grad = [&](const Vec3& q) { return gradient(q, c.a); };
    INFO("p " << c.p.transpose() << " a " << c.a.transpose() << " code " << chord_code(c.p, c.a, kBed));
    for (int i = 0; i < 3; ++i) {
      const Vec3 d1 = central(grad, c.p, h, i), d2 = central(grad, c.p, 2 * h, i);
      const double tol = 4 * (d2 - d1).norm() / 3 + 10 * eps * (1 + g.norm()) / h;
      CHECK((H.col(i) - d1).norm() <= tol);
    }
    // The convergence tests' bound on the Hessian's 2-norm (its largest eigenvalue's size).
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (H + H.transpose()));
    CHECK(eig.eigenvalues().cwiseAbs().maxCoeff() <= curvature * (1 + 1e-12));
    CHECK((H - H.transpose()).norm() <= 1e-9 * H.norm());  // a Hessian is symmetric
  }
  CHECK(tested > 3000);
}

TEST_CASE("Optics: without the bed, or where the leg misses it, the gradient is the geometric one") {
  const Vec3 a(1.4, 0.0, 0.9), above(0.0, 0.0, 0.2), inside(0.0, 0.0, -0.05);
  for (const Vec3& p : {above, inside}) {
    Vec3 g;
    double curvature;
    optical_leg_gradient(p, a, BedModel{}, g, curvature);
    CHECK((g - (p - a).normalized()).norm() < 1e-15);
    CHECK(curvature == Approx(1 / (a - p).norm()));
  }
  Vec3 g;
  double curvature;
  optical_leg_gradient(above, a, kBed, g, curvature);  // above the bed, the leg goes up: misses it
  CHECK((g - (above - a).normalized()).norm() < 1e-15);
  // Inside, the grazing leg's bed term is larger than its geometric one in z: the reason the
  // locate needs it (antenna 0.2 m high, 1.4 m away, the point 5 mm below the surface).
  const Vec3 low(1.4, 0.0, 0.2), shallow(0.0, 0.0, -0.005);
  optical_leg_gradient(shallow, low, kBed, g, curvature);
  const double geometric_z = (shallow - low).normalized().z();
  CHECK(std::abs(g.z() - geometric_z) > std::abs(geometric_z));
}
