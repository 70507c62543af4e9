#pragma once
// The seed study's drag law fitted to one run's penetration (docs/analysis.md, DESIGN.md §1):
//   m dv/dt = m g - gamma v^2 - kappa lam (1 - exp(-z/lam)),   dz/dt = v,
// z the depth below first contact (down positive), v the downward speed. The law is
// integrated by fixed-step RK4 inside the cost, so that Ceres differentiates through it, from
// the impact until the sphere stops; it then rests at z_max (as the simulator's sphere does).
// The impact speed and time start from the free-fall fit's and are refined jointly: the last
// centimetres of free fall before contact, fitted with the same model, pin them, and the
// free-fall fit's speed is a prior of its sigma (the whole fall knows it better).
#include <string>
#include <vector>

namespace radar {

struct DragFitOptions {
  double max_step_s = 50e-6;     // RK4 step [s], [1e-6, 1e-3]: 1e-11 m of truncation error on a 0.3 s penetration
  double pre_contact_s = 0.01;   // free fall before contact fitted too [s], [0, 0.1]
  double post_stop_s = 0.02;     // rest after the deepest point fitted [s], [0, 1]
  bool refine_impact = true;     // fit the impact speed and time too (false: held at the input's)
  double min_depth_m = 2e-3;     // a run that goes no deeper has no penetration to fit, (0, 1] m
  std::size_t min_points = 20;   // fewer points in the penetration: too short to fit, [5, 10^6]
  int max_iterations = 200;      // LM iterations, [1, 1000]
  // The depths' noise, taken out of their sigmas before these are counted as common to the
  // run, is their scatter at rest from this long after the deepest point (the smoothing's
  // 2 ms settled) to the end [s], [0, 1]; with fewer points there than min_rest_points
  // ([2, 10^6]) the sigmas are counted whole.
  double rest_settle_s = 2e-3;
  std::size_t min_rest_points = 20;
  // A fit leaving more than this RMS is no fit of this run (a wrong impact time, a run that is
  // not a penetration under this law): refused, (0, 0.1] m.
  double max_residual_rms_m = 0.5e-3;
  void validate() const;         // ConfigError naming the field
};

// One run's penetration, from a result file or a CSV trajectory.
struct PenetrationData {
  std::string source;            // what it came from, for messages
  std::vector<double> time_s;    // [n], increasing
  std::vector<double> depth_m;   // [n] below first contact, down positive (negative above it)
  double impact_time_s = 0, impact_speed_mps = 0;  // the start values (free-fall fit)
  // The free-fall fit's 1-sigma of impact_speed_mps (the rest phases' part included): a prior
  // on the refined speed; 0 = none (the speed refined on the window alone).
  double impact_speed_sigma_mps = 0;
  double mass_kg = 0, gravity_mps2 = 9.81, drag_length_m = 0.15;
  // Relative 1-sigma of the depths' scale, a systematic error common to every point (short
  // I/Q arcs): propagated into the fit's covariance. 0 = none known.
  double depth_scale_sigma = 0;
  // Each depth's 1-sigma [n] (/trajectory/position_sigma_m's z: the rest phases' and the IQ
  // constants' errors, which stay all run long, with the noise), or empty: less the noise
  // (DragFitOptions::rest_settle_s), propagated into the covariance as one error of that size
  // along the whole window, in every mode.
  std::vector<double> depth_sigma_m;
  // The depths' systematic errors (/trajectory/z_error_modes_m): patterns [m] at 1 sigma, one
  // per independent unknown, over the samples [depth_error_first, + size) of time_s, or none.
  // Each is carried through the fit by its own response (an error that ripples with the
  // phase moves kappa more than one of its envelope's size and one sign); depth_sigma_m's
  // variance beyond them and the noise is carried as before. With them the depth scale's
  // sigma is not added: it is the IQ constants' error they hold.
  std::size_t depth_error_first = 0;
  std::vector<std::vector<double>> depth_error_modes_m;
};

struct DragFitResult {
  bool ok = false;
  std::string message;
  double gamma_kg_per_m = 0, gamma_sigma = 0;
  double kappa_n_per_m = 0, kappa_sigma = 0;
  double z_max_m = 0, z_max_sigma_m = 0;
  double stop_time_s = -1, stop_time_sigma_s = 0;  // -1: still moving at the end of the data
  double impact_speed_mps = 0, impact_speed_sigma_mps = 0, impact_time_s = 0, impact_time_sigma_s = 0;
  double residual_rms_m = 0;
  bool accelerating_phase = false;  // gravity above the drag at contact (m g > gamma v0^2): it first speeds up
  std::size_t points = 0;
  // The fitted model at the data's times (the fitted window), for the figures.
  std::vector<double> time_s, depth_m, model_depth_m, model_speed_mps;
};

// ProcessingError naming data.source when the run has no penetration or is too short.
DragFitResult fit_drag(const PenetrationData& data, const DragFitOptions& opt);

}  // namespace radar
