// The accurate rung of locate: kept in its own translation unit because ceres/ceres.h is the
// heaviest header of the build.
#include <ceres/ceres.h>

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
  return summary.IsSolutionUsable();
}

}  // namespace radar
