#pragma once
// The antenna geometry and the scene of a recording (docs/format.md). Lab frame: metres,
// right-handed, z up; the bed is a cylinder around the lab z axis (x = y = 0).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace radar {

// The motion models a scene may declare: the names of `radar process --motion-model` but its
// "scene" (ProcessOptions::Motion; a test checks they parse as those).
inline constexpr const char* kSceneMotionModels[] = {"auto", "vertical", "planar", "free"};

using Vec3 = Eigen::Vector3d;

inline constexpr double kSpeedOfLight_mps = 299792458.0;
inline constexpr double kSteelDensity_kgpm3 = 7800.0;

struct Geometry {
  Vec3 tx = Vec3::Zero();  // transmitter phase centre [m]
  std::vector<Vec3> rx;    // receiver phase centres [m], R >= 1 to read, >= 3 to locate
  std::size_t num_receivers() const { return rx.size(); }
  // Throws ConfigError naming the first bad field (non-finite, coincident antennas), under
  // `name` (a scene's nominal_geometry is validated as such).
  void validate(const std::string& name = "geometry") const;
};

// A receiver's IQ hardware constants (DESIGN.md §3): calibrate once, reuse.
struct ReceiverConstants {
  double gain = 1.0;      // g, (0, 10]
  double skew_rad = 0.0;  // psi, (-pi/4, pi/4)
};

struct Scene {
  Vec3 initial_position_m = Vec3::Zero();  // projectile centre at rest before release [m]
  // 1-sigma of the declared release height [m], >= 0. The default is a height measured with a
  // tape or a ruler against the bed surface (a millimetre). A fall too short to fit takes its
  // impact speed from the declared height, and its sigma from this.
  static constexpr double kDefaultInitialPositionSigma_m = 1e-3;
  double initial_position_sigma_m = kDefaultInitialPositionSigma_m;
  double bed_surface_z_m = 0.0;            // height of the bed surface [m]
  double projectile_radius_m = 0.0;        // [m], >= 0
  double projectile_mass_kg = -1.0;        // [kg], > 0; negative = steel sphere of the radius
  double gravity_mps2 = 9.81;              // [m/s^2], > 0, along -z
  double drag_length_m = 0.15;             // lambda of the drag law [m], > 0
  double refractive_index = 1.0;           // of the air, [1, 2]
  double bed_radius_m = 0.15;              // [m], > 0
  double bed_depth_m = 0.23;               // below the surface [m], > 0
  double bed_refractive_index = 1.0;       // of the beads, [1, 2]; 1 = not modelled
  // What the scene declares of the motion, the processing's default model: "auto" (the data
  // decide), "vertical" (a drop straight down: z alone), "planar" (in the vertical plane
  // through the release point at plane_azimuth_deg: the offset along it and z), "free" (x, y, z).
  std::string motion_model = "auto";  // one of kSceneMotionModels, the names radar process --motion-model takes
  double plane_azimuth_deg = 0.0;  // planar: the plane's horizontal axis, from +x towards +y, [-180, 180]
  // What the scene declares of the receivers: calibrated constants per receiver ([R]; nullopt =
  // estimate that one), or empty (estimate all). Known constants leave the per-run IQ problem a
  // circle fit, far better conditioned on short arcs.
  std::vector<std::optional<ReceiverConstants>> receiver_constants;
  // "known": bed_refractive_index as given; "estimate": the processing estimates it from the
  // receivers' disagreement (bed_refractive_index only the first guess).
  std::string bed_index_model = "known";
  // The vertical model with a constant lateral velocity while moving (from release to stop),
  // estimated: a drop that drifts need not pay the free 3-D model's GDOP on z.
  bool lateral_drift = false;

  double mass_kg() const;                  // the stored mass, or the steel sphere's
  double contact_z_m() const { return bed_surface_z_m + projectile_radius_m; }
  bool models_bed() const { return bed_refractive_index != refractive_index; }
  // ConfigError naming the bad field; num_receivers > 0 also checks receiver_constants' length.
  void validate(std::size_t num_receivers = 0) const;
};

// Wavelength in the air of the scene: c / (n_air f).
double wavelength_m(double carrier_frequency_hz, const Scene& scene);

}  // namespace radar
