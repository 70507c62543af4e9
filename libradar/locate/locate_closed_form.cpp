#include "libradar/locate/locate_closed_form.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"

namespace radar {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

ClosedFormStatus failure(const char* message, double condition, bool rank_deficient) {
  ClosedFormStatus s;
  s.message = message;
  s.condition = condition;
  s.rank_deficient = rank_deficient;
  return s;
}
}  // namespace

ClosedFormLocator::ClosedFormLocator(const Geometry& g, bool vertical)
    : geom_(g), vertical_(vertical), R_(int(g.rx.size())) {
  const int min_rx = vertical ? 1 : 3;
  if (R_ < min_rx || R_ > kMaxRx)
    throw ConfigError(std::string("locate closed form: ") + (vertical ? "vertical needs 1" : "needs 3") +
                      " to 16 receivers, the geometry has " + std::to_string(R_));
  // Centred at tx: the equations hold |s_k|^2 instead of |rx_k|^2 - |tx|^2, a difference of
  // two large numbers when the lab frame is far from the antennas.
  const int M = vertical ? 1 : 3;
  Eigen::MatrixXd G(R_, M);  // the rows s_k restricted to the unknown coordinates
  for (int k = 0; k < R_; ++k) {
    const Vec3 s = g.rx[std::size_t(k)] - g.tx;
    for (int i = 0; i < 3; ++i) s_[k][i] = s[i];
    s2_[k] = s.squaredNorm();
    if (vertical)
      G(k, 0) = s.z();
    else
      G.row(k) = s.transpose();
  }
  for (auto& row : pinv_) std::fill(std::begin(row), std::end(row), 0.0);
  for (auto& row : minv_) std::fill(std::begin(row), std::end(row), 0.0);
  // SVD once per geometry (not per sample): the exact condition, and a pseudo-inverse that
  // stays the least-squares solution for R > 3 without normal equations.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(G, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  cond_ = sv[M - 1] > 0 ? sv[0] / sv[M - 1] : kInf;
  if (!(cond_ <= kClosedFormMaxCondition)) return;
  const Eigen::MatrixXd P = svd.matrixV() * sv.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
  const Eigen::MatrixXd Mi = svd.matrixV() * sv.cwiseInverse().cwiseAbs2().asDiagonal() * svd.matrixV().transpose();
  for (int i = 0; i < M; ++i) {
    for (int k = 0; k < R_; ++k) pinv_[i][k] = P(i, k);
    for (int j = 0; j < M; ++j) minv_[i][j] = Mi(i, j);
  }
}

