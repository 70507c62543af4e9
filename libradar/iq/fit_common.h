#pragma once
// Pieces shared by the Ceres fits of the receiver model (ellipse_fit.cpp, vertical_fit.cpp).
// Includes ceres/ceres.h: only for those translation units.
#include <ceres/ceres.h>

#include <vector>

namespace radar::fit {

inline constexpr int kMaxAmplitudeCoeffs = 9;  // amplitude degree <= 8

// Chebyshev polynomials T_0 .. T_{n-1} at tau in [-1, 1]: a well-conditioned basis for the
// amplitude's drift in time.
inline void chebyshev(double tau, int n, double* out) {
  out[0] = 1.0;
  if (n > 1) out[1] = tau;
  for (int j = 2; j < n; ++j) out[j] = 2.0 * tau * out[j - 1] - out[j - 2];
}

// A receiver's gain within [0.05, 20] and skew within +-1.3 rad while LM searches: beyond,
// the model folds onto itself (negative gain, skew past 90 degrees).
inline void bound_gain_skew(ceres::Problem& p, double* block, int gain_index, int skew_index) {
  p.SetParameterLowerBound(block, gain_index, 0.05);
  p.SetParameterUpperBound(block, gain_index, 20.0);
  p.SetParameterLowerBound(block, skew_index, -1.3);
  p.SetParameterUpperBound(block, skew_index, 1.3);
}

// Holds the amplitude coefficients past `used` at zero.
inline void fix_unused_coeffs(ceres::Problem& p, double* amp, int used) {
  if (used >= kMaxAmplitudeCoeffs) return;
  std::vector<int> fixed;
  for (int j = used; j < kMaxAmplitudeCoeffs; ++j) fixed.push_back(j);
  p.SetManifold(amp, new ceres::SubsetManifold(kMaxAmplitudeCoeffs, fixed));
}

// Ceres orders the parameter blocks of one ordering group by address, so the Jacobian's
// column order, and with it the last bits of a QR, would follow the heap layout (which a
// second thread's allocations change): one group per block, in the order they were added.
inline void order_as_added(ceres::Problem& p, ceres::Solver::Options& so) {
  std::vector<double*> blocks;
  p.GetParameterBlocks(&blocks);
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (std::size_t i = 0; i < blocks.size(); ++i) ordering->AddElementToGroup(blocks[i], int(i));
  so.linear_solver_ordering = ordering;
}

inline ceres::Solver::Options solver_options(ceres::LinearSolverType type, int max_iterations) {
  ceres::Solver::Options so;
  so.linear_solver_type = type;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 1;
  // With bounds (bound_gain_skew) Ceres follows every trust-region step with a projected line
  // search that evaluates the Jacobian once more: the fits' cost doubled for bounds that
  // guard against a wild start and are inactive at the solution. Without it the step is
  // still projected onto the box (ParameterBlock::Plus), and a poor one is rejected and the
  // region shrunk.
  so.max_num_line_search_step_size_iterations = 0;
  return so;
}

}  // namespace radar::fit
