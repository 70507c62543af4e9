#include "libradar/locate/lateral_drift.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/base/residuals.h"
#include "libradar/locate/rts_smoother.h"

namespace radar {

const std::vector<Field<LateralDriftOptions>>& LateralDriftOptions::fields() {
  using O = LateralDriftOptions;
  static const std::vector<Field<O>> f = {
      number("min_motion_s", &O::min_motion_s, 1e-4, 10, "s", "a shorter motion does not determine a drift velocity"),
      number("min_samples", &O::min_samples, 3, 1e6, "", "independent samples the drift needs from the start on")};
  return f;
}

void LateralDriftOptions::validate() const { validate_fields(*this, fields(), "lateral_drift"); }

LateralDrift fit_lateral_drift(const Geometry& g, const double* time_s, const Vec3* positions, std::size_t n,
                               const Vec3& release_m, double start_s, double stop_s, const double* path_sigma_m,
                               std::size_t independent, const LateralDriftOptions& opt, const BedModel& bed) {
  opt.validate();
  LateralDrift d;
  d.origin_m = release_m.head<2>();
  d.start_s = start_s, d.stop_s = stop_s;
  const double span = stop_s - start_s;
  if (!(span >= opt.min_motion_s)) {
    d.message = fmt::format("lateral drift: a motion of {:.3g} s is too short to fit a velocity", span);
    return d;
  }
  const std::size_t step = std::max<std::size_t>(independent, 1);
  const std::size_t i0 = std::size_t(std::lower_bound(time_s, time_s + n, start_s) - time_s);
  const Eigen::Index m = Eigen::Index(i0 < n ? (n - i0 + step - 1) / step : 0);
  if (m < Eigen::Index(opt.min_samples)) {
    d.message = fmt::format("lateral drift: {} independent samples after the start, {} needed", m, opt.min_samples);
    return d;
  }
  const std::size_t i1 = std::size_t(std::upper_bound(time_s, time_s + n, stop_s) - time_s);
  d.rest_fitted = n > i1 + 2 * step;  // a rest of a few independent samples at least
  const Eigen::Index np = d.rest_fitted ? 2 : 1;
  for (int axis = 0; axis < 2; ++axis) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, np);
    Eigen::VectorXd b(m);
    for (Eigen::Index j = 0; j < m; ++j) {
      const std::size_t i = i0 + std::size_t(j) * step;
      const Eigen::Matrix3d cov = locate_covariance(g, positions[i], path_sigma_m, false, bed);
      const double w = 1 / std::sqrt(cov(axis, axis));  // the GDOP changes along the fall
      const bool moving = !d.rest_fitted || time_s[i] <= stop_s;
      if (moving) A(j, 0) = w * (std::min(time_s[i], stop_s) - start_s) / span;  // scaled: R of the QR is O(1)
      else A(j, 1) = w;
      b[j] = w * (positions[i][axis] - (moving ? release_m[axis] : 0.0));
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
    const Eigen::MatrixXd Rm = qr.matrixQR().topRows(np).triangularView<Eigen::Upper>();
    if (!(Rm.diagonal().cwiseAbs().minCoeff() > 0) || !Rm.allFinite()) {
      d.message = "lateral drift: the geometry does not determine the lateral position";
      return d;
    }
    const Eigen::VectorXd x = qr.solve(b);
    const Eigen::VectorXd e = b - A * x;
    const double s2 = e.squaredNorm() / double(std::max<Eigen::Index>(m - np, 1)) * correlation_inflation(e);
    const Eigen::MatrixXd Rinv = Rm.inverse();
    d.velocity_mps[axis] = x[0] / span;
    d.sigma_mps[axis] = std::sqrt(s2 * Rinv.row(0).squaredNorm()) / span;
    if (d.rest_fitted) d.rest_m[axis] = x[1];
  }
  d.samples = std::size_t(m);
  d.ok = true;
  d.message = fmt::format(
      "lateral drift: ({:.3f} +- {:.2g}, {:.3f} +- {:.2g}) mm/s from t = {:.4f} s to {:.4f} s ({} samples); z solved "
      "alone on the drift line",
      1e3 * d.velocity_mps.x(), 1e3 * d.sigma_mps.x(), 1e3 * d.velocity_mps.y(), 1e3 * d.sigma_mps.y(), start_s, stop_s,
      d.samples);
  return d;
}

}  // namespace radar
