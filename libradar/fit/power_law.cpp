// The linear campaign laws (power_law.h): power law, fixed-exponent test, straight line. The
// saturating fit, which needs Ceres, is in power_law_ceres.cpp.
#include "libradar/fit/power_law.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>

#include <fmt/format.h>

#include "libradar/base/errors.h"
#include "libradar/fit/power_law_detail.h"

namespace radar {

WeightedLsq solve_weighted_lsq(const Eigen::MatrixXd& design, const Eigen::VectorXd& y, const Eigen::VectorXd& sigma,
                               const std::string& what) {
  assert(design.rows() == y.size() && y.size() == sigma.size());
  const Eigen::VectorXd w = sigma.cwiseInverse();
  const Eigen::MatrixXd a = w.asDiagonal() * design;
  const Eigen::VectorXd b = w.cwiseProduct(y);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  // The threshold is relative to the largest pivot: columns the data cannot tell apart to
  // 1e-12 (two equal speeds, a v_c far beyond the data) are rank deficiency, not a fit.
  qr.setThreshold(1e-12);
  if (qr.rank() < a.cols())
    throw ProcessingError(fmt::format("{}: the data determine only {} of {} parameters", what, qr.rank(), a.cols()));
  WeightedLsq out;
  out.params = qr.solve(b);
  out.chi2 = (a * out.params - b).squaredNorm();
  // Cov = (A^T A)^-1 = P R^-1 R^-T P^T from the R factor of A P = Q R.
  const Eigen::Index p = a.cols();
  const Eigen::MatrixXd r = qr.matrixR().topLeftCorner(p, p).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd rinv = r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::MatrixXd perm = qr.colsPermutation();
  out.covariance = perm * (rinv * rinv.transpose()) * perm.transpose();
  return out;
}

namespace law_detail {

void check_points(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma,
                  std::size_t min_points, bool positive, const char* what) {
  if (x.size() != y.size() || x.size() != sigma.size())
    throw ConfigError(fmt::format("{}: {} x, {} y and {} sigma: must be as many", what, x.size(), y.size(),
                                  sigma.size()));
  if (x.size() < min_points)
    throw ProcessingError(fmt::format("{}: {} points: at least {} are needed", what, x.size(), min_points));
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto bad = [&](const char* name, double v, const char* must) {
      throw ProcessingError(fmt::format("{}: point {}: {} = {}: must be {}", what, i, name, v, must));
    };
    if (!std::isfinite(x[i]) || (positive && !(x[i] > 0))) bad("x", x[i], positive ? "finite and > 0" : "finite");
    if (!std::isfinite(y[i]) || (positive && !(y[i] > 0))) bad("y", y[i], positive ? "finite and > 0" : "finite");
    if (!(sigma[i] > 0) || !std::isfinite(sigma[i])) bad("sigma", sigma[i], "finite and > 0");
  }
  if (std::all_of(x.begin(), x.end(), [&](double v) { return v == x[0]; }))
    throw ProcessingError(fmt::format("{}: all {} points have x = {}: the slope is undetermined", what, x.size(), x[0]));
}

void finish_quality(FitQuality& q, std::size_t points, std::size_t params, double chi2, bool scale) {
  q.points = points;
  q.chi2 = chi2;
  q.dof = points - params;
  q.reduced_chi2 = q.dof > 0 ? chi2 / double(q.dof) : 0.0;
  q.covariance_scaled = scale && q.reduced_chi2 > 1.0;
}

}  // namespace law_detail

