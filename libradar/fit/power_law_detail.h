#pragma once
// Private to power_law.cpp and power_law_ceres.cpp: the input checks and the quality block
// every campaign fit shares. Not part of the API.
#include <cstddef>
#include <vector>

#include "libradar/fit/power_law.h"

namespace radar::law_detail {

// Sizes (a ConfigError: the caller built the vectors), then each point's values and the spread
// of x (ProcessingError naming the fit `what`, the point and the value: they come from runs).
// `positive`: x and y must be > 0 (a power law), else finite.
void check_points(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma,
                  std::size_t min_points, bool positive, const char* what);

// Fills q; covariance_scaled when `scale` and chi2 / dof > 1.
void finish_quality(FitQuality& q, std::size_t points, std::size_t params, double chi2, bool scale);

}  // namespace radar::law_detail
