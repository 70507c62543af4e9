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

// Which boundary sets an end of a leg's chord through the bed: the leg's own end (the point
// or the antenna), the slab's top or bottom plane, or the cylinder's wall.
enum class ChordEnd : unsigned char { Leg, Slab, Wall };

// The part s in [s0, s1] of the segment p + s (a - p), s in [0, 1], inside the bed cylinder
// (axis x = y = 0), and which boundary sets each end. Empty (s1 <= s0) when the leg misses.
template <typename T>
struct BedChord {
  T s0, s1;
  ChordEnd enter = ChordEnd::Leg, leave = ChordEnd::Leg;
  bool meets() const { return s1 > s0; }
};

template <typename T>
BedChord<T> bed_chord(const T* p, const double* a, const BedModel& bed) {
  using std::sqrt;
  BedChord<T> c{T(0.0), T(1.0)};
  const BedChord<T> miss{T(0.0), T(0.0)};
  const auto clip = [&c](const T& lo, const T& hi, ChordEnd by) {
    if (c.s0 < lo) c.s0 = lo, c.enter = by;
    if (!(c.s1 < hi)) c.s1 = hi, c.leave = by;
  };
  const T dx = T(a[0]) - p[0], dy = T(a[1]) - p[1], dz = T(a[2]) - p[2];
  // Height slab [surface - depth, surface].
  const double ztop = bed.surface_z_m, zbot = bed.surface_z_m - bed.depth_m;
  if (std::abs(detail::to_double(dz)) < 1e-15) {
    if (p[2] > T(ztop) || p[2] < T(zbot)) return miss;
  } else {
    T sa = (T(ztop) - p[2]) / dz, sb = (T(zbot) - p[2]) / dz;
    if (sb < sa) std::swap(sa, sb);
    clip(sa, sb, ChordEnd::Slab);
  }
  // Radial: |p_xy + s d_xy|^2 <= R^2.
  const T qa = dx * dx + dy * dy;
  const T qb = T(2.0) * (p[0] * dx + p[1] * dy);
  const T qc = p[0] * p[0] + p[1] * p[1] - T(bed.radius_m * bed.radius_m);
  if (detail::to_double(qa) < 1e-30) {
    if (qc > T(0.0)) return miss;
  } else {
    const T disc = qb * qb - T(4.0) * qa * qc;
    if (!(disc > T(0.0))) return miss;
    const T r = sqrt(disc);
    clip((-qb - r) / (T(2.0) * qa), (-qb + r) / (T(2.0) * qa), ChordEnd::Wall);
  }
  return c;
}

// Length of the segment p -> a that lies inside the bed cylinder.
template <typename T>
T length_in_bed(const T* p, const double* a, const BedModel& bed) {
  using std::sqrt;
  const T dx = T(a[0]) - p[0], dy = T(a[1]) - p[1], dz = T(a[2]) - p[2];
  const T len = sqrt(dx * dx + dy * dy + dz * dz);
  const BedChord<T> c = bed_chord(p, a, bed);
  return c.meets() ? (c.s1 - c.s0) * len : T(0.0);
}

template <typename T>
T optical_leg(const T* p, const double* a, const BedModel& bed) {
  using std::sqrt;
  const T dx = T(a[0]) - p[0], dy = T(a[1]) - p[1], dz = T(a[2]) - p[2];
  T len = sqrt(dx * dx + dy * dy + dz * dz);
  if (bed.excess_index != 0.0) len += T(bed.excess_index) * length_in_bed(p, a, bed);
  return len;
}

namespace detail {
// A chord end at s on boundary `by` (the point x = p + s d on it, d = a - p): the boundary's
// equation f(x) = 0 holds while p moves, x moving by (1 - s) dp at fixed s. With
// F(s, p) = f(x), implicit differentiation gives ds/dp = -F_p / F_s and
// d2s/dp2 = -(F_pp + F_ps s_p^T + s_p F_ps^T + F_ss s_p s_p^T) / F_s, where F_p = (1 - s) grad f,
// F_s = grad f . d, F_pp = (1 - s)^2 Hf, F_ps = -grad f + (1 - s) Hf d, F_ss = d^T Hf d: for the
// slab's planes f = z - z0 (Hf = 0), for the wall f = x^2 + y^2 - R^2 (Hf = 2 diag(1, 1, 0)).
inline void chord_end_derivatives(ChordEnd by, double s, const Vec3& p, const Vec3& d, Vec3& ds,
                                  Eigen::Matrix3d& dds) {
  ds.setZero(), dds.setZero();
  if (by == ChordEnd::Leg) return;  // s = 0 or 1 whatever p
  const bool wall = by == ChordEnd::Wall;
  const Vec3 x = p + s * d;
  const Vec3 gf = wall ? Vec3(2 * x.x(), 2 * x.y(), 0.0) : Vec3::UnitZ();
  const Vec3 hd = wall ? Vec3(2 * d.x(), 2 * d.y(), 0.0) : Vec3::Zero();  // Hf d
  const double w = 1.0 - s, fs = gf.dot(d);
  ds = -w / fs * gf;
  const Vec3 fps = w * hd - gf;
  dds = -(fps * ds.transpose() + ds * fps.transpose() + d.dot(hd) * ds * ds.transpose()) / fs;
  if (wall) dds.topLeftCorner<2, 2>() -= Eigen::Matrix2d::Identity() * (2 * w * w / fs);
}
}  // namespace detail

