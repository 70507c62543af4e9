#include "libradar/base/scene.h"

#include <cmath>
#include <iterator>
#include <string>

#include "libradar/base/errors.h"
#include "libradar/base/option_fields.h"

namespace radar {
namespace {
void require_finite(const Vec3& v, const std::string& field) {
  for (int i = 0; i < 3; ++i) require(std::isfinite(v[i]), field + "[" + std::to_string(i) + "]", v[i], "finite");
}
}  // namespace

void Geometry::validate(const std::string& prefix) const {
  require_finite(tx, prefix + ".tx");
  for (std::size_t k = 0; k < rx.size(); ++k) {
    const std::string name = prefix + ".rx[" + std::to_string(k) + "]";
    require_finite(rx[k], name);
    // Two antennas closer than 1 mm are one antenna written twice: the receiver adds nothing.
    require((rx[k] - tx).norm() > 1e-3, name + " distance to tx", (rx[k] - tx).norm(), "> 0.001 m (coincident antennas)");
    for (std::size_t j = 0; j < k; ++j)
      require((rx[k] - rx[j]).norm() > 1e-3, name + " distance to rx[" + std::to_string(j) + "]",
              (rx[k] - rx[j]).norm(), "> 0.001 m (coincident antennas)");
  }
}

double Scene::mass_kg() const {
  if (projectile_mass_kg > 0) return projectile_mass_kg;
  return kSteelDensity_kgpm3 * 4.0 / 3.0 * M_PI * std::pow(projectile_radius_m, 3);
}

void Scene::validate(std::size_t num_receivers) const {
  require_finite(initial_position_m, "scene.initial_position_m");
  require(initial_position_sigma_m >= 0 && initial_position_sigma_m < 1, "scene.initial_position_sigma_m",
          initial_position_sigma_m, "in [0, 1) m");
  require(std::isfinite(bed_surface_z_m), "scene.bed_surface_z_m", bed_surface_z_m, "finite");
  require(projectile_radius_m >= 0 && projectile_radius_m < 1, "scene.projectile_radius_m", projectile_radius_m, "in [0, 1) m");
  require(projectile_mass_kg != 0 && std::isfinite(projectile_mass_kg), "scene.projectile_mass_kg", projectile_mass_kg,
          "> 0 kg (or negative for the steel-sphere default)");
  require(gravity_mps2 > 0 && gravity_mps2 < 100, "scene.gravity_mps2", gravity_mps2, "in (0, 100) m/s^2");
  require(drag_length_m > 0 && std::isfinite(drag_length_m), "scene.drag_length_m", drag_length_m, "> 0 m");
  require(refractive_index >= 1 && refractive_index <= 2, "scene.refractive_index", refractive_index, "in [1, 2]");
  require(bed_radius_m > 0 && std::isfinite(bed_radius_m), "scene.bed_radius_m", bed_radius_m, "> 0 m");
  require(bed_depth_m > 0 && std::isfinite(bed_depth_m), "scene.bed_depth_m", bed_depth_m, "> 0 m");
  require(bed_refractive_index >= 1 && bed_refractive_index <= 2, "scene.bed_refractive_index", bed_refractive_index, "in [1, 2]");
  choice_index({std::begin(kSceneMotionModels), std::end(kSceneMotionModels)}, motion_model, "scene.motion_model");
  require(plane_azimuth_deg >= -180 && plane_azimuth_deg <= 180, "scene.plane_azimuth_deg", plane_azimuth_deg,
          "in [-180, 180] deg");
  if (bed_index_model != "known" && bed_index_model != "estimate")
    throw ConfigError("scene.bed_index_model = \"" + bed_index_model + "\": must be known or estimate");
  if (num_receivers > 0 && !receiver_constants.empty())
    require(receiver_constants.size() == num_receivers, "scene.receiver_constants count",
            double(receiver_constants.size()), "0 or the number of receivers (" + std::to_string(num_receivers) + ")");
  for (std::size_t k = 0; k < receiver_constants.size(); ++k) {
    if (!receiver_constants[k]) continue;
    const std::string name = "scene.receiver_constants[" + std::to_string(k) + "].";
    const ReceiverConstants& c = *receiver_constants[k];
    // The ranges of the IQ fit (ellipse_fit.h): beyond them the receiver model folds onto itself.
    require(c.gain > 0 && c.gain <= 10, name + "gain", c.gain, "in (0, 10]");
    require(std::abs(c.skew_rad) < M_PI / 4, name + "skew_deg", c.skew_rad * 180 / M_PI, "in (-45, 45) deg");
  }
}

double wavelength_m(double carrier_frequency_hz, const Scene& scene) {
  return kSpeedOfLight_mps / (scene.refractive_index * carrier_frequency_hz);
}

}  // namespace radar
