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

// A stage run of the rig: rest at the path's start, then a helix through the field (1.5 turns
// of 5 cm radius rising from 5 to 20 cm in 1 s), logged every millisecond. The target follows
// the log `offset_s` late (the stage's clock runs ahead of the recording's).
inline calib::StagePath rig_stage_path() {
  calib::StagePath s;
  for (double t = 0.05; t <= 1.05 + 1e-9; t += 1e-3) {
    const double u = t - 0.05, a = 1.5 * 2 * M_PI * u;
    s.time_s.push_back(t);
    s.position_m.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), 0.05 + 0.15 * u);
  }
  return s;
}

inline void write_stage_recording(const std::string& path, const calib::StagePath& stage, double offset_s, std::uint64_t seed) {
  SimOptions o = rig_scene(stage.position_m.front(), seed);
  o.sample_type = SampleType::Float32;
  o.duration_s = stage.time_s.back() + 0.05;
  RecordingWriter w(path, sim_recording_info(o), Provenance::current("test: stage run"));
  SignalSynth synth(o);
  const std::size_t N = std::size_t(std::llround(o.duration_s * o.sample_rate_hz)), R = o.geometry.rx.size();
  std::vector<Vec3> pos(4096);
  std::vector<double> iq(pos.size() * R * 2);
  for (std::size_t first = 0; first < N; first += pos.size()) {
    const std::size_t count = std::min(pos.size(), N - first);
    for (std::size_t j = 0; j < count; ++j) pos[j] = stage.at((first + j) / o.sample_rate_hz - offset_s);
    synth.generate(pos.data(), count, iq.data());
    w.append(iq.data(), count);
  }
  w.commit();
}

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
