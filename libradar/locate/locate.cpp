#include "libradar/locate/locate.h"

#include <fmt/format.h>

#include <Eigen/Dense>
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
bool householder_step(const Jac& H, const Res& r, Vec3& step, double& pinv_norm) {
  using M = Eigen::Matrix<double, Rows, 3, 0, Rows == Eigen::Dynamic ? kMaxRx : Rows, 3>;
  using V = Eigen::Matrix<double, Rows, 1, 0, Rows == Eigen::Dynamic ? kMaxRx : Rows, 1>;
  const Eigen::HouseholderQR<M> qr{M(H)};
  const Vec3 d = qr.matrixQR().diagonal().cwiseAbs();
  if (!(d.minCoeff() > 1e-12 * d.maxCoeff())) return false;
  step = qr.solve(V(r));
  const auto& U = qr.matrixQR();  // R's inverse, written out (a triangular solve costs ten times more)
  const double a = U(0, 0), b = U(0, 1), c = U(0, 2), e = U(1, 1), f = U(1, 2), g = U(2, 2);
  pinv_norm = std::sqrt(1 / (a * a) + 1 / (e * e) + 1 / (g * g) + std::pow(b / (a * e), 2) + std::pow(f / (e * g), 2) +
                        std::pow((b * f - c * e) / (a * e * g), 2));
  return true;
}

