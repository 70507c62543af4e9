#include "libradar/dem/dem_scene.h"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "libradar/base/errors.h"
#include "libradar/base/json_walker.h"
#include "libradar/files/scene_json.h"

namespace radar {

const std::vector<Field<DemScene>>& DemScene::fields() {
  using O = DemScene;
  constexpr auto open_lo = Bounds::OpenLow;
  static const std::vector<Field<O>> f = {
      number("container_radius_m", &O::container_radius_m, 1e-3, 10, "m", "the cylinder's radius"),
      number("fill_height_m", &O::fill_height_m, 1e-3, 10, "m", "the settled bed's depth aimed at"),
      number("packing_fraction", &O::packing_fraction, 0.3, 0.74, "", "the settled packing expected (sets the count)"),
      number("bead_radius_m", &O::bead_radius_m, 1e-5, 0.1, "m", "the beads' middle radius"),
      number("polydispersity", &O::polydispersity, 0, 0.5, "", "the sizes r (1 -+ p) beside r", Bounds::OpenHigh),
      number("bead_density_kg_m3", &O::bead_density_kg_m3, 1, 1e5, "kg/m^3", "the beads' material density"),
      number("bead_youngs_modulus_pa", &O::bead_youngs_modulus_pa, 1e3, 1e12, "Pa", "the beads' Young's modulus"),
      number("poisson_ratio", &O::poisson_ratio, 0, 0.5, "", "both materials' Poisson ratio", Bounds::OpenHigh),
      number("restitution", &O::restitution, 0, 1, "", "normal coefficient of restitution", open_lo),
      number("friction", &O::friction, 0, 10, "", "Coulomb friction coefficient"),
      number("sphere_radius_m", &O::sphere_radius_m, 1e-5, 1, "m", "the sphere's radius"),
      number("sphere_density_kg_m3", &O::sphere_density_kg_m3, 1, 1e5, "kg/m^3", "the sphere's density"),
      number("sphere_youngs_modulus_pa", &O::sphere_youngs_modulus_pa, 1e3, 1e12, "Pa", "the sphere's Young's modulus"),
      number("impact_speed_mps", &O::impact_speed_mps, 0, 100, "m/s", "downward speed at first contact (NaN: release_height_m)",
             Bounds::Closed, true),
      number("release_height_m", &O::release_height_m, 0, 100, "m", "fall height to first contact (NaN: impact_speed_mps)",
             Bounds::Closed, true),
      number("gravity_mps2", &O::gravity_mps2, 0, 100, "m/s^2", "gravity along -z", open_lo),
      number("settle_time_s", &O::settle_time_s, 0, 1e3, "s", "time the poured bed settles", open_lo),
      number("impact_time_s", &O::impact_time_s, 0, 1e3, "s", "time simulated after the sphere is put in", open_lo),
      number("output_interval_s", &O::output_interval_s, 0, 10, "s", "between the bed's dumps", open_lo),
      number("trajectory_interval_s", &O::trajectory_interval_s, 0, 10, "s", "between the sphere's samples", open_lo),
      number("timestep_s", &O::timestep_s, 0, 1e-2, "s", "the engine's step (NaN: Rayleigh time / 10)", open_lo, true),
      number("seed", &O::seed, 1, 1e6, "", "the random insertion's seed")};
  return f;
}

double rayleigh_time_s(double radius_m, double density_kg_m3, double youngs_modulus_pa, double poisson_ratio) {
  const double shear = youngs_modulus_pa / (2 * (1 + poisson_ratio));
  return M_PI * radius_m * std::sqrt(density_kg_m3 / shear) / (0.1631 * poisson_ratio + 0.8766);
}

void DemScene::validate() const {
  validate_fields(*this, fields(), "scene");
  const bool speed = !std::isnan(impact_speed_mps), height = !std::isnan(release_height_m);
  if (speed == height)
    throw ConfigError(speed ? "scene.release_height_m: give impact_speed_mps or release_height_m, not both"
                            : "scene.impact_speed_mps: give impact_speed_mps or release_height_m");
  // The sphere and a largest bead side by side must fit: else it wedges against the wall.
  require(sphere_radius_m + 2 * bead_radius(2) < container_radius_m, "scene.sphere_radius_m", sphere_radius_m,
          fmt::format("below the container's radius less a bead's diameter ({:g} m)", container_radius_m - 2 * bead_radius(2)));
  require(fill_height_m >= 4 * bead_radius(2), "scene.fill_height_m", fill_height_m,
          fmt::format("at least two beads deep ({:g} m)", 4 * bead_radius(2)));
  require(trajectory_interval_s <= output_interval_s, "scene.trajectory_interval_s", trajectory_interval_s,
          fmt::format("at most output_interval_s ({:g} s)", output_interval_s));
  require(output_interval_s <= impact_time_s, "scene.output_interval_s", output_interval_s,
          fmt::format("at most impact_time_s ({:g} s)", impact_time_s));
  const double step = step_s();
  require(step <= trajectory_interval_s, "scene.timestep_s", step,
          fmt::format("at most trajectory_interval_s ({:g} s)", trajectory_interval_s));
  // LIGGGHTS counts steps in an int; a run beyond 2^31 steps is a mistake in a field anyway.
  require((settle_time_s + impact_time_s) / step < 2e9, "scene.timestep_s", step, "at most 2e9 steps for the whole run");
}

double DemScene::contact_speed_mps() const {
  return std::isnan(release_height_m) ? impact_speed_mps : std::sqrt(2 * gravity_mps2 * release_height_m);
}

double DemScene::step_s() const {
  // LIGGGHTS warns above 20 % of the Rayleigh time; a tenth keeps the fastest contact's
  // oscillation some 30 steps long.
  return std::isnan(timestep_s) ? 0.1 * rayleigh_time_s(bead_radius(0), bead_density_kg_m3, bead_youngs_modulus_pa, poisson_ratio)
                                : timestep_s;
}

std::size_t DemScene::bead_count() const {
  double mean_volume = 0;
  for (int k = 0; k < 3; ++k) mean_volume += 4.0 / 3.0 * M_PI * std::pow(bead_radius(k), 3) / 3;
  return std::size_t(std::lround(packing_fraction * M_PI * container_radius_m * container_radius_m * fill_height_m / mean_volume));
}

DemScene parse_dem_scene(const std::string& json_text, const std::string& source) {
  const JsonWalker w(source);
  const nlohmann::json j = w.parse(json_text);
  w.object(j, "");
  DemScene s;
  const auto& fields = DemScene::fields();
  for (const auto& item : j.items()) {
    const Field<DemScene>* f = nullptr;
    for (const auto& c : fields) f = c.key == item.key() ? &c : f;
    if (!f) w.fail(fmt::format("unknown key '{}'", item.key()));
    const double v = f->nan_ok ? w.number_or_null(item.value(), item.key()) : w.number(item.value(), item.key());
    if (f->kind == FieldInfo::Kind::Integer && v != std::floor(v))
      w.fail(fmt::format("key '{}' must be an integer, got {}", item.key(), item.value().dump()));
    f->set(s, v);
  }
  try {
    s.validate();
  } catch (const ConfigError& e) {
    throw DataError(source, e.what());
  }
  return s;
}

DemScene load_dem_scene(const std::string& path) { return parse_dem_scene(read_text_file(path), path); }

std::string to_json(const DemScene& scene) {
  nlohmann::ordered_json j;
  for (const auto& f : DemScene::fields()) {
    const double v = f.get(scene);
    if (std::isnan(v)) j[f.key] = nullptr;
    else if (f.kind == FieldInfo::Kind::Integer) j[f.key] = static_cast<long long>(v);
    else j[f.key] = v;
  }
  return j.dump(2) + "\n";
}

}  // namespace radar
