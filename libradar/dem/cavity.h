#pragma once
// The cavity behind the intruder and its collapse (DESIGN.md §6; docs/dem.md, "Cavity"), from
// a fields file (fields_file.h):
//   - the void profile R(z, t): going out from the axis, where the packing fraction first
//     reaches threshold / 2 (linear between nodes); NaN where the axis itself is not void, or
//     the row is no part of the bed (no node reaches 3/4 threshold: above it, at its floor);
//   - the neck: the row that closes first while the void stays open above and below it (the
//     pinch-off), at frame n: z_c that row, h(t) = R(z_c, t);
//   - h(t) = A (t_c - t)^alpha fitted on the collapse: from h's largest value to the last
//     frame with h >= min_radius_w * w (the kernel fills voids narrower than a few w, which
//     close early), in log space (ln h = ln A + alpha ln(t_c - t), weighted as the
//     profile's error falls as h^-1/2), t_c by a 1-D search over the linear fits (QR), the
//     sigmas of alpha and t_c by the jackknife over the fitted frames.
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/dem/fields_file.h"

namespace radar {

struct CavityOptions {
  double threshold = 0.64;    // phi_RCP: the void's edge is where phi reaches threshold / 2, (0, 1]
  double min_radius_w = 2.0;  // the fit's smallest neck radius, in units of the kernel's w, [0, 100]
  static const std::vector<Field<CavityOptions>>& fields();
  void validate() const;
};

struct CavityResult {
  std::vector<double> profile_m;      // R(z, t) [T, Nz], NaN where no void
  std::vector<double> neck_radius_m;  // h(t) = R(z_c, t) [T]
  double collapse_time_s = 0, collapse_time_sigma_s = 0;  // t_c of the fit
  double collapse_z_m = 0;            // z_c, the neck's height in the dumps' frame (z up)
  double surface_z_m = 0;             // the free surface in the first frame (phi at half its bulk value)
  double collapse_depth_m = 0;        // surface_z_m - collapse_z_m
  double alpha = 0, alpha_sigma = 0;  // the exponent
  double amplitude = 0;               // A [m s^-alpha]
  double threshold = 0;               // the options' phi_RCP
  double fit_start_s = 0, fit_end_s = 0;  // the frames fitted (the window the data chose)
  std::size_t fit_points = 0;
  double residual_rms_m = 0;
  std::size_t closing_frame = 0;      // the first frame in which the neck is shut
};

// The free surface in the first frame: the highest height at which the rows' mean packing
// fraction away from the axis and the wall (rho in [Rmax/4, 3Rmax/4], rho-weighted) falls to
// half the largest row's, linear between rows; NaN if none does.
double free_surface_z(const FieldsFile& fields);

// ProcessingError when there is no void, no pinch-off, fewer than 5 frames to fit, or a neck
// that does not narrow to 2/3 of its widest over them (a void shut at once, or noise's).
CavityResult analyse_cavity(const FieldsFile& fields, const CavityOptions& opt);

// Adds /cavity to the fields file (atomically: a copy edited and renamed over it). DataError
// if /cavity exists and !overwrite.
void write_cavity_group(const std::string& path, const CavityResult& r, const std::string& options_json,
                        bool overwrite);

}  // namespace radar
