#pragma once
// Statistics of a fit's residuals shared by the fits of several stages (the impact, the drag
// law, the lateral drift).
#include <Eigen/Core>

namespace radar {

// The factor by which correlated residuals e (in time order) inflate a fit's variance: 1 + 2
// sum of their autocorrelations while positive. 1 for white residuals.
double correlation_inflation(const Eigen::VectorXd& e);

}  // namespace radar
