#pragma once
// The oscillator's frequency drifting during a run (a real bench's DRO warming up; DESIGN.md §3,
// "What a real bench adds"). Every path is read through the carrier's wavelength: a path d
// measured while the carrier is f (1 + eps(t)) reads d (1 + eps(t)), relative to the rest phase
// it is referred to. Over a drop eps is a ramp, eps = rate (t - t_ref), t_ref the middle of the
// rest phase's window (eps = 0 there). Undeclared it is invisible in the motion (a common change
// of every path, as a small shift of z), but while the sphere rests the true paths are constant:
// each receiver's path then moves as its own length times the one rate. DC offsets that drift,
// a settling bed or a wandering echo move each receiver its own way; the fit's chi-square on
// the receivers' slopes tells them apart. Fitted on the rests before the motion and after it
// (each rest and receiver its own constant), by weighted least squares on samples the
// smoothing leaves independent, each receiver weighted by its own scatter there.
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/base/process_result.h"

namespace radar {

struct CarrierDriftOptions {
  bool model = true;               // fit the rate on the rests, and take it off where it is significant
  double min_significance = 4.0;   // |rate| / sigma that is modelled, [2, 100]
  double max_reduced_chi2 = 3.0;   // the receivers' rest slopes must agree as one rate's, [1, 1e6]
  double rest_margin_s = 0.01;     // kept away from the motion's detected ends, [0, 1] s
  double min_rest_s = 0.02;        // a rest shorter than this is not fitted, [1e-3, 10] s
  // The oscillator's drift rate to expect, 1-sigma (its data sheet's stability over a run):
  // what the sigmas carry where the rests do not measure the rate better, [0, 1e-3] 1/s.
  double stability_per_s = 1e-6;
  static const std::vector<Field<CarrierDriftOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;           // ConfigError naming "carrier_drift.<field>"
};

struct CarrierDrift {
  bool fitted = false;             // a rest long enough was there
  bool applied = false;            // significant and consistent: taken off the paths
  double rate_per_s = 0;           // d eps / dt [1/s] (1e-6 = 1 ppm/s)
  double sigma_per_s = 0;          // its 1-sigma, from the slopes' own scatter
  double reduced_chi2 = 0;         // the receivers' slopes about the one rate
  double ref_time_s = 0;           // eps = 0 here (the rest phase's middle)
  std::size_t samples = 0;         // independent rest samples fitted, over the receivers
  std::string message;             // what was found, for the diagnostics
};

// Fits the rate on tr's paths (R receivers) at rest: from the start to motion.start_time_s and
// from motion.stop_time_s to the end, each less rest_margin_s (motion.found false: the whole
// run). independent: output samples apart the smoothed paths' noise is independent.
CarrierDrift fit_carrier_drift(const Trajectory& tr, std::size_t R, const MotionSummary& motion, double ref_time_s,
                               std::size_t independent, const CarrierDriftOptions& opt);

// The 1-sigma of the rate left in the paths: the fitted rate's sigma where it was taken off;
// else the declared stability, narrowed by what the rests measured (the rate's posterior
// sigma with the stability as the prior: a rest too short to see a drift says nothing more).
double carrier_rate_sigma(const CarrierDrift& d, const CarrierDriftOptions& opt);

// path / (1 + eps(t)) on every output path of tr and on `raw` (unsmoothed paths [n * R] at
// raw_rate_hz from sample raw_first, the batch rung's; may be empty).
void remove_carrier_drift(const CarrierDrift& d, std::size_t R, Trajectory& tr, std::vector<double>& raw,
                          std::size_t raw_first, double raw_rate_hz);

}  // namespace radar
