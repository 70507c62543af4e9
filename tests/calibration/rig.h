#pragma once
// A calibration rig for the tests: the bundled drop's antennas as the truth, drops from five
// release points spread over +-5 cm, and a nominal geometry off by up to 2 cm.
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "libradar/simulator.h"
#include "tests/support.h"

namespace radar::test {

inline SimOptions rig_scene(const Vec3& release, std::uint64_t seed) {
  SimOptions o = load_sim_scene(std::string(RADAR_SOURCE_DIR) + "/data-samples/drop_h20cm.json");
  o.scene.initial_position_m = release;
  o.seed = seed;
  o.sample_type = SampleType::Int16;
  o.release_time_s = 0.03;
  o.duration_s = o.release_time_s + std::sqrt(2 * (release.z() - o.scene.contact_z_m()) / o.scene.gravity_mps2) + 0.02;
  return o;
}

inline std::vector<Vec3> rig_points() {
  return {Vec3(0, 0, 0.205), Vec3(0.05, 0.0, 0.19), Vec3(-0.05, 0.01, 0.215), Vec3(0.0, 0.05, 0.2),
          Vec3(0.01, -0.05, 0.21)};
}

// Nominal = truth + these offsets [m]: tape-measure errors of a few mm to 2 cm.
inline Geometry rig_nominal(const Geometry& truth) {
  Geometry g = truth;
  g.tx += Vec3(0.012, -0.008, 0.015);
  g.rx[0] += Vec3(-0.02, 0.006, -0.004);
  g.rx[1] += Vec3(0.009, 0.018, -0.012);
  g.rx[2] += Vec3(-0.005, -0.015, 0.02);
  return g;
}

}  // namespace radar::test

namespace radar::test {

// What processing needs of a geometry: each receiver's path change along a vertical drop from
// its own release point. The worst error of `g` against `truth` over drops across the field
// (+-5 cm, from 0.205 m down to the bed).
inline double worst_drop_path_error_m(const Geometry& g, const Geometry& truth) {
  double worst = 0;
  for (double x = -0.05; x <= 0.051; x += 0.025)
    for (double y = -0.05; y <= 0.051; y += 0.025)
      for (double z = 0.0; z <= 0.21; z += 0.025)
        for (std::size_t k = 0; k < truth.rx.size(); ++k) {
          const Vec3 p(x, y, z), p0(x, y, 0.205);
          auto change = [&](const Geometry& G) {
            return (p - G.tx).norm() + (p - G.rx[k]).norm() - (p0 - G.tx).norm() - (p0 - G.rx[k]).norm();
          };
          worst = std::max(worst, std::abs(change(g) - change(truth)));
        }
  return worst;
}

}  // namespace radar::test
