// The saturating law of power_law.h, gamma(v) = g_inf + (g_0 - g_inf) exp(-v / v_c): nonlinear
// in v_c alone, so the start is a variable projection (for each v_c on a log grid the other two
// are a linear QR fit; the best grid point wins) and Levenberg-Marquardt (Ceres) polishes all
// three. Kept apart from power_law.cpp because ceres/ceres.h dominates build time.
#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "libradar/base/errors.h"
#include "libradar/fit/power_law.h"
#include "libradar/fit/power_law_detail.h"
#include "libradar/iq/fit_common.h"

namespace radar {

void SaturatingFitOptions::validate() const {
  require(min_scale_mps > 0 && min_scale_mps < max_scale_mps, "saturating.min_scale_mps", min_scale_mps,
          "in (0, max_scale_mps) m/s");
  require(max_scale_mps > min_scale_mps && max_scale_mps <= 1e4, "saturating.max_scale_mps", max_scale_mps,
          "in (min_scale_mps, 1e4] m/s");
  require(start_grid >= 4 && start_grid <= 10000, "saturating.start_grid", start_grid, "in [4, 10000]");
  require(max_iterations >= 1 && max_iterations <= 10000, "saturating.max_iterations", max_iterations,
          "in [1, 10000]");
}

namespace {

// d model / d (g_inf, g_0, v_c) at each speed: the columns of the fit's design (linear in the
// first two), of the LM Jacobian and of the covariance.
Eigen::MatrixXd model_jacobian(const Eigen::VectorXd& v, double g_inf, double g_0, double v_c) {
  Eigen::MatrixXd j(v.size(), 3);
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    const double e = std::exp(-v(i) / v_c);
    j(i, 0) = 1.0 - e;
    j(i, 1) = e;
    j(i, 2) = (g_0 - g_inf) * e * v(i) / (v_c * v_c);
  }
  return j;
}

double model(double v, const double* p) { return p[0] + (p[1] - p[0]) * std::exp(-v / p[2]); }

// All points in one residual block, (y - model) / sigma, with the analytic Jacobian.
class SaturatingCost : public ceres::CostFunction {
 public:
  SaturatingCost(const Eigen::VectorXd& v, const Eigen::VectorXd& y, const Eigen::VectorXd& s) : v_(v), y_(y), s_(s) {
    set_num_residuals(int(v.size()));
    mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const double* p = params[0];
    if (!(p[2] > 0)) return false;
    for (Eigen::Index i = 0; i < v_.size(); ++i) residuals[i] = (y_(i) - model(v_(i), p)) / s_(i);
    if (jacobians && jacobians[0]) {
      const Eigen::MatrixXd j = model_jacobian(v_, p[0], p[1], p[2]);
      for (Eigen::Index i = 0; i < v_.size(); ++i)
        for (int k = 0; k < 3; ++k) jacobians[0][i * 3 + k] = -j(i, k) / s_(i);
    }
    return true;
  }

 private:
  Eigen::VectorXd v_, y_, s_;
};

Eigen::VectorXd to_eigen(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
}

}  // namespace

SaturatingFit fit_saturating(const std::vector<double>& speed_mps, const std::vector<double>& y,
                             const std::vector<double>& sigma_y, const SaturatingFitOptions& opt) {
  opt.validate();
  const char* what = "saturating law";
  law_detail::check_points(speed_mps, y, sigma_y, 4, false, what);
  std::vector<double> distinct(speed_mps);
  std::sort(distinct.begin(), distinct.end());
  if (std::unique(distinct.begin(), distinct.end()) - distinct.begin() < 3)
    throw ProcessingError(fmt::format("{}: fewer than 3 distinct speeds: 3 parameters are undetermined", what));
  const Eigen::VectorXd v = to_eigen(speed_mps), ey = to_eigen(y), s = to_eigen(sigma_y);

  // Start: with v_c fixed the model is linear in (g_inf, g_0); a v_c the data cannot resolve
  // (every exp(-v/v_c) near 0 or near 1) is rank deficient there and skipped.
  double p[3] = {0, 0, 0}, best = std::numeric_limits<double>::infinity();
  const double ratio = std::log(opt.max_scale_mps / opt.min_scale_mps);
  for (int k = 0; k < opt.start_grid; ++k) {
    const double v_c = opt.min_scale_mps * std::exp(ratio * k / (opt.start_grid - 1));
    try {
      const WeightedLsq f = solve_weighted_lsq(model_jacobian(v, 0, 0, v_c).leftCols(2), ey, s, what);
      if (f.chi2 < best) best = f.chi2, p[0] = f.params(0), p[1] = f.params(1), p[2] = v_c;
    } catch (const ProcessingError&) {
    }
  }
  if (!std::isfinite(best))
    throw ProcessingError(fmt::format("{}: no v_c in [{}, {}] m/s fits the speeds", what, opt.min_scale_mps,
                                      opt.max_scale_mps));

  ceres::Problem problem;
  problem.AddResidualBlock(new SaturatingCost(v, ey, s), nullptr, p);
  problem.SetParameterLowerBound(p, 2, opt.min_scale_mps);
  problem.SetParameterUpperBound(p, 2, opt.max_scale_mps);
  ceres::Solver::Options so = fit::solver_options(ceres::DENSE_QR, opt.max_iterations);
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (summary.termination_type == ceres::FAILURE)
    throw ProcessingError(fmt::format("{}: the solver failed: {}", what, summary.message));

  SaturatingFit out;
  out.g_inf = p[0], out.g_0 = p[1], out.v_c_mps = p[2];
  out.iterations = int(summary.iterations.size());
  out.message = ceres::TerminationTypeToString(summary.termination_type);
  // Within 1e-6 of a bound: the LM stopped against it, not at a minimum.
  out.at_bound = p[2] <= opt.min_scale_mps * (1 + 1e-6) || p[2] >= opt.max_scale_mps * (1 - 1e-6);
  if (out.at_bound) out.message += fmt::format("; v_c at its search bound {} m/s", p[2]);
  double chi2 = 0;
  for (Eigen::Index i = 0; i < v.size(); ++i) chi2 += std::pow((ey(i) - model(v(i), p)) / s(i), 2);
  law_detail::finish_quality(out.quality, speed_mps.size(), 3, chi2, opt.scale_covariance);
  // Covariance (J^T J)^-1 from the QR of the weighted Jacobian at the solution (the linearised
  // fit); undetermined directions (at a bound, typically) leave infinite sigmas and say so.
  try {
    out.covariance = solve_weighted_lsq(model_jacobian(v, p[0], p[1], p[2]), ey, s, what).covariance;
    if (out.quality.covariance_scaled) out.covariance *= out.quality.reduced_chi2;
    out.sigma_g_inf = std::sqrt(out.covariance(0, 0));
    out.sigma_g_0 = std::sqrt(out.covariance(1, 1));
    out.sigma_v_c_mps = std::sqrt(out.covariance(2, 2));
  } catch (const ProcessingError& e) {
    const double inf = std::numeric_limits<double>::infinity();
    out.sigma_g_inf = out.sigma_g_0 = out.sigma_v_c_mps = inf;
    out.covariance.setConstant(inf);
    out.message += fmt::format("; covariance undetermined ({})", e.what());
  }
  return out;
}

}  // namespace radar
