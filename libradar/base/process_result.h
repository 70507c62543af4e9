#pragma once
// What `radar process` produces (docs/format.md, "result"): the trajectory, the impact and
// the per-receiver IQ correction, with diagnostics.
#include <string>
#include <utility>
#include <vector>

#include "libradar/base/scene.h"

namespace radar {

// A receiver's DC offsets drifting in time (the oscillator's leakage and the static clutter
// on a real bench): dc(t) = sum_j c_j T_j(tau) beyond the constant offsets, T_j Chebyshev
// (j = 1..degree), tau = 2 (t - t0) / (t1 - t0) - 1 on the span the IQ fit saw, held at its
// ends outside it (extrapolated polynomials run away). degree 0 = constant offsets.
struct DcDrift {
  static constexpr int kMaxDegree = 3;
  int degree = 0;
  double t0_s = 0.0, t1_s = 1.0;
  double i_v[kMaxDegree] = {0, 0, 0}, q_v[kMaxDegree] = {0, 0, 0};  // c_1 .. c_degree [V]
  double i_sigma_v[kMaxDegree] = {0, 0, 0}, q_sigma_v[kMaxDegree] = {0, 0, 0};  // their 1-sigmas (0: not known)
  // T_1 .. T_degree of the drift's Chebyshev basis at time t [s], into T[0 .. degree).
  void basis(double t, double* T) const {
    const double tau = t <= t0_s ? -1.0 : t >= t1_s ? 1.0 : 2 * (t - t0_s) / (t1_s - t0_s) - 1;
    double prev = 1.0, cur = tau;
    for (int j = 0; j < degree; ++j) {
      T[j] = cur;
      const double next = 2 * tau * cur - prev;
      prev = cur, cur = next;
    }
  }
  // The drift beyond the constant offsets at time t [s]: (di, dq) [V].
  void at(double t, double& di, double& dq) const {
    di = dq = 0;
    if (degree == 0) return;
    const double tau = t <= t0_s ? -1.0 : t >= t1_s ? 1.0 : 2 * (t - t0_s) / (t1_s - t0_s) - 1;
    double prev = 1.0, cur = tau;  // T_0, T_1
    for (int j = 0; j < degree; ++j) {
      di += i_v[j] * cur, dq += q_v[j] * cur;
      const double next = 2 * tau * cur - prev;
      prev = cur, cur = next;
    }
  }
};

struct ReceiverCorrection {
  double gain = 1.0;          // Q/I amplitude ratio g
  double skew_rad = 0.0;      // phase imbalance psi
  double dc_i_v = 0.0, dc_q_v = 0.0;  // offsets I0, Q0 [V]
  double amplitude_v = 0.0;   // I amplitude at rest [V]
  double residual_rms_v = 0.0;  // RMS orthogonal distance of the samples to the fitted model [V]
  double arc_turns = 0.0;     // turns the I/Q trace covered (1 = a full circle)
  double gain_sigma = 0, skew_sigma_rad = 0, dc_i_sigma_v = 0, dc_q_sigma_v = 0;  // 1-sigma
  std::string method;         // "geometric", "algebraic", "constants"
  DcDrift dc_drift;           // the offsets' drift in time, chosen by the IQ fit (degree 0 = none)
  // 1-sigma of the rest's absolute path [m] (every path is referred to the rest phase): the
  // constants' sigmas at the rest point and the rest's noise (process/uncertainty); 0 = not computed.
  double rest_path_sigma_m = 0.0;
};

struct ImpactResult {
  bool found = false;            // false: no contact with the bed in the recording
  double speed_mps = 0.0;        // downward speed at first contact
  double speed_sigma_mps = 0.0;  // 1-sigma
  double time_s = 0.0;           // time of first contact
  Vec3 position_m = Vec3::Zero();
  double fit_start_s = 0.0, fit_end_s = 0.0;  // free-fall window used
  std::size_t fit_samples = 0;
  double fit_residual_rms_m = 0.0;
  double fit_end_velocity_mps = 0.0;  // fitted vertical velocity at fit_end_s (up positive)
  std::string method;            // "free-fall fit (g known)", "at rest", ...
  // Added last, so that aggregate initialisers of the fields above still compile.
  double fit_end_velocity_sigma_mps = 0.0;  // 1-sigma of fit_end_velocity_mps (12 or 192 sigma^2/(N T^2), DESIGN.md §3)
  double fitted_gravity_mps2 = 0.0;         // g from the fit with g free (0: g known, not fitted)
  double fitted_gravity_sigma_mps2 = 0.0;   // its 1-sigma
  // Where speed_mps comes from: "fit" (the free fall's parabola, or the batch fit's) or
  // "declared_height" (sqrt(2 g h) of the scene's release height: the fall too short to fit,
  // nothing measured); empty when not found.
  std::string speed_source;
  // The speed's 1-sigma that the declared release height's (scene.initial_position_sigma_m)
  // carries: all of speed_sigma_mps for "declared_height". A fit's speed inherits it too (the
  // trajectory, and so the contact height, are referenced to the declared release point), but
  // its speed_sigma_mps is the fit's alone.
  double speed_sigma_from_height_mps = 0.0;
  // speed_sigma_mps's parts (process/uncertainty), added in quadrature: the fit's own (the
  // residuals' scatter) and the rest phases' (each receiver's rest_path_sigma_m through the
  // trajectory into the fit: one error for the whole run, which no number of samples averages).
  double speed_sigma_fit_mps = 0.0, speed_sigma_from_rest_mps = 0.0;
};

struct MotionSummary {
  bool found = false;
  double start_time_s = 0.0;     // first sample judged moving
  double stop_time_s = 0.0;      // last sample judged moving
  std::size_t rest_samples = 0;  // samples before the motion used as the reference
};

struct Trajectory {
  std::vector<double> time_s;        // [M]
  std::vector<Vec3> position_m;      // [M]
  std::vector<Vec3> velocity_mps;    // [M]
  std::vector<double> path_m;        // [M * R] absolute optical bistatic paths, row-major
  // [M] or empty: each coordinate's 1-sigma, the noise's and the rest phases' (process/uncertainty);
  // NaN for a coordinate held at the declared release point (x, y of the vertical model).
  std::vector<Vec3> position_sigma_m;
  // The heights' systematic errors around the impact (process/uncertainty): the principal
  // components of the patterns each independent source makes at 1 sigma (IQ constants, rest
  // phases, drift line, misfit), enough to hold all but 1e-4 of their variance, each [m] over
  // the output samples [z_error_first, z_error_first + size). A fit of the heights carries
  // each through its own response (fit/drag_fit). Empty: not known.
  std::size_t z_error_first = 0;
  std::vector<std::vector<double>> z_error_modes_m;
  std::size_t size() const { return time_s.size(); }
};

struct ProcessResult {
  std::size_t num_receivers = 0;
  double sample_rate_hz = 0.0;
  Trajectory trajectory;
  std::vector<ReceiverCorrection> iq;
  ImpactResult impact;
  MotionSummary motion;
  double locate_residual_rms_m = 0.0;  // RMS path residual of the position solutions
  std::string motion_model;            // "vertical", "vertical+drift" or "free": what the locate solved for
  double vertical_reduced_chi2 = 0.0;  // of the joint vertical fit (0: not tried)
  double vertical_misfit_m = 0.0;      // its path misfit beyond the noise
  // Relative 1-sigma of the trajectory's depth scale (the joint fit's at the lowest point over
  // the depth there): short I/Q arcs leave gain and skew, and with them the scale, uncertain.
  // 0 when not estimated.
  double depth_scale_sigma = 0.0;
  double gdop_at_rest = 0.0;           // sqrt(trace((H^T H)^-1)) at the initial position
  double crb_z_sigma_m = 0.0;          // Cramer-Rao bound on one sample's height at rest, model used
  double crb_speed_sigma_mps = 0.0;    // bound on the impact speed over the fit window (0: no fit)
  double bed_index = 0.0;              // estimated n_bed / n_air (--estimate-bed-index; 0: not estimated)
  double bed_index_sigma = 0.0;        // its 1-sigma
  bool lateral_drift = false;          // a lateral drift was modelled (the scene's lateral_drift)
  Eigen::Vector2d lateral_drift_mps = Eigen::Vector2d::Zero();        // its velocity (vx, vy) while moving
  Eigen::Vector2d lateral_drift_sigma_mps = Eigen::Vector2d::Zero();  // 1-sigma
  // The carrier's drift fitted on the rests (phase/carrier_drift.h): d eps / dt [1/s] and its
  // 1-sigma when a rest was long enough (else 0), and whether it was taken off the paths.
  double carrier_drift_per_s = 0.0, carrier_drift_sigma_per_s = 0.0;
  bool carrier_drift = false;
  std::string geometry_source = "recording";  // the geometry used: "recording", or where it came from (a file)
  std::vector<std::string> diagnostics;  // warnings, in order
  std::vector<std::pair<std::string, double>> stage_seconds;  // wall time of each stage, in order
};

}  // namespace radar
