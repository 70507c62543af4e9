#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/dem/cg_kernel.h"

using namespace radar;

namespace {

// Composite Simpson on [a, b] with n (even) intervals.
template <class F>
double simpson(F f, double a, double b, int n) {
  const double h = (b - a) / n;
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4 : 2);
  return s * h / 3;
}

}  // namespace

TEST_CASE("DEM kernel: the truncated Gaussian integrates to one") {
  for (double w : {1e-4, 1.5e-3, 0.2}) {
    const double a = cg_kernel_norm(w);
    // 4 pi int_0^4w R^2 A exp(-(R/2w)^2) dR; Simpson's error with 2000 intervals of a smooth
    // integrand: h^4 f''''/180 ~ (2e-3)^4 ~ 1e-11 relative.
    const double total = simpson([&](double r) { return 4 * M_PI * r * r * a * std::exp(-r * r / (4 * w * w)); }, 0,
                                 4 * w, 2000);
    CHECK(total == Approx(1).epsilon(1e-9));
  }
  // Not the untruncated Gaussian's: the cut at 4w (2.83 standard deviations) drops 4.6 % of it.
  CHECK(cg_kernel_norm(1) * std::pow(4 * M_PI, 1.5) == Approx(1 / 0.9540).epsilon(1e-3));
}

TEST_CASE("DEM kernel: i0e and i1e against std::cyl_bessel_i where it does not overflow") {
  // Below 30 they are std::cyl_bessel_i scaled; above, the 14-term asymptotic series, whose
  // first omitted term is below 3e-16 at x = 30 and falls beyond. The reference itself
  // carries the rounding of exp(-x) times a large I(x) and libstdc++'s own few ulps (2.4e-15
  // at most measured here): 1e-14 relative.
  for (double x = 0; x <= 700; x += x < 40 ? 0.37 : 7.3) {
    const double r0 = std::cyl_bessel_i(0.0, x) * std::exp(-x), r1 = std::cyl_bessel_i(1.0, x) * std::exp(-x);
    CHECK(bessel_i0e(x) == Approx(r0).epsilon(1e-14));
    CHECK(bessel_i1e(x) == Approx(r1).epsilon(1e-14).margin(1e-300));
  }
  CHECK(std::isinf(std::cyl_bessel_i(0.0, 720.0)));  // why the scaled form
  CHECK(bessel_i0e(1e6) == Approx(1 / std::sqrt(2 * M_PI * 1e6)).epsilon(1e-6));
}

TEST_CASE("DEM kernel: the ring means equal the arc's integral inside the 3-D cutoff") {
  const double w = 1.0;
  const CgKernel k(w);
  const double a = k.norm();
  // Reference, independent of the kernel's substitutions: the 3-D distance at each azimuth,
  // the arc's end by bisection on |R| = 4w, then Simpson with 20000 intervals over the arc
  // (a smooth integrand there: error far below 1e-9 of the ring's value).
  const auto reference = [&](double rho, double rho_i, double dz, int moment) {
    const auto r2 = [&](double th) { return rho * rho + rho_i * rho_i - 2 * rho * rho_i * std::cos(th) + dz * dz; };
    const auto f = [&](double th) { return a * std::exp(-r2(th) / (4 * w * w)) * (moment ? std::cos(th) : 1.0); };
    if (r2(0) >= 16 * w * w) return 0.0;
    double lo = 0, hi = M_PI;
    if (r2(M_PI) >= 16 * w * w) {
      for (int i = 0; i < 200; ++i) (r2(0.5 * (lo + hi)) < 16 * w * w ? lo : hi) = 0.5 * (lo + hi);
    } else {
      lo = M_PI;
    }
    return simpson(f, 0, lo, 20000) / M_PI;
  };
  double worst = 0;
  for (double rho_i : {0.0, 0.01, 0.3, 1.0, 1.7, 2.5, 4.0, 9.0, 30.0, 150.0})
    for (double dr : {-3.9, -2.5, -1.0, -0.3, 0.0, 0.4, 1.3, 2.9, 3.99})
      for (double dz : {0.0, 0.7, 2.0, 3.5}) {
        const double rho = rho_i + dr;
        if (rho < 0) continue;
        const auto m = k.ring_means(rho, rho_i, dz);
        // Relative to the whole (untruncated) ring's mean of phi, the field's scale there.
        const double scale = a * std::exp(-(dr * dr + dz * dz) / 4) * bessel_i0e(rho * rho_i / 2);
        worst = std::max({worst, std::abs(m[0] - reference(rho, rho_i, dz, 0)) / scale,
                          std::abs(m[1] - reference(rho, rho_i, dz, 1)) / scale});
      }
  // 8-point Gauss-Legendre: worst 6.2e-7 over a = rho rho_i / 2w^2 in [1e-3, 1e4] and the
  // whole cut range (a scan in scipy, at long arcs near the half-ring switch).
  CHECK(worst < 1e-6);
  CHECK(k.ring_means(5, 5, 4.0)[0] == 0);  // at the cutoff
  CHECK(k.ring_means(0, 3, 0)[1] == 0);    // on the axis: no radial direction
}
