#pragma once
// Lateral drift of a vertical drop: a sphere that drifts sideways at a constant velocity while
// it moves (the scene's `lateral_drift`), x(t) = x0 + vx (clamp(t, start, stop) - start), y
// likewise, with (x0, y0) the release point. Two unknowns instead of two per sample: the drift
// line is fitted to the x, y of a free 3-D solve, and z is then solved alone with x, y taken from
// the line, so z escapes the one-sided geometry's lateral GDOP.
#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <string>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"
#include "libradar/base/option_fields.h"

namespace radar {

struct LateralDriftOptions {
  double min_motion_s = 0.005;  // a shorter motion does not determine a velocity, [1e-4, 10] s
  std::size_t min_samples = 5;  // independent samples from the start on, [3, 10^6]
  static const std::vector<Field<LateralDriftOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;        // ConfigError naming "lateral_drift.<field>"
};

struct LateralDrift {
  bool ok = false;
  std::string message = "lateral drift fit never ran";
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();  // x, y at rest before the start [m]
  double start_s = 0.0, stop_s = 0.0;                   // the drift runs between these [s]
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  Eigen::Vector2d sigma_mps = Eigen::Vector2d::Zero();  // 1-sigma, inflated for correlated residuals
  // x, y at rest after the stop, fitted on their own: a stop time detected a millisecond early
  // would otherwise bend the velocity to meet the line's end.
  Eigen::Vector2d rest_m = Eigen::Vector2d::Zero();
  bool rest_fitted = false;                             // false: still moving at the end
  std::size_t samples = 0;                              // independent samples fitted
  Eigen::Vector2d at(double t) const {                  // x, y of the model at time t
    if (rest_fitted && t > stop_s) return rest_m;
    return origin_m + velocity_mps * (std::min(std::max(t, start_s), stop_s) - start_s);
  }
};

// Fits the drift to positions [n] (a free 3-D solve, smoothed) at times [n], from start_s on,
// every `independent`-th sample (the smoothing's noise is independent that far apart): per axis
// the velocity through the release point from start_s to stop_s and the rest after stop_s,
// by weighted least squares (QR, time scaled to [0, 1]), each sample weighted by its lateral
// Cramer-Rao variance (path_sigma_m [R]: each receiver's path sigma); the sigma from the
// residual scatter, inflated by the residuals' autocorrelation as the impact fit's. bed: the
// refractive bed of the scene, in the Cramer-Rao variances of the samples in it.
LateralDrift fit_lateral_drift(const Geometry& g, const double* time_s, const Vec3* positions, std::size_t n,
                               const Vec3& release_m, double start_s, double stop_s, const double* path_sigma_m,
                               std::size_t independent, const LateralDriftOptions& opt, const BedModel& bed);

}  // namespace radar
