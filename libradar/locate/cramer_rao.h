#pragma once
// Cramer-Rao bounds (DESIGN.md §3), to report how close the estimates come to what the
// data allow: phase of a tone var >= 1 / (2 SNR) per sample; path sigma_d = lambda/(2 pi)
// sigma_phi; position Cov >= (H^T W H)^-1 with W = diag(1/sigma_d^2); impact speed from a
// free fall with g known var >= 12 sigma_z^2 / (N T^2).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"

namespace radar {

struct CramerRaoBound {
  std::vector<double> path_sigma_m;    // per receiver, per sample
  Eigen::Matrix3d position_cov = Eigen::Matrix3d::Constant(NAN);  // per sample, x y z free
  double z_sigma_free_m = NAN;         // sqrt of position_cov(2, 2)
  double z_sigma_vertical_m = NAN;     // z alone (x, y known)
  double z_sigma_planar_m = NAN;       // z with the offset along a vertical plane (when one is given)
};

// snr[k] = A_k^2 / (2 sigma_k^2) per sample; plane_azimuth_rad: the planar model's plane; bed:
// the refractive bed, whose term is in the Jacobian where a leg crosses it (visit_paths).
CramerRaoBound cramer_rao(const Geometry& g, const Vec3& p, const std::vector<double>& snr, double wavelength_m,
                          double plane_azimuth_rad = NAN, const BedModel& bed = BedModel{});

// Bound on the speed at a known contact height, sqrt(v^2 + 2 g (z - z_c)) at the end of a
// free-fall window [t_end - window_s, t_end] sampled at fs with independent height noise
// sigma_z, g known: J I^-1 J^T with I the Fisher information of (z, v) at t_end. It uses
// the contact height, so it is below DESIGN.md's 12 sigma^2 / (N T^2) for the slope alone.
double impact_speed_bound(double sigma_z_m, double fs, double window_s, double v_end_mps, double speed_mps,
                          double g_mps2);

// How well a position covariance determines each axis, in words, when it is ill-conditioned
// (the worst direction's sigma more than `max_ratio` times the best's) or singular: e.g.
// "x is determined to 0.4 mm, y to 3.1 mm, z to 0.4 mm; worst along (0.05, 1.00,
// 0.02): 3.1 mm". Empty when the covariance is well conditioned. `scale` multiplies the sigmas
// (the smoothing's noise gain).
std::string poorly_determined(const Eigen::Matrix3d& cov, double scale, double max_ratio = 5.0);

}  // namespace radar