namespace {

using law_detail::check_points;
using law_detail::finish_quality;

// y = c + s u by QR, with u centred on its weighted mean first: the intercept and slope of
// the centred line are uncorrelated, and ln h from 0.01 to 1 m is no longer far from zero.
// Returns (intercept at u = 0, slope), their covariance and the quality.
struct Line {
  Eigen::Vector2d p;
  Eigen::Matrix2d cov;
  FitQuality q;
};
Line centred_line(const Eigen::VectorXd& u, const Eigen::VectorXd& y, const Eigen::VectorXd& s, bool scale,
                  const char* what) {
  const Eigen::VectorXd w = s.cwiseInverse().cwiseAbs2();
  const double u_ref = w.dot(u) / w.sum();
  Eigen::MatrixXd design(u.size(), 2);
  design.col(0).setOnes();
  design.col(1) = u.array() - u_ref;
  const WeightedLsq f = solve_weighted_lsq(design, y, s, what);
  Line out;
  finish_quality(out.q, std::size_t(u.size()), 2, f.chi2, scale);
  // Back from the centred intercept: c = c' - s u_ref, a linear map J of (c', s).
  Eigen::Matrix2d j;
  j << 1.0, -u_ref, 0.0, 1.0;
  out.p = j * f.params;
  out.cov = j * f.covariance * j.transpose() * (out.q.covariance_scaled ? out.q.reduced_chi2 : 1.0);
  return out;
}

Eigen::VectorXd to_eigen(const std::vector<double>& v) { return Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size())); }

}  // namespace

PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y,
                          const std::vector<double>& sigma_y, const LinearLawOptions& opt) {
  check_points(x, y, sigma_y, 3, true, "power law");
  const Eigen::VectorXd ex = to_eigen(x), ey = to_eigen(y);
  // sigma(ln y) = sigma_y / y to first order: fine for the few-percent errors of z_max.
  const Line l = centred_line(ex.array().log(), ey.array().log(), to_eigen(sigma_y).cwiseQuotient(ey),
                              opt.scale_covariance, "power law");
  PowerLawFit f;
  f.A = std::exp(l.p(0));
  f.b = l.p(1);
  f.log_covariance = l.cov;
  // dA = A d(ln A): the first-order covariance of (A, b).
  const Eigen::Matrix2d d = Eigen::Vector2d(f.A, 1.0).asDiagonal();
  f.covariance = d * l.cov * d;
  f.sigma_A = std::sqrt(f.covariance(0, 0));
  f.sigma_b = std::sqrt(f.covariance(1, 1));
  f.quality = l.q;
  return f;
}

ExponentTest test_exponent(const std::vector<double>& x, const std::vector<double>& y,
                           const std::vector<double>& sigma_y, const PowerLawFit& fit, double b0) {
  check_points(x, y, sigma_y, 3, true, "exponent test");
  if (x.size() != fit.quality.points)
    throw ConfigError(fmt::format("exponent test: {} points, the fit had {}: must be the same points", x.size(),
                                  fit.quality.points));
  if (!std::isfinite(b0)) throw ConfigError(fmt::format("exponent test: b0 = {}: must be finite", b0));
  // With b fixed, ln A is the weighted mean of ln y - b0 ln x: one parameter, closed form.
  double sw = 0, swr = 0;
  std::vector<double> r(x.size()), w(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    r[i] = std::log(y[i]) - b0 * std::log(x[i]);
    w[i] = std::pow(y[i] / sigma_y[i], 2);
    sw += w[i];
    swr += w[i] * r[i];
  }
  ExponentTest t;
  t.b0 = b0;
  const double ln_a = swr / sw;
  t.A = std::exp(ln_a);
  for (std::size_t i = 0; i < x.size(); ++i) t.chi2 += w[i] * std::pow(r[i] - ln_a, 2);
  t.dof = x.size() - 1;
  t.reduced_chi2 = t.chi2 / double(t.dof);
  t.z_score = fit.sigma_b > 0 ? (fit.b - b0) / fit.sigma_b : 0.0;
  return t;
}

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma_y,
                 const LinearLawOptions& opt) {
  check_points(x, y, sigma_y, 3, false, "line");
  const Line l = centred_line(to_eigen(x), to_eigen(y), to_eigen(sigma_y), opt.scale_covariance, "line");
  LineFit f;
  f.intercept = l.p(0);
  f.slope = l.p(1);
  f.covariance = l.cov;
  f.sigma_intercept = std::sqrt(l.cov(0, 0));
  f.sigma_slope = std::sqrt(l.cov(1, 1));
  f.quality = l.q;
  return f;
}

}  // namespace radar
