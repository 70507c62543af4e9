#pragma once
// FIELDS.h5, the coarse-grained fields of a DEM run (docs/dem.md, "Coarse-grained fields"):
// root attributes format "radar-dem-fields", format_version 1, width_m, cell_rho_m, cell_z_m,
// axis_m [2], particle_density_kg_m3, toolkit_version, command_line, options; datasets time_s
// [T], rho_m [Nr], z_m [Nz], packing_fraction, velocity_z_mps, velocity_rho_mps,
// kinetic_pressure_pa [T, Nz, Nr], bed_particles [T]; with an intruder type, intruder/time_s
// [T], intruder/position_m [T, 3], intruder/velocity_mps [T, 3] (NaN where it is absent) and
// its attribute radius_m (NaN if it never appeared).
// Written frame by frame under a temporary name, renamed on success.
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "libradar/dem/coarse_grain.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"

namespace radar {

inline constexpr const char* kFieldsFormat = "radar-dem-fields";
inline constexpr long long kFieldsFormatVersion = 1;

class FieldsWriter {
 public:
  // DataError if `path` exists and !overwrite (or its directory does not).
  FieldsWriter(const std::string& path, const FieldsSetup& setup, const Provenance& prov, bool overwrite);
  ~FieldsWriter();  // without commit(): the temporary removed, nothing at `path`
  void append(const FieldFrame& frame);
  void commit();    // closes and renames; DataError on failure

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A fields file read whole (the cavity and pressure analyses; tests). DataError naming the
// file and the object for anything else than this layout.
struct FieldsFile {
  double width_m = 0, particle_density_kg_m3 = 0;
  std::vector<double> time_s, rho_m, z_m;
  std::vector<double> packing_fraction, velocity_z_mps, velocity_rho_mps, kinetic_pressure_pa;  // [T, Nz, Nr]
  std::vector<double> intruder_position_m, intruder_velocity_mps;  // [T, 3]; empty without an intruder
  double intruder_radius_m = std::numeric_limits<double>::quiet_NaN();
  std::size_t frames() const { return time_s.size(); }
  std::size_t at(std::size_t t, std::size_t k, std::size_t j) const { return (t * z_m.size() + k) * rho_m.size() + j; }
};
FieldsFile read_fields_file(const std::string& path);

struct FieldsSummary {
  std::size_t frames = 0, files = 0;
  std::size_t bed_particles = 0;  // in the first frame
  FieldsSetup setup;              // the options resolved from the first frame, and the grid
  double seconds = 0;             // wall time of the coarse-graining (reading included)
};

// Every frame of `dumps` (ordered by their first TIMESTEP), coarse-grained into `out`.
// DataError "FILE:LINE: ..." for bad dumps, or for a frame earlier than the one before;
// `progress(frames done, fraction of the files done, the frame's time_s)` after each frame.
using FieldsProgress = std::function<void(std::size_t, double, double)>;
FieldsSummary write_fields(const std::vector<std::string>& dumps, const std::string& out, const FieldsOptions& opt,
                           const DumpReaderOptions& dump_opt, const Provenance& prov, bool overwrite,
                           const FieldsProgress& progress = {});

// Adds (or with overwrite replaces) the group `name` in a fields file, atomically: a copy is
// edited by `fill(group)` and renamed over it, so a crash leaves the old file whole. DataError
// if the group exists and !overwrite, or the file is no fields file.
void add_fields_group(const std::string& path, const std::string& name, bool overwrite,
                      const std::function<void(const h5::Node&)>& fill);

// Options as a JSON object of their fields (provenance): {"key": value, ...}, NaN as null.
template <class O>
nlohmann::json options_json(const O& o) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& f : O::fields()) {
    const double v = f.get(o);
    j[f.key] = std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v);
  }
  return j;
}

}  // namespace radar
