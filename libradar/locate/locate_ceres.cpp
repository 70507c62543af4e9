// The accurate rung of locate: kept in its own translation unit because ceres/ceres.h is the
// heaviest header of the build.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "libradar/locate/locate.h"

namespace radar {
namespace {
struct PathResidual {
  const Geometry* g;
  const BedModel* bed;
  const double* paths;
  template <typename T>
  bool operator()(const T* p, T* r) const {
    for (std::size_t k = 0; k < g->rx.size(); ++k) r[k] = T(paths[k]) - bistatic_path(p, g->tx, g->rx[k], *bed);
    return true;
  }
};
}  // namespace

bool refine_position_ceres(const Geometry& g, const BedModel& bed, const double* paths, Vec3& p, bool vertical) {
  const PathResidual residual{&g, &bed, paths};
  const auto half_sum2 = [&](const double* x) {  // Ceres' cost; the Locator allows 16 receivers at most
    double r[16], sum = 0;
    residual(x, r);
    for (std::size_t k = 0; k < g.rx.size(); ++k) sum += 0.5 * r[k] * r[k];
    return sum;
  };
  const double before = half_sum2(p.data());
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  auto* cost = new ceres::AutoDiffCostFunction<PathResidual, ceres::DYNAMIC, 3>(new PathResidual{&g, &bed, paths},
                                                                              int(g.rx.size()));
  problem.AddResidualBlock(cost, nullptr, p.data());
  if (vertical) problem.SetManifold(p.data(), new ceres::SubsetManifold(3, {0, 1}));
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 20;
  so.function_tolerance = 1e-16;
  so.parameter_tolerance = 1e-14;
  so.gradient_tolerance = 1e-20;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (summary.termination_type == ceres::CONVERGENCE) return true;
  // The function tolerance is below double's rounding (2.2e-16): started at Gauss-Newton's
  // solution, Ceres may take its 20 iterations in steps of rounding size, or give up after
  // steps whose predicted decrease rounds to nothing, without meeting it. That is converged
  // too when the cost did not change beyond its rounding, sum |r_k| eps |d_k| <=
  // sqrt(2 cost R) eps max |d_k| for residuals r_k of paths d_k (4 eps for the subtraction).
  const double after = half_sum2(p.data());
  double dmax = 0;
  for (std::size_t k = 0; k < g.rx.size(); ++k) dmax = std::max(dmax, std::abs(paths[k]));
  return std::abs(after - before) <= 4 * 2.2e-16 * std::sqrt(2 * before * double(g.rx.size())) * dmax;
}

}  // namespace radar
