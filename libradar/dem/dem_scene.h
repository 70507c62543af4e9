#pragma once
// A DEM scene (docs/dem.md, "Running LIGGGHTS"): the container, the bed's beads, the sphere,
// how it meets the bed, and the run's clock, as `radar dem run SCENE.json` reads them. Every
// field has a default, a unit and a range (fields()); validate() also checks the fields
// against each other, each error naming the field.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "libradar/base/option_fields.h"

namespace radar {

struct DemScene {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  // The container: a cylinder about the z axis, its floor at z = 0.
  double container_radius_m = 0.02;
  double fill_height_m = 0.04;      // the settled bed's depth aimed at (sets the bead count)
  double packing_fraction = 0.6;    // the settled packing expected: beads = phi V_bed / v_bead
  // The beads: three sizes r (1 - p), r, r (1 + p) in equal numbers (p = polydispersity).
  double bead_radius_m = 1.5e-3;
  double polydispersity = 0.1;
  double bead_density_kg_m3 = 92;
  double bead_youngs_modulus_pa = 8e5;
  double poisson_ratio = 0.3;       // both materials'
  double restitution = 0.4;         // normal, every pair
  double friction = 0.5;            // Coulomb, every pair and the walls
  // The sphere, released on the axis.
  double sphere_radius_m = 5e-3;
  double sphere_density_kg_m3 = 7800;
  double sphere_youngs_modulus_pa = 1e8;  // the soft beads dominate the contact (DESIGN.md §6)
  // How it meets the bed: its downward speed at first contact, or the height it falls from
  // (lowest point to the bed's top, at rest): exactly one of them (the other NaN).
  double impact_speed_mps = 1.0;
  double release_height_m = kNaN;
  double gravity_mps2 = 9.81;
  // The clock. timestep_s NaN: a tenth of the smallest bead's Rayleigh time.
  double settle_time_s = 0.25;
  double impact_time_s = 0.05;      // simulated after the sphere is put in
  double output_interval_s = 1e-3;  // the whole bed's dumps
  double trajectory_interval_s = 1e-4;  // the sphere's own
  double timestep_s = kNaN;
  long long seed = 1;               // the engine's random insertion (its seeds derive from it)

  static const std::vector<Field<DemScene>>& fields();
  void validate() const;  // ConfigError naming the field ("scene.fill_height_m = ...")

  // Derived, from valid fields:
  double contact_speed_mps() const;  // the impact speed, or sqrt(2 g h)
  double step_s() const;             // timestep_s, or its default
  std::size_t bead_count() const;    // phi pi R^2 H / the beads' mean volume
  double bead_radius(int k) const { return bead_radius_m * (1 + (k - 1) * polydispersity); }  // k = 0, 1, 2
};

// The Rayleigh time of a bead of radius r [s]: pi r sqrt(rho / G) / (0.1631 nu + 0.8766),
// G = Y / 2 (1 + nu): the time a shear wave crosses it, the bound a DEM step must stay well under.
double rayleigh_time_s(double radius_m, double density_kg_m3, double youngs_modulus_pa, double poisson_ratio);

// The scene file: a JSON object of the fields above (any subset; null for a NaN field).
// DataError naming the source for syntax, an unknown key or a wrong type; then validate().
DemScene parse_dem_scene(const std::string& json_text, const std::string& source);
DemScene load_dem_scene(const std::string& path);
std::string to_json(const DemScene& scene);  // every field, pretty-printed; parses back

}  // namespace radar
