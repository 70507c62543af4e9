#pragma once
// Joint IQ and vertical-trajectory fit ("model only what the scene requires"). When the
// sphere falls straight down, every receiver's phase is a known function of one height z(t):
//   phi_k = 2 pi (d_k(x0, y0, z) - d_k(p0)) / lambda + phi0_k,
// so R receivers give 2R observations (I and Q) per instant for one unknown. Fitting the
// raw I/Q of all receivers at once, with z pinned to the release height at rest, determines
// each receiver's gain, skew and offsets from arcs far too short for a per-receiver ellipse.
// The fit's misfit beyond the noise, in path terms, says whether the motion *is* vertical.
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/base/scene.h"
#include "libradar/iq/motion_detect.h"
#include "libradar/base/option_fields.h"

namespace radar {

struct VerticalFitOptions {
  std::size_t max_points = 3000;   // block means of the motion fitted, [50, 10^6]
  int max_iterations = 100;        // LM iterations, [1, 1000]
  int amplitude_degree = 2;        // Chebyshev degree of the amplitude beyond 1/(r_tx r_rx), [0, 8]
  double max_misfit_m = 20e-6;     // path misfit beyond the noise that still counts as vertical, (0, 0.01] m
  // Without the joint fit (the fast path's z-only solve), a reduced chi-square that counts
  // as vertical whatever the misfit, [1, 1e6]. Its noise model (the smoothed paths' white
  // noise) under-predicts what vertical drops leave by a factor 1.4-2.2 at every SNR from 12
  // to 40 dB (docs/processing.md), so at low SNR, where that noise is tens of um, a misfit
  // below 3 x the expected variance is what the model misses, not lateral motion. (The joint
  // fit's own chi-square is 0.96-1.0 on the same drops: its misfit alone decides.)
  double max_reduced_chi2 = 3.0;
  double warn_depth_sigma_m = 1e-4;  // warn when the lowest point is known worse than this, (0, 1] m
  static const std::vector<Field<VerticalFitOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;
};

struct VerticalFitResult {
  bool ok = false;                 // the fit ran
  bool vertical = false;           // ok and the misfit is within max_misfit_m
  std::string message;
  std::vector<ReceiverCorrection> iq;  // refined constants per receiver
  double reduced_chi2 = 0.0;       // residual sum of squares / (noise variance * dof)
  double misfit_m = 0.0;           // RMS path misfit beyond the noise
  double deepest_sigma_m = 0.0;    // 1-sigma of the fitted height at the lowest point: short
                                   // arcs leave the trajectory's scale poorly determined
  std::vector<double> time_s, z_m; // the fitted heights
  bool converged = false;          // Ceres' convergence test met within max_iterations
  std::string convergence;         // why not, for a warning; empty when converged
};

// blocks: block means [nb * R * 2] (RecordingReader layout), noise per receiver from
// detection; start from the per-receiver fits `initial`.
VerticalFitResult fit_vertical(const std::vector<double>& blocks, double block_s, const MotionDetection& det,
                               const Geometry& geom, const Scene& scene, double wavelength_m,
                               const std::vector<ReceiverCorrection>& initial, const VerticalFitOptions& opt);

}  // namespace radar
