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
#include <string>
#include <utility>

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
// A fall too short to fit (speed_source "declared_height") takes sqrt(2 g h) of the declared
// height and declared_speed_sigma's sigma. A fit's sigma is the residuals', never below the
// rest's smoothed-height scatter (a short fall's few points can make the residuals' tiny).
ImpactResult fit_impact(const Trajectory& traj, double motion_start_s, const Scene& scene,
                        std::size_t independent, const ImpactFitOptions& opt);

// The change of a fitted impact speed r (speed_source "fit", from fit_impact with the same
// independent and opt) when the heights of tr's samples first, first + 1, ... move by dz[0],
// dz[1], ... (dz must cover the fit's window, fit_window() below), to first order:
// the fit is linear in the heights, so this is its exact response to an error that is the
// same in every run's trajectory shape (a systematic), e.g. a shifted rest phase. 0 otherwise.
double impact_speed_response(const Trajectory& tr, const ImpactResult& r, const Scene& scene, std::size_t independent,
                             const ImpactFitOptions& opt, const std::vector<double>& dz, std::size_t first);
// The output samples [first, last) of r's fit window in tr.
std::pair<std::size_t, std::size_t> fit_window(const Trajectory& tr, const ImpactResult& r);

// The declared fall h from the release point to contact [m], >= 0.
double declared_fall_m(const Scene& scene);
// The 1-sigma of sqrt(2 g h) that the declared height's sigma (scene.initial_position_sigma_m)
// carries: half the width of its interval over h -+ sigma_h, h >= 0 (g sigma_h / v where
// sigma_h << h; sqrt(2 g sigma_h) for a release at the surface).
double declared_speed_sigma(const Scene& scene);
// The run's warning for an impact speed that was not measured (speed_source "declared_height"),
// naming the height, its sigma and why; "" otherwise.
std::string declared_speed_warning(const ImpactResult& r, const Scene& scene);

}  // namespace radar
