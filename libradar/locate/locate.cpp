#include "libradar/locate/locate.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <limits>

#include "libradar/base/errors.h"
#include "libradar/locate/locate_closed_form.h"

namespace radar {
namespace {
constexpr int kMaxRx = 16;
using Jac = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxRx, 3>;
using Res = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRx, 1>;

// One Gauss-Newton step by Householder QR, fixed-size for the usual 3 and 4 receivers (the
// dynamic-size factorisation costs several times more on so small a matrix); false when R is
// near singular (its diagonal's ratio below 1e-12). pinv_norm: ||R^-1||_F, a bound on
// ||H^+||_2, the most a path change can move the solution.
template <int Rows>
bool householder_step(const Jac& H, const Res& r, Vec3& step, double& pinv_norm, Eigen::Matrix3d* R_out = nullptr) {
  using M = Eigen::Matrix<double, Rows, 3, 0, Rows == Eigen::Dynamic ? kMaxRx : Rows, 3>;
  using V = Eigen::Matrix<double, Rows, 1, 0, Rows == Eigen::Dynamic ? kMaxRx : Rows, 1>;
  const Eigen::HouseholderQR<M> qr{M(H)};
  const Vec3 d = qr.matrixQR().diagonal().cwiseAbs();
  if (!(d.minCoeff() > 1e-12 * d.maxCoeff())) return false;
  step = qr.solve(V(r));
  const auto& U = qr.matrixQR();  // R's inverse, written out (a triangular solve costs ten times more)
  if (R_out) *R_out = U.template topRows<3>().template triangularView<Eigen::Upper>();
  const double a = U(0, 0), b = U(0, 1), c = U(0, 2), e = U(1, 1), f = U(1, 2), g = U(2, 2);
  pinv_norm = std::sqrt(1 / (a * a) + 1 / (e * e) + 1 / (g * g) + std::pow(b / (a * e), 2) + std::pow(f / (e * g), 2) +
                        std::pow((b * f - c * e) / (a * e * g), 2));
  return true;
}

// The residuals paths - model at p and the model's Jacobian H, the bed's term in it when the
// bed is modelled; returns the sum over receivers of the squared bounds on the paths' Hessians'
// norms (optical_leg_gradient), what the convergence tests bound the remaining step with.
double linearise(const Geometry& g, const BedModel& bed, const Vec3& p, const double* paths, Res& r, Jac& H) {
  double curvature2 = 0;
  visit_paths(g, bed, p, [&](std::size_t k, double path, const Vec3& grad, double curvature) {
    r[Eigen::Index(k)] = paths[k] - path;
    H.row(Eigen::Index(k)) = grad.transpose();
    curvature2 += curvature * curvature;
  });
  return curvature2;
}

// As linearise, and each path's Hessian.
using Hessians = std::array<Eigen::Matrix3d, kMaxRx>;
double linearise(const Geometry& g, const BedModel& bed, const Vec3& p, const double* paths, Res& r, Jac& H,
                 Hessians& hess) {
  double curvature2 = 0;
  visit_paths_hessian(g, bed, p, [&](std::size_t k, double path, const Vec3& grad, double curvature,
                                     const Eigen::Matrix3d& hessian) {
    r[Eigen::Index(k)] = paths[k] - path;
    H.row(Eigen::Index(k)) = grad.transpose();
    hess[k] = hessian;
    curvature2 += curvature * curvature;
  });
  return curvature2;
}

// The Gauss-Newton step gn corrected by the residuals' second-order term into Newton's,
// (J^T J - C) step = J^T r = R^T R gn, with J = H S the Jacobian in the unknowns' directions
// (the columns of S: x y z, or the plane's two) and C = S^T (sum_k e_k Hess_k) S. Without it
// Gauss-Newton converges at the rate ||(J^T J)^-1 C|| only, which nears one where the legs
// graze the bed's surface (their chords curve strongly with the point), the geometry is poor
// and the residual at the solution is not zero (noise, more paths than unknowns). e = r - J gn,
// the residual the step leaves (the solution's to first order): the residual r itself, far
// from the solution mostly the distance to it, would spoil the first steps. By the QR's R
// (J P = Q R, P its column permutation) rather than the normal equations:
// (I - R^-T P^T C P R^-1) y = R P^T gn, step = P R^-1 y; gn is kept when that matrix is not
// positive definite.
template <int M>
Eigen::Matrix<double, M, 1> newton_step(const Res& e, const Hessians& hess, const Eigen::Matrix<double, 3, M>& S,
                                        const Eigen::Matrix<double, M, M>& R, const Eigen::Matrix<double, M, M>& P,
                                        const Eigen::Matrix<double, M, 1>& gn) {
  using Mat = Eigen::Matrix<double, M, M>;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (Eigen::Index k = 0; k < e.size(); ++k) C += e[k] * hess[std::size_t(k)];
  const Mat Rinv = R.template triangularView<Eigen::Upper>().solve(Mat::Identity());
  const Eigen::LLT<Mat> llt(Mat::Identity() - Rinv.transpose() * P.transpose() * S.transpose() * C * S * P * Rinv);
  if (llt.info() != Eigen::Success) return gn;
  return P * Rinv * llt.solve(R * P.transpose() * gn);
}

// Which boundaries every leg's chord through the bed ends on (chord_code), transmit leg first.
using Signature = std::array<unsigned char, kMaxRx + 1>;
Signature signature(const Geometry& g, const BedModel& bed, const Vec3& p) {
  Signature s{};
  s[0] = static_cast<unsigned char>(chord_code(p, g.tx, bed));
  for (std::size_t k = 0; k < g.rx.size(); ++k) s[k + 1] = static_cast<unsigned char>(chord_code(p, g.rx[k], bed));
  return s;
}

// The step p -> q crossed a kink of the bed's term (the legs' chords end on other boundaries
// at q than at p, whose signature is sig_p): the paths are continuous there but their gradient
// jumps, and Gauss-Newton, linearised on one side, steps past a least-squares point that lies
// on the kink itself and oscillates about it for ever. Finds the crossing by bisection on the
// signature (to a thousandth of the tolerance), linearises on both sides of it, a and b (the
// jump H_b - H_a is normal to the kink, the paths being continuous across it), and of the
// model, piecewise linear there, takes the best of the three candidate minima: a's step if it
// stays on a's side, b's if on b's, or the step along the kink. Steps are confined to the
// unknowns' directions by the projector S (identity, e_z e_z^T, or the plane's). Returns the
// new point; q itself where the gradient does not jump.
Vec3 across_kink(const Geometry& g, const BedModel& bed, const double* paths, const Vec3& p, const Signature& sig_p,
                 const Vec3& q, const Eigen::Matrix3d& S, double tolerance_m) {
  const Vec3 d = q - p;
  double lo = 0, hi = 1;
  for (int i = 0; i < 64 && (hi - lo) * d.norm() > 1e-3 * tolerance_m; ++i) {
    const double mid = 0.5 * (lo + hi);
    (signature(g, bed, p + mid * d) == sig_p ? lo : hi) = mid;
  }
  const Eigen::Index R = Eigen::Index(g.rx.size());
  const Vec3 a = p + lo * d;
  Jac Ha(R, 3), Hb(R, 3);
  Res ra(R), rb(R);
  linearise(g, bed, a, paths, ra, Ha);
  linearise(g, bed, p + hi * d, paths, rb, Hb);
  Eigen::Index row;
  const double jump = (Hb - Ha).rowwise().norm().maxCoeff(&row);
  Vec3 n = S * (Hb - Ha).row(row).transpose();
  if (!(jump > 1e-8) || !(n.norm() > 1e-12 * jump)) return q;
  n *= (n.dot(d) < 0 ? -1.0 : 1.0) / n.norm();  // b's side is n . delta > 0
  // The least-squares step within the projector P: P x, x solving H P x = r.
  const auto step = [&](const Jac& H, const Eigen::Matrix3d& P) -> Vec3 {
    return P * Eigen::ColPivHouseholderQR<Jac>(H * P).solve(ra);
  };
  const auto cost = [&](const Jac& H, const Vec3& x) { return (ra - H * x).squaredNorm(); };
  const Eigen::Matrix3d along = S - n * n.transpose();  // zero when z alone is solved: the kink is the point
  Vec3 best = along.norm() > 1e-6 ? step(Ha, along) : Vec3::Zero();
  double best_cost = cost(Ha, best);
  const Vec3 xa = step(Ha, S), xb = step(Hb, S);
  if (n.dot(xa) <= 0 && cost(Ha, xa) < best_cost) best = xa, best_cost = cost(Ha, xa);
  if (n.dot(xb) >= 0 && cost(Hb, xb) < best_cost) best = xb;
  return a + best;
}

// With the bed modelled: when the step p -> q changed the legs' signature (sig: p's), it crossed
// a kink, and q becomes across_kink's point. sig follows to q. True when the step crossed one.
bool across_kink_if(const Geometry& g, const BedModel& bed, double tolerance_m, const double* paths, const Vec3& p,
                    Vec3& q, Signature& sig, const Eigen::Matrix3d& S) {
  if (bed.excess_index == 0.0) return false;
  const Signature at_q = signature(g, bed, q);
  if (at_q == sig) return false;
  q = across_kink(g, bed, paths, p, sig, q, S, tolerance_m);
  sig = signature(g, bed, q);
  return true;
}

}  // namespace

const std::vector<Field<LocateOptions>>& LocateOptions::fields() {
  using O = LocateOptions;
  static const std::vector<Field<O>> f = {
      choice("mode", &O::mode,
             "per-sample locate: gauss-newton (fast), ceres (accurate), closed-form (no iteration; ignores the bed)"),
      flag("vertical", &O::vertical, "solve z alone, x and y held at the start"),
      number("plane_azimuth_rad", &O::plane_azimuth_rad, -M_PI - 1e-12, M_PI + 1e-12, "rad",
             "planar: the plane's horizontal axis from +x towards +y (NaN: not planar)", Bounds::Closed, true),
      number("max_iterations", &O::max_iterations, 1, 200, "", "Gauss-Newton iterations per sample"),
      number("tolerance_m", &O::tolerance_m, 0, 1e-3, "m", "stop when the step is below this", Bounds::OpenLow)};
  return f;
}

void LocateOptions::validate() const { validate_fields(*this, fields(), "locate"); }

void model_paths(const Geometry& g, const BedModel& bed, const Vec3& p, double* out) {
  for (std::size_t k = 0; k < g.rx.size(); ++k) out[k] = bistatic_path(p, g.tx, g.rx[k], bed);
}

namespace {
// Sum of the squared path residuals at p.
double residual2(const Geometry& g, const BedModel& bed, const Vec3& p, const double* paths) {
  double model[kMaxRx], sum = 0;
  model_paths(g, bed, p, model);
  for (std::size_t k = 0; k < g.rx.size(); ++k) sum += (paths[k] - model[k]) * (paths[k] - model[k]);
  return sum;
}
}  // namespace

double gdop(const Geometry& g, const Vec3& p, const BedModel& bed) {
  Jac H(g.rx.size(), 3);
  visit_paths(g, bed, p, [&](std::size_t k, double, const Vec3& grad, double) { H.row(Eigen::Index(k)) = grad.transpose(); });
  const Eigen::JacobiSVD<Jac> svd(H);
  const auto s = svd.singularValues();
  if (s.size() < 3 || s[2] <= 1e-12 * s[0]) return std::numeric_limits<double>::infinity();
  return std::sqrt((1.0 / s.array().square()).sum());
}

Locator::Locator(const Geometry& g, const BedModel& bed, const LocateOptions& opt) : geom_(g), bed_(bed), opt_(opt) {
  opt_.validate();
  // Unknowns per sample: z alone (vertical), the in-plane offset and z, or x, y and z.
  const std::size_t unknowns = opt_.mode == LocateOptions::Mode::ClosedForm ? 3 : opt_.vertical ? 1 : opt_.planar() ? 2 : 3;
  if (g.rx.size() < unknowns || g.rx.size() > kMaxRx)
    throw ConfigError(fmt::format("locate: needs {} to {} receivers, the geometry has {}", unknowns, kMaxRx, g.rx.size()));
  if (opt_.planar() && opt_.mode != LocateOptions::Mode::Fast)
    throw ConfigError("locate: the planar model is solved by Gauss-Newton only (locate.mode fast)");
}

// z alone: the one-column least squares is a projection, in scalars (the fast path's locate).
bool Locator::solve_vertical(const double* paths, Vec3& p, double& res2, int& iterations) const {
  const std::size_t R = geom_.rx.size();
  const bool bed = bed_.excess_index != 0.0;
  Signature sig = bed ? signature(geom_, bed_, p) : Signature{};
  const Eigen::Matrix3d z_only = Vec3::UnitZ() * Vec3::UnitZ().transpose();
  bool full_rank = true;
  iterations = 0;
  for (int it = 0; it < opt_.max_iterations; ++it) {
    double hr = 0, hh = 0, hc = 0;
    res2 = 0;
    if (bed) {  // d path / dz with the bed's term, and the bound on |d^2 path / dz^2|
      visit_paths(geom_, bed_, p, [&](std::size_t k, double path, const Vec3& grad, double curvature) {
        const double r = paths[k] - path, h = grad.z();
        hr += h * r, hh += h * h, hc += std::abs(h) * curvature, res2 += r * r;
      });
    } else {
      const Vec3 dt = p - geom_.tx;
      const double lt = dt.norm(), ht = dt.z() / lt, ct = (1 - ht * ht) / lt;
      for (std::size_t k = 0; k < R; ++k) {
        const Vec3 dr = p - geom_.rx[k];
        const double lr = dr.norm(), hk = dr.z() / lr;
        const double r = paths[k] - (lt + lr);
        const double h = ht + hk, c = ct + (1 - hk * hk) / lr;  // d path / dz and d^2 path / dz^2
        hr += h * r, hh += h * h, hc += h * c, res2 += r * r;
      }
    }
    full_rank = hh > 1e-12;
    const double gn = full_rank ? hr / hh : 0.0;
    Vec3 q = p;
    q.z() += gn;
    const bool kink = across_kink_if(geom_, bed_, opt_.tolerance_m, paths, p, q, sig, z_only);
    const double step = kink ? q.z() - p.z() : gn;
    p = q;
    iterations = it + 1;
    // Converged when the next step would be below the tolerance: the paths' curvature leaves
    // |sum h c| step^2 / (2 sum h^2) after this one (Gauss-Newton on a nearly linear model;
    // with the bed, sum |h| c with c the bound on the curvature, the Jacobian being exact).
    // Warm-started at rest that is one step, in flight two. The residual follows the step to
    // first order (its second-order part is that same negligible amount).
    if (kink ? std::abs(step) < opt_.tolerance_m
             : std::abs(hc) * step * step / (2 * hh) < opt_.tolerance_m || std::abs(step) < opt_.tolerance_m) {
      res2 = kink ? residual2(geom_, bed_, p, paths) : full_rank ? std::max(0.0, res2 - hr * hr / hh) : res2;
      return full_rank;
    }
  }
  res2 = residual2(geom_, bed_, p, paths);
  return full_rank;
}

// In the plane: unknowns (offset along u, z), the Jacobian's two columns H u and H e_z.
bool Locator::solve_planar(const double* paths, Vec3& p, double& res2, int& iterations) const {
  using Jac2 = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxRx, 2>;
  const Eigen::Index R = Eigen::Index(geom_.rx.size());
  const Vec3 u(std::cos(opt_.plane_azimuth_rad), std::sin(opt_.plane_azimuth_rad), 0.0);
  Jac H(R, 3);
  Jac2 J(R, 2);
  Res r(R);
  const Eigen::Matrix3d plane = u * u.transpose() + Vec3::UnitZ() * Vec3::UnitZ().transpose();
  Eigen::Matrix<double, 3, 2> columns;  // the unknowns' directions
  columns << u, Vec3::UnitZ();
  const bool bed = bed_.excess_index != 0.0;
  Hessians hess;
  Signature sig = bed ? signature(geom_, bed_, p) : Signature{};
  bool full_rank = true;
  iterations = 0;
  for (int it = 0; it < opt_.max_iterations; ++it) {
    if (bed)
      linearise(geom_, bed_, p, paths, r, H, hess);
    else
      linearise(geom_, bed_, p, paths, r, H);
    res2 = r.squaredNorm();
    J.col(0) = H * u, J.col(1) = H.col(2);
    const Eigen::ColPivHouseholderQR<Jac2> qr(J);
    full_rank = qr.rank() == 2;
    Eigen::Vector2d d = qr.solve(r);
    if (bed && full_rank && R > 2)  // Newton's term, as in the free solve
      d = newton_step<2>(r - J * d, hess, columns, qr.matrixR().topLeftCorner<2, 2>().triangularView<Eigen::Upper>(),
                         qr.colsPermutation().toDenseMatrix().cast<double>(), d);
    const Vec3 gn = d[0] * u + Vec3(0, 0, d[1]);
    Vec3 q = p + gn;
    const bool kink = across_kink_if(geom_, bed_, opt_.tolerance_m, paths, p, q, sig, plane);
    if (kink) res2 = residual2(geom_, bed_, q, paths);
    const double step = kink ? (q - p).norm() : gn.norm();
    p = q;
    iterations = it + 1;
    if (step < opt_.tolerance_m) return full_rank;  // res2: as in solve()
  }
  res2 = residual2(geom_, bed_, p, paths);
  return full_rank;
}

bool Locator::solve(const double* paths, Vec3& p, double& res2, int& iterations) const {
  if (opt_.vertical) return solve_vertical(paths, p, res2, iterations);
  if (opt_.planar()) return solve_planar(paths, p, res2, iterations);
  return bed_.excess_index != 0.0 ? solve_free<true>(paths, p, res2, iterations)
                                  : solve_free<false>(paths, p, res2, iterations);
}

// Free 3-D; Bed: the bed is modelled (its second-order term and kinks). Two instances, so the
// bed-free one does exactly what it did before the bed's term was in the Jacobian.
template <bool Bed>
bool Locator::solve_free(const double* paths, Vec3& p, double& res2, int& iterations) const {
  const Eigen::Index R = Eigen::Index(geom_.rx.size());
  Jac H(R, 3);
  Res r(R);
  [[maybe_unused]] Eigen::Matrix3d Rqr;
  [[maybe_unused]] Hessians hess;
  [[maybe_unused]] Signature sig;
  if constexpr (Bed) sig = signature(geom_, bed_, p);
  bool full_rank = true;
  iterations = 0;
  for (int it = 0; it < opt_.max_iterations; ++it) {
    // Legs once per iteration, for both the model and its Jacobian (and with the bed the
    // paths' Hessians, for the residuals' second-order term).
    double curvature2;
    if constexpr (Bed)
      curvature2 = linearise(geom_, bed_, p, paths, r, H, hess);
    else
      curvature2 = linearise(geom_, bed_, p, paths, r, H);
    res2 = r.squaredNorm();
    // Householder QR: the columns are sums of unit vectors, alike in scale, so pivoting buys
    // nothing but its cost; a near-singular one goes to the pivoted QR, which finds the rank
    // and a basic solution.
    Vec3 step;
    double pinv_norm = std::numeric_limits<double>::infinity();
    Eigen::Matrix3d* const Rq = Bed ? &Rqr : nullptr;
    if (R == 3   ? householder_step<3>(H, r, step, pinv_norm, Rq)
        : R == 4 ? householder_step<4>(H, r, step, pinv_norm, Rq)
                 : householder_step<Eigen::Dynamic>(H, r, step, pinv_norm, Rq)) {
      full_rank = true;
      if (Bed && R > 3) step = newton_step<3>(r - H * step, hess, Eigen::Matrix3d::Identity(), Rqr, Eigen::Matrix3d::Identity(), step);
    } else {
      const Eigen::ColPivHouseholderQR<Jac> piv(H);
      full_rank = piv.rank() == 3;
      step = piv.solve(r);
    }
    bool kink = false;
    if constexpr (Bed) {
      Vec3 q = p + step;
      kink = across_kink_if(geom_, bed_, opt_.tolerance_m, paths, p, q, sig, Eigen::Matrix3d::Identity());
      if (kink) step = q - p;
    }
    p += step;
    iterations = it + 1;
    // Converged when the next step would be below the tolerance. The Jacobian is exact (the
    // bed's term in it) and the convergence quadratic: the paths' curvature leaves at most
    // |step|^2 sqrt(curvature2) / 2 of residual that the linear step missed, which moves the
    // solution by at most ||H^+|| times that. Warm-started from the previous sample that is
    // two steps, where a test on the step itself takes three. The residual then loses the
    // part the step explained, |H step|^2 (r - H step is orthogonal to H step).
    // Across a kink (across_kink) the curvature says nothing: the step itself must be small.
    const double h = step.norm(), next = 0.5 * h * h * std::sqrt(curvature2) * pinv_norm;
    if (h < opt_.tolerance_m || (!kink && next < opt_.tolerance_m)) {
      res2 = kink ? residual2(geom_, bed_, p, paths) : full_rank ? std::max(0.0, res2 - (H * step).squaredNorm()) : res2;
      return full_rank;
    }
  }
  res2 = residual2(geom_, bed_, p, paths);
  return full_rank;
}

LocateSummary Locator::locate_all(const double* paths, std::size_t n, const Vec3& start, Vec3* positions) const {
  if (opt_.mode == LocateOptions::Mode::ClosedForm)
    return ClosedFormLocator(geom_, opt_.vertical).locate_all(paths, n, start, positions);
  LocateSummary s;
  s.samples = n;
  const std::size_t R = geom_.rx.size();
  Vec3 p = start;
  double sum2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double res2;
    int iters;
    if (!solve(paths + i * R, p, res2, iters)) ++s.rank_deficient;
    if (iters >= opt_.max_iterations) ++s.not_converged;
    if (opt_.mode == LocateOptions::Mode::Accurate) {
      refine_position_ceres(geom_, bed_, paths + i * R, p, opt_.vertical);
      res2 = residual2(geom_, bed_, p, paths + i * R);
    }
    sum2 += res2;
    s.max_residual_m = std::max(s.max_residual_m, std::sqrt(res2 / R));
    positions[i] = p;
  }
  s.residual_rms_m = n ? std::sqrt(sum2 / (n * R)) : 0.0;
  return s;
}

}  // namespace radar
