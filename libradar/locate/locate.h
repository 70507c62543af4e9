#pragma once
// Locate: the projectile position from the R bistatic optical paths of one sample.
//   fast:     Gauss-Newton (Eigen fixed-size, no allocation), warm-started from the previous
//             sample, with the exact Jacobian: the legs' geometric part and, where the bed is
//             modelled and a leg crosses it, its refraction term (optical_leg_gradient; near
//             the surface, for low antennas, the larger part). Across the bed's kinks (a leg's
//             chord changing boundary) see across_kink in locate.cpp;
//   accurate: the GN solution polished by Ceres with the exact, autodiff Jacobian;
//   closed:   the closed form alone (locate_closed_form.h): no iteration, geometric paths
//             (the bed ignored).
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"
#include "libradar/base/option_fields.h"

namespace radar {

struct LocateOptions {
  enum class Mode { Fast, Accurate, ClosedForm };
  Mode mode = Mode::Fast;
  bool vertical = false;         // solve z alone, x and y held at the start (a vertical fall)
  // Planar (when finite and not vertical): solve the offset along the horizontal axis at this
  // azimuth [rad, from +x towards +y] and z, in the vertical plane through the start.
  double plane_azimuth_rad = std::numeric_limits<double>::quiet_NaN();
  bool planar() const { return !vertical && std::isfinite(plane_azimuth_rad); }
  int max_iterations = 20;       // GN iterations per sample, [1, 200]
  double tolerance_m = 1e-10;    // stop when the step is below this, (0, 1e-3] m
  static const std::vector<Field<LocateOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;
};

template <>
struct EnumNames<LocateOptions::Mode> {
  static constexpr const char* names[] = {"gauss-newton", "ceres", "closed-form"};
};

struct LocateSummary {
  std::size_t samples = 0;
  std::size_t not_converged = 0;   // samples that hit max_iterations
  std::size_t rank_deficient = 0;  // samples whose Jacobian had rank < 3
  double residual_rms_m = 0.0;     // RMS path residual at the solutions
  double max_residual_m = 0.0;
};

class Locator {
 public:
  Locator(const Geometry& g, const BedModel& bed, const LocateOptions& opt);
  // Solves in place from the guess p; returns false if the Jacobian was rank deficient.
  // Vertical: x and y of p stay as given.
  // res2 receives the sum of squared path residuals (at the solution, to within the tolerance).
  bool solve(const double* paths, Vec3& p, double& res2, int& iterations) const;
  // Locates every sample: paths [n * R], positions [n], warm-starting from `start`.
  LocateSummary locate_all(const double* paths, std::size_t n, const Vec3& start, Vec3* positions) const;

 private:
  Geometry geom_;
  BedModel bed_;
  LocateOptions opt_;
  bool solve_vertical(const double* paths, Vec3& p, double& res2, int& iterations) const;
  bool solve_planar(const double* paths, Vec3& p, double& res2, int& iterations) const;
};

// Ceres polish of one solution with the exact Jacobian (locate_ceres.cpp); vertical: z only.
// True when it converged: a tolerance met, or the iteration limit reached with the cost
// unchanged beyond rounding (the start was the minimum); false at a failure or while the cost
// still falls.
bool refine_position_ceres(const Geometry& g, const BedModel& bed, const double* paths, Vec3& p, bool vertical);

// Geometric dilution of precision sqrt(trace((H^T H)^-1)) at p; infinite when singular.
double gdop(const Geometry& g, const Vec3& p, const BedModel& bed = BedModel{});

// Model paths at p: out[k] for each receiver.
void model_paths(const Geometry& g, const BedModel& bed, const Vec3& p, double* out);

}  // namespace radar
