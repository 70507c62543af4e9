#pragma once
// An intruder's trajectory from a CSV written by another tool (a discrete-element simulation,
// another tracker), for the campaign's per-run drag fit next to the radar's own runs.
// The grammar (docs/analysis.md, "Intruder trajectories from CSV"): '#' comment and blank lines
// anywhere; the first other line is the header, fields separated by ',', ';' or tab (detected
// there); each field `name_unit` or `name [unit]` (also `name (unit)`), names case-insensitive,
// units exact. Recognised names: time|t (s, ms); depth|penetration (m, mm; below first contact,
// downward positive); z|height (m, mm; up positive, needs the caller's contact z); x, y (m, mm);
// vz (m/s, mm/s; up positive); v|velocity|speed (m/s, mm/s; downward positive). Other columns
// are ignored (and listed); a recognised name without a unit or with another unit is an error.
// Time must strictly increase. Every bad input is a DataError naming the file, line and column
// (1-based, with the header's text).
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace radar {

struct TrajectoryCsvOptions {
  // Height of the centre at first contact (bed surface + projectile radius, Scene::contact_z_m),
  // [-100, 100] m; NaN = not given, which a file with a z column (and no depth column) needs.
  double contact_z_m = std::numeric_limits<double>::quiet_NaN();
  void validate() const;
};

struct IntruderTrajectory {
  std::string path;
  std::vector<double> time_s;           // strictly increasing, as in the file (ms converted)
  std::vector<double> depth_m;          // below first contact, downward positive; < 0 above it
  std::vector<double> z_m;              // height, when the file had z; else empty
  std::vector<double> x_m, y_m;         // when the file had them; else empty
  std::vector<double> speed_down_mps;   // d depth / dt, from vz (negated) or v; else empty
  std::size_t contact_index = 0;        // first sample with depth >= 0; size() if none
  std::vector<std::string> columns;     // per header column: what it was read as, or "ignored"
  std::size_t size() const { return time_s.size(); }
};

// Reads the whole file (a trajectory is at most some 10^6 rows). At least 2 data rows.
IntruderTrajectory read_trajectory_csv(const std::string& path, const TrajectoryCsvOptions& opt = {});

}  // namespace radar