// The optical leg p -> a (optical_leg's value) and its derivatives with respect to p: the
// geometric part's gradient (p - a) / |p - a| and Hessian (I - u u^T) / |p - a| and, only when
// the bed is modelled and the leg meets it, the excess index times those of the chord length
// L = (s1 - s0) |a - p|, both of whose ends move with p (chord_end_derivatives).
// `curvature`: a bound on the Hessian's 2-norm, 1 / |a - p| plus the excess index times the
// chord's Frobenius norm; the locate's convergence test bounds the step it has not yet taken
// with it. `hessian` (when not null) receives the Hessian. Where an end switches boundary (the
// point crosses the bed's surface, a leg the rim) the leg has a kink and these are one side's.
inline double optical_leg_gradient(const Vec3& p, const Vec3& a, const BedModel& bed, Vec3& grad, double& curvature,
                                   Eigen::Matrix3d* hessian = nullptr) {
  const double dx = a[0] - p[0], dy = a[1] - p[1], dz = a[2] - p[2];
  const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
  grad = Vec3(-dx, -dy, -dz) / len;
  curvature = 1 / len;
  if (hessian) *hessian = (Eigen::Matrix3d::Identity() - grad * grad.transpose()) / len;
  if (bed.excess_index == 0.0) return len;
  const BedChord<double> c = bed_chord(p.data(), a.data(), bed);
  if (!c.meets()) return len;
  const Vec3 d(dx, dy, dz);
  Vec3 ds0, ds1;
  Eigen::Matrix3d dds0, dds1;
  detail::chord_end_derivatives(c.enter, c.s0, p, d, ds0, dds0);
  detail::chord_end_derivatives(c.leave, c.s1, p, d, ds1, dds1);
  const Vec3 ds = ds1 - ds0;
  const Eigen::Matrix3d hl = len * (dds1 - dds0) + ds * grad.transpose() + grad * ds.transpose() +
                             (c.s1 - c.s0) / len * (Eigen::Matrix3d::Identity() - grad * grad.transpose());
  grad += bed.excess_index * (ds * len + (c.s1 - c.s0) * grad);
  curvature += bed.excess_index * hl.norm();
  if (hessian) *hessian += bed.excess_index * hl;
  return len + bed.excess_index * ((c.s1 - c.s0) * len);
}

template <typename T>
T bistatic_path(const T* p, const Vec3& tx, const Vec3& rx, const BedModel& bed) {
  return optical_leg(p, tx.data(), bed) + optical_leg(p, rx.data(), bed);
}

inline double bistatic_path(const Vec3& p, const Vec3& tx, const Vec3& rx, const BedModel& bed) {
  return bistatic_path<double>(p.data(), tx, rx, bed);
}

// Which boundaries the leg's chord through the bed ends on, as a small code (0: the leg misses
// the bed). Where it differs between two points, the leg's optical length has a kink between
// them (its gradient jumps: the point crossed the bed's boundary, or the leg its rim).
inline unsigned chord_code(const Vec3& p, const Vec3& a, const BedModel& bed) {
  const BedChord<double> c = bed_chord(p.data(), a.data(), bed);
  return c.meets() ? 1 + 3 * unsigned(c.enter) + unsigned(c.leave) : 0;
}

// Every receiver's bistatic path at p with its gradient (row k of the locate's Jacobian) and
// the bound on its Hessian's norm (optical_leg_gradient), as visit(k, path, gradient,
// curvature); the transmit leg is computed once. The one place the Jacobian of the paths is
// written: the bed's term is in it wherever the bed is modelled.
template <class Visit>
void visit_paths(const Geometry& g, const BedModel& bed, const Vec3& p, Visit&& visit) {
  Vec3 gt, gr;
  double ct, cr;
  const double lt = optical_leg_gradient(p, g.tx, bed, gt, ct);
  for (std::size_t k = 0; k < g.rx.size(); ++k) {
    const double lr = optical_leg_gradient(p, g.rx[k], bed, gr, cr);
    visit(k, lt + lr, gt + gr, ct + cr);
  }
}

// As visit_paths, with each path's Hessian as well: visit(k, path, gradient, curvature, hessian).
template <class Visit>
void visit_paths_hessian(const Geometry& g, const BedModel& bed, const Vec3& p, Visit&& visit) {
  Vec3 gt, gr;
  double ct, cr;
  Eigen::Matrix3d ht, hr;
  const double lt = optical_leg_gradient(p, g.tx, bed, gt, ct, &ht);
  for (std::size_t k = 0; k < g.rx.size(); ++k) {
    const double lr = optical_leg_gradient(p, g.rx[k], bed, gr, cr, &hr);
    visit(k, lt + lr, gt + gr, ct + cr, ht + hr);
  }
}

}  // namespace radar
