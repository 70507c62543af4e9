#pragma once
// Calibration sets from one rig scene (docs/scene.md, "Calibration sets"): the same rig
// dropped from several release points, recordings carrying a nominal geometry while the
// signal follows the true one. What `radar sim --release-point / --nominal-offset` apply.
#include <cstdint>
#include <optional>
#include <string>

#include "libradar/sim/simulator.h"

namespace radar {

struct SimRigOptions {
  // Replaces scene.initial_position_m [m]: finite, inside the bed radius, above first contact
  // (surface + projectile radius), and low enough to reach the bed within the scene's
  // duration_s, which stays as it is (the set's files then have one length). The sphere
  // need not stop: calibration uses the free fall.
  std::optional<Vec3> release_point_m;
  // Sigma [m] of independent Gaussian offsets added to each antenna coordinate of the true
  // geometry to make the nominal one the file carries; [0, 0.1]. Excludes a scene's
  // nominal_geometry. nullopt = the scene's (or the true) geometry.
  std::optional<double> nominal_offset_sigma_m;
  std::uint64_t nominal_seed = 1;  // of the offsets (std::mt19937_64), independent of the noise seed

  // ConfigError naming the option (--release-point, --nominal-offset) for values wrong for `opt`.
  void validate(const SimOptions& opt) const;
};

// Applies `rig` to `opt` (both validated before, `opt` after: ConfigError) and says in
// opt.description what was perturbed with which seed, so the file records it in plain words.
void apply_sim_rig(const SimRigOptions& rig, SimOptions& opt);

// `g` with N(0, sigma^2) added to each coordinate in the order tx x, y, z, rx[0] x, y, z, ...:
// the offsets depend on the seed alone, to the last bits of libm (Box-Muller on
// std::mt19937_64, whose output the standard fixes; std::normal_distribution's algorithm is
// each standard library's own choice).
Geometry perturb_geometry(const Geometry& g, double sigma_m, std::uint64_t seed);

// "X,Y,Z": three finite numbers separated by commas; ConfigError naming `field` otherwise.
Vec3 parse_point(const std::string& text, const std::string& field);

}  // namespace radar
