#include "libradar/base/residuals.h"

namespace radar {

// Residuals left by slow systematic errors (IQ mismatch repeats every turn) are correlated
// beyond the smoothing window: the variance of a mean grows by 1 + 2 sum rho_k (summed
// while the autocorrelation stays positive), so the sigma stays honest.
double correlation_inflation(const Eigen::VectorXd& e) {
  const double c0 = e.squaredNorm();
  if (!(c0 > 0)) return 1.0;
  double f = 1.0;
  for (Eigen::Index lag = 1; lag < e.size() / 4; ++lag) {
    const double rho = e.head(e.size() - lag).dot(e.tail(e.size() - lag)) / c0;
    if (rho <= 0) break;
    f += 2 * rho;
  }
  return f;
}

}  // namespace radar
