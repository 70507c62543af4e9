#include "libradar/dem/cg_kernel.h"

#include <cassert>
#include <cmath>

namespace radar {
namespace {

constexpr int kNodes = 8;

// Gauss-Legendre nodes and weights on [0, 1] (weights summing to one), by Newton's method on
// P_n from the usual cosine guesses: exact to rounding for n = 8.
struct GaussLegendre {
  std::array<double, kNodes> x{}, w{};
  GaussLegendre() {
    const int n = kNodes;
    for (int i = 0; i < n; ++i) {
      double t = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = t;
        for (int k = 2; k <= n; ++k) {
          const double p2 = ((2 * k - 1) * t * p1 - (k - 1) * p0) / k;
          p0 = p1, p1 = p2;
        }
        dp = n * (t * p1 - p0) / (t * t - 1);
        const double step = p1 / dp;
        t -= step;
        if (std::abs(step) < 1e-16) break;
      }
      x[i] = 0.5 * (1 - t), w[i] = 1 / ((1 - t * t) * dp * dp);
    }
  }
};

const GaussLegendre& gauss() {
  static const GaussLegendre g;
  return g;
}

// exp(-x) I_nu(x) ~ (2 pi x)^-1/2 sum_k (-1)^k prod_{j<=k} (4 nu^2 - (2j - 1)^2) / (k! (8x)^k).
double asymptotic_ie(int nu, double x) {
  const double mu = 4.0 * nu * nu;
  double term = 1, sum = 1;
  for (int k = 1; k <= 14; ++k) {
    term *= -(mu - (2.0 * k - 1) * (2.0 * k - 1)) / (8.0 * k * x);
    sum += term;
  }
  return sum / std::sqrt(2 * M_PI * x);
}

}  // namespace

double cg_kernel_norm(double w) {
  const double c = std::sqrt(M_PI) / 4 * std::erf(2.0) - std::exp(-4.0);
  return 1 / (32 * M_PI * w * w * w * c);
}

double bessel_i0e(double x) { return x <= 30 ? std::cyl_bessel_i(0.0, x) * std::exp(-x) : asymptotic_ie(0, x); }
double bessel_i1e(double x) { return x <= 30 ? std::cyl_bessel_i(1.0, x) * std::exp(-x) : asymptotic_ie(1, x); }

CgKernel::CgKernel(double width_m)
    : w_(width_m), norm_(cg_kernel_norm(width_m)), inv_4w2_(1 / (4 * width_m * width_m)),
      inv_2w2_(1 / (2 * width_m * width_m)) {
  assert(width_m > 0);
  gauss();  // the nodes made once, before any thread asks
}

// With q = d^2 / 4w^2 (d: the distance in the (rho, z) plane), the ring's points lie at
// |R|^2 / 4w^2 = q + a (1 - cos dtheta), a = rho rho_i / 2w^2, and inside the cutoff where
// a (1 - cos dtheta) < t = 4 - q. So the means are A exp(-q) (1/pi) int_0^theta0
// exp(-a (1 - cos)) {1, cos} dtheta, theta0 = pi when 2a <= t (the whole ring: i0e, i1e).
std::array<double, 2> CgKernel::ring_means(double rho, double rho_i, double dz) const {
  const double dr = rho - rho_i, q = (dr * dr + dz * dz) * inv_4w2_;
  if (q >= 4) return {0, 0};
  const double a = rho * rho_i * inv_2w2_, t = 4 - q, scale = norm_ * std::exp(-q);
  if (2 * a <= t) return {scale * bessel_i0e(a), scale * bessel_i1e(a)};
  const GaussLegendre& g = gauss();
  double m0 = 0, m1 = 0;
  const double s2 = t / (2 * a);  // sin^2(theta0 / 2) < 1
  if (s2 < 0.5) {
    // dtheta = 2 asin(s), s = s0 x: exp(-a (1 - cos)) = exp(-t x^2), dtheta = 2 s0 dx / sqrt(1 - s^2).
    for (int k = 0; k < kNodes; ++k) {
      const double x2 = g.x[k] * g.x[k], e = g.w[k] * std::exp(-t * x2) / std::sqrt(1 - s2 * x2);
      m0 += e, m1 += e * (1 - 2 * s2 * x2);
    }
    const double f = 2 * std::sqrt(s2) / M_PI * scale;
    return {f * m0, f * m1};
  }
  const double theta0 = std::acos(1 - t / a);  // beyond pi/2: sqrt(1 - s^2) would vanish at pi
  for (int k = 0; k < kNodes; ++k) {
    const double c = std::cos(theta0 * g.x[k]), e = g.w[k] * std::exp(-a * (1 - c));
    m0 += e, m1 += e * c;
  }
  const double f = theta0 / M_PI * scale;
  return {f * m0, f * m1};
}

}  // namespace radar
