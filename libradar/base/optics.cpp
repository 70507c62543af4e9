#include "libradar/base/optics.h"

namespace radar::detail {
namespace {
// A chord end at s on boundary `by` (the point x = p + s d on it, d = a - p): the boundary's
// equation f(x) = 0 holds while p moves, x moving by (1 - s) dp at fixed s. With
// F(s, p) = f(x), implicit differentiation gives ds/dp = -F_p / F_s and
// d2s/dp2 = -(F_pp + F_ps s_p^T + s_p F_ps^T + F_ss s_p s_p^T) / F_s, where F_p = (1 - s) grad f,
// F_s = grad f . d, F_pp = (1 - s)^2 Hf, F_ps = -grad f + (1 - s) Hf d, F_ss = d^T Hf d: for the
// slab's planes f = z - z0 (Hf = 0), for the wall f = x^2 + y^2 - R^2 (Hf = 2 diag(1, 1, 0)).
void chord_end_derivatives(ChordEnd by, double s, const Vec3& p, const Vec3& d, Vec3& ds, Eigen::Matrix3d& dds) {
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
}  // namespace

// L = (s1 - s0) len: its gradient (ds1 - ds0) len + (s1 - s0) grad len, and its Hessian
// len (dds1 - dds0) + ds grad_len^T + grad_len ds^T + (s1 - s0) (I - u u^T) / len.
double bed_term(const Vec3& p, const Vec3& a, const BedModel& bed, double len, Vec3& grad, double& curvature,
                Eigen::Matrix3d* hessian) {
  const BedChord<double> c = bed_chord(p.data(), a.data(), bed);
  if (!c.meets()) return 0.0;
  const Vec3 d = a - p;
  Vec3 ds0, ds1;
  Eigen::Matrix3d dds0, dds1;
  chord_end_derivatives(c.enter, c.s0, p, d, ds0, dds0);
  chord_end_derivatives(c.leave, c.s1, p, d, ds1, dds1);
  const Vec3 ds = ds1 - ds0;
  const Eigen::Matrix3d hl = len * (dds1 - dds0) + ds * grad.transpose() + grad * ds.transpose() +
                             (c.s1 - c.s0) / len * (Eigen::Matrix3d::Identity() - grad * grad.transpose());
  grad += bed.excess_index * (ds * len + (c.s1 - c.s0) * grad);
  curvature += bed.excess_index * hl.norm();
  if (hessian) *hessian += bed.excess_index * hl;
  return bed.excess_index * ((c.s1 - c.s0) * len);
}

}  // namespace radar::detail
