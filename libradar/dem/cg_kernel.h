#pragma once
// The study's coarse-graining kernel (DESIGN.md §6; docs/dem.md, "Coarse-grained fields"):
// phi(R) = A_w exp(-(|R| / 2w)^2) for |R| < 4w, 0 beyond, A_w normalising it to one in 3-D,
// and its means over the azimuth about the container's axis, which turn a particle at
// (rho_i, z_i) into a field on the (rho, z) plane.
#include <array>

namespace radar {

// A_w = 1 / (32 pi w^3 C), C = (sqrt(pi) / 4) erf(2) - exp(-4): the integral of
// u^2 exp(-u^2) over u = |R| / 2w in [0, 2] (the cut at 4w), so that the truncated kernel's
// integral over space is exactly one.
double cg_kernel_norm(double w);

// exp(-x) I_nu(x), nu = 0, 1, for x >= 0: std::cyl_bessel_i scaled up to x = 30, the
// asymptotic series beyond (14 terms: relative error below 1e-15 there; the unscaled
// I_nu(x) overflows a double from x of about 713).
double bessel_i0e(double x);
double bessel_i1e(double x);

class CgKernel {
 public:
  explicit CgKernel(double width_m);  // w > 0 (asserted; the caller's options validate it)

  // The means over the ring of radius `rho` at height z_i + dz, about the axis, of phi and of
  // phi cos(dtheta), for a particle at radius rho_i (dtheta: the azimuth from the particle):
  // {w0, w1}. w0 weighs scalars (mass, z-momentum, |v|^2), w1 the radial and azimuthal
  // components (a particle's radial velocity is radial at the field point only at dtheta = 0).
  // Exact for the truncation in 3-D: only the arc inside |R| < 4w is integrated. The whole
  // ring inside: the closed form with i0e, i1e; an arc: 8-point Gauss-Legendre in
  // s = sin(dtheta / 2) (short arcs) or dtheta (long ones), relative error below 1e-6 of the
  // whole ring's value (tests/libradar/dem/test_cg_kernel.cpp). {0, 0} beyond the cutoff.
  std::array<double, 2> ring_means(double rho, double rho_i, double dz) const;

  double width() const { return w_; }
  double cutoff() const { return 4 * w_; }
  double norm() const { return norm_; }

 private:
  double w_, norm_, inv_4w2_, inv_2w2_;
};

}  // namespace radar
