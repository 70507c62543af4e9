#pragma once
// RTS smoother: the middle rung between the per-sample locate and the batch track. A Kalman
// filter with a white-jerk motion model (position, velocity, acceleration per axis) over the
// per-sample positions and their measurement covariance (sigma_d^2 (H^T H)^-1, cramer_rao.h),
// run forward block by block, then the Rauch-Tung-Striebel backward pass: O(N), Eigen
// fixed-size, no allocation per sample (the caller sizes RtsStorage once).
// Internally time is measured in units of the filter's smoothing time (r / q)^(1/6), so that
// position, velocity and acceleration variances are of one order (scaled before filtering).
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"

namespace radar {

struct RtsOptions {
  bool vertical = false;                    // z alone (3 states); else x y z (9 states, coupled
                                            // through the full measurement covariance)
  double jerk_psd = 1e6;                    // q: spectral density of the white jerk [m^2/s^5],
                                            // (0, 1e20]; sqrt(q) = 1000 m/s^2.5 follows a
                                            // penetration whose acceleration changes by ~30 m/s^2 in ~30 ms
  double initial_velocity_sigma_mps = 10.0; // prior sigma of the velocity at the first sample, (0, 1e6]
  double initial_accel_sigma_mps2 = 100.0;  // prior sigma of the acceleration there, (0, 1e9]
  void validate() const;                    // ConfigError naming "rts.<field>"
};

// The filtered states the backward pass needs, one per sample: (3 + 6) doubles per sample in
// vertical mode, (9 + 45) in free mode (72 or 432 bytes; 500k samples: 36 or 216 MB).
class RtsStorage {
 public:
  RtsStorage(std::size_t capacity, bool vertical);
  std::size_t capacity() const { return capacity_; }
  std::size_t size() const { return size_; }
  bool vertical() const { return vertical_; }

 private:
  friend class RtsSmoother;
  std::vector<double> data_;
  std::size_t capacity_ = 0, size_ = 0, stride_ = 0;
  bool vertical_ = false;
};

struct RtsSummary {
  std::size_t samples = 0;
  std::size_t skipped = 0;        // measurements whose innovation covariance was not positive definite
  double mean_nis = 0.0;          // mean normalised innovation squared per coordinate: ~1 when
                                  // the covariances and the motion model are consistent
};

class RtsSmoother {
 public:
  RtsSmoother(const RtsOptions& opt, double sample_rate_hz);
  // Starts a track at sample 0 at `position` (velocity and acceleration zero with the option
  // sigmas), known to position_cov (typically the first measurement's). Empties the storage.
  void reset(const Vec3& position, const Eigen::Matrix3d& position_cov, RtsStorage& storage);
  // Filters the next n samples: positions[n], covariances covs[i * cov_stride] (cov_stride 0:
  // one covariance for all). Vertical: z and the (2, 2) variance only. Blocks may have any
  // length: consecutive calls equal one call over their concatenation.
  void filter(const Vec3* positions, const Eigen::Matrix3d* covs, std::size_t cov_stride, std::size_t n,
              RtsStorage& storage);
  // The backward pass over everything stored: smoothed position and velocity and their 1-sigma
  // per axis at each stored sample (any pointer may be null; vertical: x and y as at reset,
  // zero velocity and sigma).
  RtsSummary smooth(const RtsStorage& storage, Vec3* position, Vec3* velocity, Vec3* position_sigma,
                    Vec3* velocity_sigma) const;
  RtsSummary summary() const { return summary_; }  // of the forward pass so far
  double time_scale_s() const { return T_; }

 private:
  template <int A>
  void filter_impl(const Vec3* positions, const Eigen::Matrix3d* covs, std::size_t cov_stride, std::size_t n,
                   RtsStorage& storage);
  template <int A>
  void smooth_impl(const RtsStorage& storage, Vec3* position, Vec3* velocity, Vec3* position_sigma,
                   Vec3* velocity_sigma) const;

  RtsOptions opt_;
  double dt_ = 0.0;      // sample period [s]
  double T_ = 1.0;       // time unit of the internal state [s]
  Vec3 origin_ = Vec3::Zero();
  Eigen::Matrix<double, 9, 1> x_ = Eigen::Matrix<double, 9, 1>::Zero();  // current state (scaled)
  Eigen::Matrix<double, 9, 9> P_ = Eigen::Matrix<double, 9, 9>::Zero();
  bool first_ = true;
  RtsSummary summary_;
  double nis_sum_ = 0.0;
};

// Measurement covariance of a position located from paths of per-sample sigma path_sigma_m[k]
// (sigma_d^2 (H^T H)^-1 with the rows weighted, by SVD); vertical: the z variance alone, in
// (2, 2). Infinite variances where the geometry is singular. No allocation. bed: its term is in
// H where a leg crosses it (visit_paths).
Eigen::Matrix3d locate_covariance(const Geometry& g, const Vec3& p, const double* path_sigma_m, bool vertical,
                                  const BedModel& bed = BedModel{});

}  // namespace radar