void jacobian(const Geometry& g, const Vec3& p, Jac& H) {
  const Vec3 ut = (p - g.tx).normalized();
  for (std::size_t k = 0; k < g.rx.size(); ++k) H.row(k) = (ut + (p - g.rx[k]).normalized()).transpose();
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

double gdop(const Geometry& g, const Vec3& p) {
  Jac H(g.rx.size(), 3);
  jacobian(g, p, H);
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
  bool full_rank = true;
  iterations = 0;
  for (int it = 0; it < opt_.max_iterations; ++it) {
    const Vec3 dt = p - geom_.tx;
    const double lt = dt.norm(), ht = dt.z() / lt, ct = (1 - ht * ht) / lt;
    double hr = 0, hh = 0, hc = 0;
    res2 = 0;
    for (std::size_t k = 0; k < R; ++k) {
      const Vec3 dr = p - geom_.rx[k];
      const double lr = dr.norm(), hk = dr.z() / lr;
      const double r = paths[k] - (bed ? bistatic_path(p, geom_.tx, geom_.rx[k], bed_) : lt + lr);
      const double h = ht + hk, c = ct + (1 - hk * hk) / lr;  // d path / dz and d^2 path / dz^2
      hr += h * r, hh += h * h, hc += h * c, res2 += r * r;
    }
    full_rank = hh > 1e-12;
    const double step = full_rank ? hr / hh : 0.0;
    p.z() += step;
    iterations = it + 1;
    // Converged when the next step would be below the tolerance: the paths' curvature leaves
    // |sum h c| step^2 / (2 sum h^2) after this one (Gauss-Newton on a nearly linear model).
    // Warm-started at rest that is one step, in flight two. The residual follows the step to
    // first order (its second-order part is that same negligible amount).
    if (std::abs(hc) * step * step / (2 * hh) < opt_.tolerance_m || std::abs(step) < opt_.tolerance_m) {
      if (full_rank) res2 = std::max(0.0, res2 - hr * hr / hh);
      return full_rank;
    }
  }
  double model[kMaxRx];
  model_paths(geom_, bed_, p, model);
  res2 = 0;
  for (std::size_t k = 0; k < R; ++k) res2 += (paths[k] - model[k]) * (paths[k] - model[k]);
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
  double model[kMaxRx];
  bool full_rank = true;
  iterations = 0;
  for (int it = 0; it < opt_.max_iterations; ++it) {
    model_paths(geom_, bed_, p, model);
    for (Eigen::Index k = 0; k < R; ++k) r[k] = paths[k] - model[k];
    res2 = r.squaredNorm();
    jacobian(geom_, p, H);
    J.col(0) = H * u, J.col(1) = H.col(2);
    const Eigen::ColPivHouseholderQR<Jac2> qr(J);
    full_rank = qr.rank() == 2;
    const Eigen::Vector2d d = qr.solve(r);
    const Vec3 step = d[0] * u + Vec3(0, 0, d[1]);
    p += step;
    iterations = it + 1;
    if (step.norm() < opt_.tolerance_m) return full_rank;  // res2: as in solve()
  }
  model_paths(geom_, bed_, p, model);
  res2 = 0;
  for (Eigen::Index k = 0; k < R; ++k) res2 += (paths[k] - model[k]) * (paths[k] - model[k]);
  return full_rank;
}

bool Locator::solve(const double* paths, Vec3& p, double& res2, int& iterations) const {
  if (opt_.vertical) return solve_vertical(paths, p, res2, iterations);
  if (opt_.planar()) return solve_planar(paths, p, res2, iterations);
  const Eigen::Index R = Eigen::Index(geom_.rx.size());
  Jac H(R, 3);
  Res r(R);
  bool full_rank = true;
  iterations = 0;
  const bool bed = bed_.excess_index != 0.0;
  for (int it = 0; it < opt_.max_iterations; ++it) {
    // Legs once per iteration, for both the model and its Jacobian.
    const Vec3 dt = p - geom_.tx;
    const double lt = dt.norm();
    const Vec3 ut = dt / lt;
    double curvature2 = 0;  // sum over receivers of (1 / lt + 1 / lr)^2: the paths' Hessians' norms
    for (Eigen::Index k = 0; k < R; ++k) {
      const Vec3 dr = p - geom_.rx[std::size_t(k)];
      const double lr = dr.norm();
      const double model = bed ? bistatic_path(p, geom_.tx, geom_.rx[std::size_t(k)], bed_) : lt + lr;
      r[k] = paths[k] - model;
      H.row(k) = (ut + dr / lr).transpose();
      curvature2 += std::pow(1 / lt + 1 / lr, 2);
    }
    res2 = r.squaredNorm();
    // Householder QR: the columns are sums of unit vectors, alike in scale, so pivoting buys
    // nothing but its cost; a near-singular one goes to the pivoted QR, which finds the rank
    // and a basic solution.
    Vec3 step;
    double pinv_norm = std::numeric_limits<double>::infinity();
    if (R == 3 ? householder_step<3>(H, r, step, pinv_norm) : R == 4 ? householder_step<4>(H, r, step, pinv_norm)
                                                                  : householder_step<Eigen::Dynamic>(H, r, step, pinv_norm)) {
      full_rank = true;
    } else {
      const Eigen::ColPivHouseholderQR<Jac> piv(H);
      full_rank = piv.rank() == 3;
      step = piv.solve(r);
    }
    p += step;
    iterations = it + 1;
    // Converged when the next step would be below the tolerance. Without the bed the Jacobian
    // is exact and the convergence quadratic: the paths' curvature leaves at most
    // |step|^2 sqrt(curvature2) / 2 of residual that the linear step missed, which moves the
    // solution by at most ||H^+|| times that. Warm-started from the previous sample that is
    // two steps, where a test on the step itself takes three. The residual then loses the
    // part the step explained, |H step|^2 (r - H step is orthogonal to H step). With the bed
    // the Jacobian omits its term and the convergence is linear: the step itself must be small.
    const double h = step.norm(), next = 0.5 * h * h * std::sqrt(curvature2) * pinv_norm;
    if (h < opt_.tolerance_m || (!bed && next < opt_.tolerance_m)) {
      if (full_rank) res2 = std::max(0.0, res2 - (H * step).squaredNorm());
      return full_rank;
    }
  }
  double model[kMaxRx];
  model_paths(geom_, bed_, p, model);
  res2 = 0;
  for (Eigen::Index k = 0; k < R; ++k) res2 += (paths[k] - model[k]) * (paths[k] - model[k]);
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
      double model[kMaxRx];
      model_paths(geom_, bed_, p, model);
      res2 = 0;
      for (std::size_t k = 0; k < R; ++k) res2 += (paths[i * R + k] - model[k]) * (paths[i * R + k] - model[k]);
    }
    sum2 += res2;
    s.max_residual_m = std::max(s.max_residual_m, std::sqrt(res2 / R));
    positions[i] = p;
  }
  s.residual_rms_m = n ? std::sqrt(sum2 / (n * R)) : 0.0;
  return s;
}

}  // namespace radar
