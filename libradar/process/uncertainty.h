#pragma once
// The run's uncertainty beyond the per-sample noise (issue: a small sigma on a wrong number).
// The IQ constants are estimated once per run: their error distorts every receiver's phase
// the same way all run long (iq/phase_sigma.h), a ripple over each turn and a shift of the
// rest phase every absolute path is referred to; the rest phase's own noise shifts every later
// path too, and so does whatever the model leaves unexplained (its misfit beyond the noise). Both are carried, to first order, through each sample's locate (the
// Jacobian's pseudo-inverse) into /trajectory/position_sigma_m, and through the free-fall fit
// (fit/impact_fit's linear response) into the impact speed's sigma.
#include <complex>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/fit/impact_fit.h"
#include "libradar/locate/lateral_drift.h"
#include "libradar/recording/recording.h"

namespace radar {

struct UncertaintyInput {
  std::vector<std::complex<double>> rest_iq;  // each receiver's raw rest point (I + jQ) [V]
  std::size_t rest_samples = 0;               // full-rate samples the rest phase averaged
  double rest_time_s = 0;                     // their middle [s] (where drifting offsets are taken at rest)
  std::vector<double> snr;                    // each receiver's per-sample SNR
  std::vector<double> path_sigma_m;           // each receiver's path noise after the smoothing [m]
  bool z_only = false;                        // the vertical solve: x and y held, not measured
  const LateralDrift* drift = nullptr;        // x and y on this drift line (z_only): its velocity's sigma moves z
  // The carrier's drift rate the paths may still be off by, 1-sigma [1/s] (carrier_rate_sigma,
  // phase/carrier_drift.h), every path by its length times it times the time from carrier_ref_time_s.
  double carrier_sigma_per_s = 0, carrier_ref_time_s = 0;
  std::size_t independent = 1;                // output samples apart the noise is independent
  ImpactFitOptions impact;                    // the impact fit's options (its window and g)
};

// Fills res.iq[k].rest_path_sigma_m, res.trajectory.position_sigma_m, and the impact's
// speed_sigma_fit_mps (the fit's own sigma as it was) and speed_sigma_from_rest_mps, with
// speed_sigma_mps their quadrature sum. info: the geometry and scene processing used.
void add_uncertainty(const RecordingInfo& info, const UncertaintyInput& in, ProcessResult& res);

}  // namespace radar
