#pragma once
// Impact: first contact (centre at bed surface + projectile radius) and the speed there,
// from a least-squares fit of the free fall before it:
//   z(t) = z0 + v0 tau - g tau^2 / 2,   linear in (z0, v0) with g known, in (z0, v0, g) with
//   g free; solved by QR.
// var(v) follows from the fit's covariance; at the window's end it is 12 sigma^2 / (N T^2)
// with g known and 192 sigma^2 / (N T^2) with g free (DESIGN.md §3): g free costs a factor
// 4 in sigma, but does not trust the scene's g (a drag in the air, a tilted frame, a wrong
// depth scale all show as an apparent g; the fitted g and its sigma are reported).
#include <Eigen/Core>
#include <cstddef>

#include "libradar/base/process_result.h"
#include "libradar/base/option_fields.h"

namespace radar {

struct ImpactFitOptions {
  enum class Gravity { Known, Free };
  Gravity gravity = Gravity::Known;  // Known: the scene's g; Free: g fitted with z0, v0
  double guard_s = 2e-3;       // left out after the release and before contact, [0, 0.1] s
  double max_window_s = 0.0;   // fit at most this long before contact; 0 = the whole fall, [0, 100] s
  double min_window_s = 4e-3;  // shorter falls take the speed from the trajectory, [1e-4, 1] s
  static const std::vector<Field<ImpactFitOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;
};

template <>
struct EnumNames<ImpactFitOptions::Gravity> {
  static constexpr const char* names[] = {"known", "free"};
};

// t, position, velocity at full rate; motion_start_s from motion detection; `independent`
// samples apart the smoothed positions have independent noise (the smoothing window).
ImpactResult fit_impact(const Trajectory& traj, double motion_start_s, const Scene& scene,
                        std::size_t independent, const ImpactFitOptions& opt);

}  // namespace radar
