#pragma once
// A calibration rig for the tests: the rig scene's antennas as the truth, drops from five
// release points spread over +-5 cm, from files whose nominal geometry is off by up to 2 cm.
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

namespace radar::test {

// data-samples/rig.json (its files carry the nominal geometry, the signal follows the true
// one) released from `release`.
inline SimOptions rig_scene(const Vec3& release, std::uint64_t seed) {
  SimOptions o = load_sim_scene(std::string(RADAR_SOURCE_DIR) + "/data-samples/rig.json");
  o.scene.initial_position_m = release;
  o.seed = seed;
  return o;
}

inline std::vector<Vec3> rig_points() {
  return {Vec3(0, 0, 0.205), Vec3(0.05, 0.0, 0.19), Vec3(-0.05, 0.01, 0.215), Vec3(0.0, 0.05, 0.2),
          Vec3(0.01, -0.05, 0.21)};
}

inline Geometry rig_truth() { return rig_scene(Vec3(0, 0, 0.2), 1).geometry; }
inline Geometry rig_nominal() { return *rig_scene(Vec3(0, 0, 0.2), 1).nominal_geometry; }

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

}  // namespace radar::test