// M unknown coordinates: 3 (x, y, z) or 1 (z, with x and y from the hint). Unknowns u, the
// known part q0: q = q0 + E u, and the equations read G u = L r0 - d, d_k = c_k + s_k . q0.
template <int M>
ClosedFormStatus ClosedFormLocator::solve_impl(const double* L, const Vec3& hint, Vec3& p) const {
  using VecM = Eigen::Matrix<double, M, 1>;
  constexpr int off = 3 - M;  // first unknown coordinate: x, or z alone
  p = hint;
  if (!(cond_ <= kClosedFormMaxCondition))
    return failure("rank deficient: the antennas do not span the unknown coordinates", cond_, true);
  const Vec3 qh = hint - geom_.tx;
  Vec3 q0 = qh;
  for (int i = off; i < 3; ++i) q0[i] = 0.0;
  double d[kMaxRx];
  double min_leg = kInf;  // the largest admissible r0: no receive leg is negative
  for (int k = 0; k < R_; ++k) {
    if (!std::isfinite(L[k])) return failure("no real root: a path is not finite", cond_, false);
    d[k] = 0.5 * (L[k] * L[k] - s2_[k]) + s_[k][0] * q0[0] + s_[k][1] * q0[1] + s_[k][2] * q0[2];
    min_leg = std::min(min_leg, L[k]);
  }
  // The least-squares line u(r0) = a + b r0.
  VecM a = VecM::Zero(), b = VecM::Zero();
  for (int i = 0; i < M; ++i)
    for (int k = 0; k < R_; ++k) a[i] -= pinv_[i][k] * d[k], b[i] += pinv_[i][k] * L[k];
  // The line as q = A + B (r_h + rho), r_h the hint's range. Why not in r0 itself: with
  // antennas clustered 1.4 m away |b| ~ 10, so q(0) = a is ~20 m and the quadratic in r0 has
  // coefficients ~1e4 whose discriminant cancels to a small number: ~1e-9 m of rounding at
  // the root. Around the hint the constant term is small and nothing cancels.
  const double rh = qh.norm();
  Vec3 A = q0, B = Vec3::Zero();
  A.template tail<M>() += a + b * rh;
  B.template tail<M>() = b;
  // |A + B rho|^2 = (r_h + rho)^2.
  const double alpha = B.squaredNorm() - 1.0, beta = A.dot(B) - rh;
  const double gamma = (A.norm() - rh) * (A.norm() + rh);
  const double disc = beta * beta - alpha * gamma;
  if (!(disc >= 0)) return failure("no real root: the line of solutions misses the range cone", cond_, false);
  const double sq = std::sqrt(disc);
  // Both roots without cancellation (alpha is near 0 when |b| ~ 1, i.e. one root at infinity).
  const double t = -(beta + std::copysign(sq, beta));
  const double rhos[2] = {alpha != 0 ? t / alpha : kInf, t != 0 ? gamma / t : kInf};
  double rho = NAN, best = kInf;
  for (double root : rhos) {
    if (!(rh + root >= 0 && rh + root <= min_leg)) continue;  // a leg would be negative
    const double miss = (A + B * root - qh).squaredNorm();
    if (miss < best) best = miss, rho = root;
  }
  if (!(rh + rho >= 0)) return failure("no real root: no root with both legs non-negative", cond_, false);
  const double r = rh + rho;
  // How far from tangent the line crosses the cone |q| = r0 in (q, r0) space: 1 / sin of
  // the angle between the line and the cone, infinite at a double root. eta = B.q - r0.
  const double eta = beta + alpha * rho;
  double root_cond = std::sqrt(2.0) * r * std::sqrt(1 + B.squaredNorm()) / std::abs(eta);
  Vec3 q = A + B * rho;
  if (R_ > M) {
    // Why a step at all: with R > M the equations' part outside the column space of G,
    // L_perp r0 = d_perp, measures r0 linearly, independently of the cone. The cost is
    // |G (u - a - b r0)|^2 + w (r0 - r_ls)^2 subject to |q| = r0; linearised at the cone point
    // its minimum is a weighted mean of the cone's r0 and r_ls, weights kappa (the cone's
    // curvature along the line, eta^2 / n^T M^-1 n) and w, with the off-line move that keeps
    // |q| = r0 to first order. One step suffices: the start is within the noise of the
    // optimum, so the neglected terms are of second order in the noise. The equations are
    // left unweighted: the noise of equation k is |p - rx_k| dL_k, and the receive legs of a
    // clustered antenna set differ by a few per cent, which costs a fraction of a per cent of
    // efficiency (measured against GN in the tests).
    double w = 0, wr = 0;
    for (int k = 0; k < R_; ++k) {
      double Gb = 0, Ga = 0;
      for (int i = 0; i < M; ++i) Gb += s_[k][off + i] * b[i], Ga += s_[k][off + i] * a[i];
      const double lp = L[k] - Gb, dp = d[k] + Ga;
      w += lp * lp, wr += lp * dp;
    }
    const VecM n = q.template tail<M>();
    VecM Mn;
    for (int i = 0; i < M; ++i) {
      Mn[i] = 0;
      for (int j = 0; j < M; ++j) Mn[i] += minv_[i][j] * n[j];
    }
    const double nMn = n.dot(Mn);
    if (w > 0 && nMn > 0) {
      const double kappa = eta * eta / nMn;
      const double delta = (wr - w * r) / (kappa + w);  // w (r_ls - r) / (kappa + w)
      q.template tail<M>() += b * delta - (eta * delta / nMn) * Mn;
      root_cond *= kappa / (kappa + w);  // the linear equation pins r0 where the cone cannot
    }
  }
  ClosedFormStatus s;
  s.condition = cond_ * std::max(1.0, root_cond);
  if (!(s.condition <= kClosedFormMaxCondition)) {
    s.condition = kInf;
    s.rank_deficient = true;
    s.message = "rank deficient: a double root (the two mirror solutions merge)";
    return s;
  }
  p = geom_.tx + q;
  for (int i = 0; i < off; ++i) p[i] = hint[i];  // known coordinates exactly, not tx + (hint - tx)
  s.ok = true;
  s.message = "ok";
  return s;
}

ClosedFormStatus ClosedFormLocator::solve(const double* paths, const Vec3& hint, Vec3& p) const {
  return vertical_ ? solve_impl<1>(paths, hint, p) : solve_impl<3>(paths, hint, p);
}

LocateSummary ClosedFormLocator::locate_all(const double* paths, std::size_t n, const Vec3& start,
                                            Vec3* positions) const {
  LocateSummary s;
  s.samples = n;
  const std::size_t R = std::size_t(R_);
  const BedModel air;
  Vec3 p = start;
  double sum2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double* d = paths + i * R;
    Vec3 next;
    const ClosedFormStatus st = solve(d, p, next);
    if (st.ok)
      p = next;
    else
      ++s.not_converged, s.rank_deficient += st.rank_deficient;
    double model[kMaxRx];
    model_paths(geom_, air, p, model);
    double res2 = 0;
    for (std::size_t k = 0; k < R; ++k) res2 += (d[k] - model[k]) * (d[k] - model[k]);
    sum2 += res2;
    s.max_residual_m = std::max(s.max_residual_m, std::sqrt(res2 / R));
    positions[i] = p;
  }
  s.residual_rms_m = n ? std::sqrt(sum2 / (n * R)) : 0.0;
  return s;
}

ClosedFormStatus locate_closed_form(const Geometry& g, const double* paths, const Vec3& hint, bool vertical, Vec3& p) {
  return ClosedFormLocator(g, vertical).solve(paths, hint, p);
}

LocateSummary locate_all_closed_form(const Geometry& g, const double* paths, std::size_t n, const Vec3& start,
                                     bool vertical, Vec3* positions) {
  return ClosedFormLocator(g, vertical).locate_all(paths, n, start, positions);
}

}  // namespace radar
