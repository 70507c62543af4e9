#pragma once
// Campaign laws (issue 6): how a run's outcome depends on its fall height or impact speed.
//   - power law y = A x^b (z_max against h or H = h + z_max; the 1/3 and 1/2 laws): a straight
//     line in log space, ln y = ln A + b ln x, weighted by sigma(ln y) = sigma_y / y, by QR;
//   - a fixed exponent b0 tested against the data: chi-square with b held, and the z-score;
//   - gamma against the impact speed, falling and saturating: g_inf + (g_0 - g_inf) exp(-v/v_c),
//     by Levenberg-Marquardt (Ceres, power_law_ceres.cpp) from a variable-projection start;
//   - kappa against the impact speed, weakly dependent: a weighted straight line, by QR.
// Every fit reports chi-square and, when its reduced value exceeds 1 (the sigmas given were too
// small, or the law does not hold exactly), covariances scaled by it, with a flag that says so.
// Data the fit cannot use (too few points, non-positive values, no spread in x) throw
// ProcessingError naming the point and value; inconsistent input sizes are a ConfigError.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace radar {

// Shared by all the fits: the quality block of a result.
struct FitQuality {
  std::size_t points = 0;        // points used
  double chi2 = 0.0;             // sum of squared normalised residuals
  std::size_t dof = 0;           // points - parameters
  double reduced_chi2 = 0.0;     // chi2 / dof
  bool covariance_scaled = false;  // the covariance was multiplied by reduced_chi2 (> 1)
};

// Weighted linear least squares, minimising sum ((y - X p) / sigma)^2 by column-pivoted QR of
// the weighted design (never the normal equations). `covariance` is (R^T R)^-1, unscaled.
// ProcessingError when the design is rank deficient (`what` names the fit in the message).
struct WeightedLsq {
  Eigen::VectorXd params;
  Eigen::MatrixXd covariance;
  double chi2 = 0.0;
};
WeightedLsq solve_weighted_lsq(const Eigen::MatrixXd& design, const Eigen::VectorXd& y, const Eigen::VectorXd& sigma,
                               const std::string& what);

// The linear fits' one choice (a bool: nothing to range-check, hence no validate()).
struct LinearLawOptions {
  bool scale_covariance = true;  // multiply the covariance by reduced chi2 when it exceeds 1
};

struct PowerLawFit {
  double A = 0.0, b = 0.0;               // y = A x^b
  double sigma_A = 0.0, sigma_b = 0.0;   // 1-sigma, from `covariance`
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();      // of (A, b), first order in A
  Eigen::Matrix2d log_covariance = Eigen::Matrix2d::Zero();  // of (ln A, b), exact for the line
  FitQuality quality;
};

// x, y > 0, sigma_y > 0 (same sizes, >= 3 points, at least two distinct x).
PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y,
                          const std::vector<double>& sigma_y, const LinearLawOptions& opt = {});

struct ExponentTest {
  double b0 = 0.0;        // the exponent tested (1/3, 1/2, ...)
  double A = 0.0;         // the best prefactor with b = b0
  double chi2 = 0.0;      // of that fit, dof = points - 1
  std::size_t dof = 0;
  double reduced_chi2 = 0.0;
  double z_score = 0.0;   // (b - b0) / sigma_b of the free fit (its covariance, scaled if it was)
};

// The same points as `fit` came from; the free fit supplies b and sigma_b.
ExponentTest test_exponent(const std::vector<double>& x, const std::vector<double>& y,
                           const std::vector<double>& sigma_y, const PowerLawFit& fit, double b0);

struct LineFit {
  double intercept = 0.0, slope = 0.0;               // y = intercept + slope x
  double sigma_intercept = 0.0, sigma_slope = 0.0;
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // of (intercept, slope)
  FitQuality quality;
};

// kappa(v) = k0 + k1 v: sigma_y > 0, >= 3 points, at least two distinct x.
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma_y,
                 const LinearLawOptions& opt = {});

struct SaturatingFitOptions {
  double min_scale_mps = 0.05;  // v_c searched within [min, max]: (0, max_scale_mps) m/s
  double max_scale_mps = 50.0;  // (min_scale_mps, 1e4] m/s
  int start_grid = 60;          // log-spaced v_c tried for the start (linear in the rest), [4, 10000]
  int max_iterations = 200;     // LM iterations, [1, 10000]
  bool scale_covariance = true; // as LinearLawOptions
  void validate() const;
};

// gamma(v) = g_inf + (g_0 - g_inf) exp(-v / v_c).
struct SaturatingFit {
  double g_inf = 0.0, g_0 = 0.0, v_c_mps = 0.0;
  double sigma_g_inf = 0.0, sigma_g_0 = 0.0, sigma_v_c_mps = 0.0;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of (g_inf, g_0, v_c)
  FitQuality quality;
  bool at_bound = false;  // v_c ended at a search bound: the data show no saturation scale
                          // inside it, and the sigmas mean little
  int iterations = 0;
  std::string message;    // the solver's termination, and the bound when at_bound
};

// >= 4 points (3 parameters and one degree of freedom), sigma > 0, at least 3 distinct speeds.
SaturatingFit fit_saturating(const std::vector<double>& speed_mps, const std::vector<double>& y,
                             const std::vector<double>& sigma_y, const SaturatingFitOptions& opt = {});

}  // namespace radar
