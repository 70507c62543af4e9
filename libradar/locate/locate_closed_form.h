#pragma once
// Locate, closed form: the position of one sample from its R bistatic paths without
// iterating, for a start-free first estimate and for a rung cheaper than Gauss-Newton.
//
// With q = p - tx, s_k = rx_k - tx and r0 = |q|, squaring |q - s_k| = L_k - r0 and
// subtracting |q|^2 = r0^2 leaves equations linear in (q, r0):
//     -s_k . q + L_k r0 = (L_k^2 - |s_k|^2) / 2.
// For a given r0 the least-squares q is a line q = a + b r0 (the pseudo-inverse of S, the
// rows s_k, depends on the geometry alone, so it is factored once); r0 is where that line
// meets the cone |q| = r0, a quadratic. With R >= 4 the part of the equations outside the
// column space of S is a further, linear equation for r0, and one constrained step blends
// the two (locate_closed_form.cpp says why).
//
// Geometric paths only: the refractive bed is ignored, so a sample at depth h inside a bed
// of index n is placed with a bias of about (n - 1) h along each leg, i.e. ~2 cm too deep at
// n = 1.03, h = 10 cm (DESIGN.md §3). Locator (Gauss-Newton) models the bed: use this rung
// in air, or as its start.
#include <cstddef>

#include "libradar/base/scene.h"
#include "libradar/locate/locate.h"

namespace radar {

// Above this 2-norm condition number the linear system counts as rank deficient: the
// threshold gdop() applies to the Jacobian's singular values.
inline constexpr double kClosedFormMaxCondition = 1e12;

struct ClosedFormStatus {
  bool ok = false;                  // a real, consistent position was found
  bool rank_deficient = false;      // the linear system is singular (condition > kClosedFormMaxCondition)
  const char* message = "not run";  // static text, so a failure allocates nothing
  // Condition estimate of the sample, >= 1, +inf when singular: the 2-norm condition of the
  // linear system in the unknown coordinates times the relative condition of the chosen
  // root of the quadratic (large near a double root, where the target's two mirror
  // solutions merge and GN's Jacobian is singular too).
  double condition = 0.0;
};

class ClosedFormLocator {
 public:
  // Full: 3 to 16 receivers; vertical (x and y known, taken from the hint): 1 to 16.
  // Throws ConfigError otherwise. Coplanar or coincident antennas are not rejected here:
  // every sample then reports rank_deficient.
  ClosedFormLocator(const Geometry& g, bool vertical);

  // Solves one sample, paths [R]. The hint picks between the two mirror solutions (the
  // previous sample, or the release point) and, when vertical, gives x and y.
  // p = the solution, or the hint when !ok (never NaN). No allocation.
  ClosedFormStatus solve(const double* paths, const Vec3& hint, Vec3& p) const;

  // Every sample: paths [n * R], positions [n], each hinted by the previous solution, the
  // first by `start`. not_converged counts the samples without a solution (they keep the
  // previous position), rank_deficient those among them with a singular system; residuals
  // are of the geometric model (BedModel{}).
  LocateSummary locate_all(const double* paths, std::size_t n, const Vec3& start, Vec3* positions) const;

  // The geometry's part of the condition (the linear system's 2-norm condition).
  double geometry_condition() const { return cond_; }

 private:
  template <int M>
  ClosedFormStatus solve_impl(const double* paths, const Vec3& hint, Vec3& p) const;

  static constexpr int kMaxRx = 16;
  Geometry geom_;
  bool vertical_;
  int R_;
  double s_[kMaxRx][3];     // receivers relative to tx [m]
  double s2_[kMaxRx];       // |s_k|^2
  double pinv_[3][kMaxRx];  // pseudo-inverse of the rows s_k restricted to the unknowns (first M rows)
  double minv_[3][3];       // (G^T G)^-1 of the same restriction
  double cond_;             // 2-norm condition of that restriction
};

// One sample (factors the geometry on each call: use ClosedFormLocator for many samples).
ClosedFormStatus locate_closed_form(const Geometry& g, const double* paths, const Vec3& hint, bool vertical, Vec3& p);

// Every sample, as ClosedFormLocator::locate_all.
LocateSummary locate_all_closed_form(const Geometry& g, const double* paths, std::size_t n, const Vec3& start,
                                     bool vertical, Vec3* positions);

}  // namespace radar
