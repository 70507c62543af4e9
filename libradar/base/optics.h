#pragma once
// Bistatic optical paths (DESIGN.md §3). A path is measured in "air metres": the phase is
// 2 pi d / lambda_air, so a leg crossing the bead bed for a length l adds
// (n_bed / n_air - 1) l. Refraction bends the ray by well under a milliradian at
// n_bed ~ 1.03 and is neglected. Templated so Ceres can differentiate it.
#include <cmath>

#include "libradar/base/scene.h"

namespace radar {

struct BedModel {
  double surface_z_m = 0.0;
  double radius_m = 0.15;
  double depth_m = 0.23;
  double excess_index = 0.0;  // n_bed / n_air - 1; 0 = bed not modelled
  static BedModel from_scene(const Scene& s) {
    return {s.bed_surface_z_m, s.bed_radius_m, s.bed_depth_m,
            s.bed_refractive_index / s.refractive_index - 1.0};
  }
};

namespace detail {
inline double to_double(double x) { return x; }
template <typename T>
double to_double(const T& jet) { return jet.a; }  // ceres::Jet
template <typename T>
T tmin(const T& a, const T& b) { return a < b ? a : b; }
template <typename T>
T tmax(const T& a, const T& b) { return a < b ? b : a; }
}  // namespace detail

// Length of the segment p -> a that lies inside the bed cylinder (axis x = y = 0).
template <typename T>
T length_in_bed(const T* p, const double* a, const BedModel& bed) {
  using std::sqrt;
  const T dx = T(a[0]) - p[0], dy = T(a[1]) - p[1], dz = T(a[2]) - p[2];
  const T len = sqrt(dx * dx + dy * dy + dz * dz);
  T s0(0.0), s1(1.0);
  // Height slab [surface - depth, surface].
  const double ztop = bed.surface_z_m, zbot = bed.surface_z_m - bed.depth_m;
  if (std::abs(detail::to_double(dz)) < 1e-15) {
    if (p[2] > T(ztop) || p[2] < T(zbot)) return T(0.0);
  } else {
    T sa = (T(ztop) - p[2]) / dz, sb = (T(zbot) - p[2]) / dz;
    if (sb < sa) std::swap(sa, sb);
    s0 = detail::tmax(s0, sa);
    s1 = detail::tmin(s1, sb);
  }
  // Radial: |p_xy + s d_xy|^2 <= R^2.
  const T qa = dx * dx + dy * dy;
  const T qb = T(2.0) * (p[0] * dx + p[1] * dy);
  const T qc = p[0] * p[0] + p[1] * p[1] - T(bed.radius_m * bed.radius_m);
  if (detail::to_double(qa) < 1e-30) {
    if (qc > T(0.0)) return T(0.0);
  } else {
    const T disc = qb * qb - T(4.0) * qa * qc;
    if (!(disc > T(0.0))) return T(0.0);
    const T r = sqrt(disc);
    s0 = detail::tmax(s0, (-qb - r) / (T(2.0) * qa));
    s1 = detail::tmin(s1, (-qb + r) / (T(2.0) * qa));
  }
  return s1 > s0 ? (s1 - s0) * len : T(0.0);
}

template <typename T>
T optical_leg(const T* p, const double* a, const BedModel& bed) {
  using std::sqrt;
  const T dx = T(a[0]) - p[0], dy = T(a[1]) - p[1], dz = T(a[2]) - p[2];
  T len = sqrt(dx * dx + dy * dy + dz * dz);
  if (bed.excess_index != 0.0) len += T(bed.excess_index) * length_in_bed(p, a, bed);
  return len;
}

template <typename T>
T bistatic_path(const T* p, const Vec3& tx, const Vec3& rx, const BedModel& bed) {
  return optical_leg(p, tx.data(), bed) + optical_leg(p, rx.data(), bed);
}

inline double bistatic_path(const Vec3& p, const Vec3& tx, const Vec3& rx, const BedModel& bed) {
  return bistatic_path<double>(p.data(), tx, rx, bed);
}

}  // namespace radar
