#pragma once
// Impact: first contact (centre at bed surface + projectile radius) and the speed there,
// from a least-squares fit of the free fall before it with g known:
//   z(t) = z0 + v0 tau - g tau^2 / 2,   linear in (z0, v0), solved by QR.
// var(v) follows from the fit's covariance; with g known it is 12 sigma^2 / (N T^2)
// (DESIGN.md §3), far below what a free-g parabola gives.
#include <cstddef>

#include "libradar/process_result.h"

namespace radar {

struct ImpactFitOptions {
  double guard_s = 2e-3;       // left out after the release and before contact, [0, 0.1] s
  double max_window_s = 0.0;   // fit at most this long before contact; 0 = the whole fall, [0, 100] s
  double min_window_s = 4e-3;  // shorter falls take the speed from the trajectory, [1e-4, 1] s
  void validate() const;
};

// t, position, velocity at full rate; motion_start_s from motion detection; `independent`
// samples apart the smoothed positions have independent noise (the smoothing window).
ImpactResult fit_impact(const Trajectory& traj, double motion_start_s, const Scene& scene,
                        std::size_t independent, const ImpactFitOptions& opt);

}  // namespace radar
