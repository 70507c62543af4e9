#pragma once
// Batch track: the "accurate" rung of locate. One least-squares fit of a motion model to all
// the paths of a recording (Ceres, batch_track.cpp and batch_track_pass.cpp; this header stays free of Ceres):
//   rest    n <  release:            p = scene.initial_position_m (known, nothing fitted);
//   flight  release <= n < contact:  p = p_r + v_r tau - g z^ tau^2 / 2, tau = (n - release) / fs,
//                                    6 unknowns (2 in vertical mode: z_r, v_rz), and g with
//                                    free_gravity; observed over the whole flight, or over its
//                                    last max_window_s before contact;
//   contact <= n:                    knots every K samples, linear in between, with a smoothness
//                                    prior on their 2nd (white acceleration) or 3rd (white jerk)
//                                    differences; the knot at contact is the parabola's point
//                                    (position continuous), the differences reaching back into
//                                    the parabola make velocity (and acceleration) continuous
//                                    softly.
// The observations are the K-sample means of the paths (or every sample), weighted by each
// receiver's sigma. The normal equations are banded: the cost is linear in the samples.
// Impact speed = |v| where the parabola meets the contact height (the z speed in vertical
// mode), its sigma from the Ceres covariance of the flight parameters.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/scene.h"

namespace radar {

struct BatchTrackOptions {
  bool vertical = false;          // fit z alone, x and y held at the release point
  int knot_spacing = 40;          // K: samples between knots after contact, [2, 100000]; linear
                                  // interpolation errs by h^2 |a| / 8 = 1.5e-7 m at h = K / fs =
                                  // 0.2 ms, |a| = 30 m/s^2 (measured: K = 20 and 40 give the same
                                  // height RMSE, 40 is 3x faster)
  bool average_observations = true;  // fit K-sample means of the paths (the error is bounded in
                                     // batch_track_pass.cpp, < 3e-8 m at K = 40, 200 kHz); false: every
                                     // sample (about K times slower)
  int smoothing_order = 3;        // differences the prior acts on: 2 = white acceleration, 3 = white jerk
  double smoothing_psd = 1e6;     // spectral density of that white process, (0, 1e20]:
                                  // [m^2/s^3] for order 2, [m^2/s^5] for order 3. The default
                                  // (white jerk, sqrt = 1000 m/s^2.5) follows a penetration whose
                                  // acceleration changes by ~30 m/s^2 within ~30 ms
  bool refine_indices = true;     // second pass with release and contact taken from the fitted
                                  // parabola (vertex and contact-height crossing)
  int min_flight_samples = 200;   // shorter flights are not fitted: fall from rest at the
                                  // release point assumed, [2, 1e9] samples
  int max_iterations = 50;        // Levenberg-Marquardt iterations per pass, [1, 1000]
  double max_reduced_chi2 = 25.0; // beyond, the model does not fit the paths: ok = false, [1, 1e12]
  bool covariance = true;         // compute the flight covariance (impact speed sigma)
  bool free_gravity = false;      // g a parameter of the flight (its sigma 4x at the window's end, as the
                                  // impact fit's), else the scene's
  double max_window_s = 0.0;      // the flight observed at most this long before contact, [0, 100] s;
                                  // 0 = all of it. Earlier, the parabola is extrapolated, not fitted
  void validate() const;          // ConfigError naming "batch.<field>"
};

struct BatchTrackInput {
  const double* paths_m = nullptr;   // [samples * R] absolute optical paths, row-major n * R + k
  std::size_t samples = 0;           // N
  std::vector<double> path_sigma_m;  // [R] per-sample path noise of each receiver [m], > 0
  double sample_rate_hz = 0.0;       // fs [Hz], > 0; t = n / fs
  std::size_t release_index = 0;     // first sample of the flight (motion start), < samples
  // Optional per-sample trajectory [samples] (the fast locate): gives the first contact index
  // (first sample whose z <= contact height) and the starting knots. Null: the K-sample means
  // of the paths are located here (Gauss-Newton) for both.
  const Vec3* positions_m = nullptr;
};

struct BatchTrackResult {
  bool ok = false;
  std::string message = "batch track: not run";
  std::size_t release_index = 0;     // flight start used (refined when refine_indices)
  std::size_t contact_index = 0;     // first knot sample (refined when refine_indices); N if none
  bool flight_fitted = false;        // false: flight shorter than min_flight_samples, not fitted
  Vec3 release_position_m = Vec3::Zero();   // p_r at release_index
  Vec3 release_velocity_mps = Vec3::Zero(); // v_r at release_index
  Eigen::Matrix<double, 6, 6> flight_cov = Eigen::Matrix<double, 6, 6>::Zero();  // of (p_r, v_r),
                                     // x y z each; rows of coordinates not fitted are zero
  bool impact_found = false;         // the parabola reaches the contact height in the recording
  double contact_time_s = 0.0;       // where the parabola meets bed_surface_z + radius
  Vec3 impact_velocity_mps = Vec3::Zero();
  double impact_speed_mps = 0.0;     // |v| at contact (|v_z| in vertical mode)
  double impact_speed_sigma_mps = 0.0;  // 1-sigma, inflated by sqrt(flight chi2) when above 1
  std::size_t window_start_index = 0;   // first flight sample observed (release_index without max_window_s)
  double gravity_mps2 = 0.0;            // g of the flight: fitted with free_gravity, else the scene's
  double gravity_sigma_mps2 = 0.0;      // its 1-sigma (0: not fitted), inflated as the speed's
  double reduced_chi2 = 0.0;         // of all per-sample path residuals, dof = N R - flight parameters
  double flight_reduced_chi2 = 0.0;  // of the flight's per-sample path residuals
  int iterations = 0;                // LM iterations, all passes
  int passes = 0;
  std::size_t knots = 0, parameters = 0, residual_blocks = 0;
  std::size_t jacobian_nonzeros = 0; // of the last pass: linear in N for a banded problem
  double solve_time_s = 0.0;         // Ceres solves (all passes)
  double covariance_time_s = 0.0;
  double total_time_s = 0.0;
  std::string brief() const;         // one line
};

// Fits the model to in.paths_m and writes the model's position and velocity at every sample
// (either pointer may be null). Bad options or inputs throw ConfigError; data the model cannot
// fit (no convergence, non-finite paths, chi2 beyond the limit, rank deficiency) return
// ok = false with the reason and finite numbers.
BatchTrackResult batch_track(const Geometry& g, const Scene& scene, const BatchTrackInput& in,
                             const BatchTrackOptions& opt, Vec3* position_m, Vec3* velocity_mps);

// First n >= from with positions[n].z <= scene.contact_z_m(); n if none.
std::size_t first_contact_index(const Vec3* positions, std::size_t n, std::size_t from, const Scene& scene);

}  // namespace radar
