#pragma once
// The kinetic-pressure length (DESIGN.md §6; docs/dem.md, "Kinetic-pressure length"): p_k
// averaged over a sector of width D about the axis (the rings rho <= D/2, area-weighted), in
// the intruder's co-moving frame z' = z - z_i(t), divided by its largest value per frame,
// decays as exp(-|z'| / xi) ahead of (below) the intruder.
//   - frames used: the intruder present, its centre below the free surface, going down;
//   - the window, chosen by the mean scaled profile: from 2w below its peak ahead of the
//     intruder (the kernel's reach: above that the peak's smoothing bends it) down to where it
//     first falls below `floor`;
//   - per frame, ln(scaled) = c + z' / xi by QR on the window; xi the frames' mean, its sigma
//     the frames' scatter over sqrt(frames) (each frame an independent packing's noise).
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/dem/fields_file.h"

namespace radar {

struct PressureOptions {
  // The sector's width D, (0, 10] m; NaN: the intruder's diameter (FIELDS.h5 intruder/radius_m).
  double sector_width_m = std::numeric_limits<double>::quiet_NaN();
  double floor = 0.05;  // the window ends where the mean scaled profile falls below this, (0, 1)
  static const std::vector<Field<PressureOptions>>& fields();
  void validate() const;
};

struct PressureProfile {
  std::vector<double> z_prime_m;  // [Nz'], z - z_i(t), regular with the grid's step
  std::vector<double> scaled;     // [T, Nz']: NaN outside the grid and in frames not used
  double decay_length_m = 0, decay_length_sigma_m = 0;  // xi
  double fit_from_m = 0, fit_to_m = 0;  // the window in z' (from > to: below the intruder)
  double sector_width_m = 0;
  std::size_t frames_fitted = 0;
  std::vector<double> frame_decay_length_m;  // per frame used (NaN where its fit failed)
};

// ProcessingError without an intruder, with fewer than 3 frames to fit, or no window.
PressureProfile analyse_pressure(const FieldsFile& fields, const PressureOptions& opt);

// Adds /pressure_profile to the fields file (atomically); DataError if it exists and !overwrite.
void write_pressure_group(const std::string& path, const PressureProfile& p, const std::string& options_json,
                          bool overwrite);

}  // namespace radar
