#pragma once
// Shared by the test files: a scratch directory removed at the end of the test.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>

#include "libradar/process_result.h"
#include "libradar/recording.h"
#include "libradar/simulator.h"

namespace radar::test {

struct TempDir {
  std::filesystem::path dir;
  explicit TempDir(const std::string& tag = "radar-test") {
    static int counter = 0;
    dir = std::filesystem::temp_directory_path() /
          (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  std::string file(const std::string& name) const { return (dir / name).string(); }
};

// The bundled drop (data-samples/drop_h20cm.json) released `height_m` above contact, long
// enough to stop in the bed.
inline SimOptions sample_scene(double height_m, std::uint64_t seed) {
  SimOptions o = load_sim_scene(std::string(RADAR_SOURCE_DIR) + "/data-samples/drop_h20cm.json");
  o.scene.initial_position_m.z() = o.scene.contact_z_m() + height_m;
  o.seed = seed;
  o.duration_s = 0.25 + std::sqrt(2 * height_m / o.scene.gravity_mps2);
  return o;
}

// RMS height error over the motion (release to stop) against the truth, the trajectory
// interpolated linearly between its output samples: the interpolation adds at most
// a dt^2 / 8 (0.4 um at dt = 0.1 ms and the bed's ~300 m/s^2), far below the errors tested.
inline double z_rmse_m(const Trajectory& tr, const Truth& truth) {
  double s2 = 0;
  std::size_t n = 0, j = 0;
  for (std::size_t i = 0; i < truth.time_s.size(); ++i) {
    const double t = truth.time_s[i];
    if (t < truth.release_time_s || (truth.stop_time_s >= 0 && t > truth.stop_time_s)) continue;
    while (j + 2 < tr.size() && tr.time_s[j + 1] <= t) ++j;
    const double w = (t - tr.time_s[j]) / (tr.time_s[j + 1] - tr.time_s[j]);
    const double z = (1 - w) * tr.position_m[j].z() + w * tr.position_m[j + 1].z();
    s2 += std::pow(z - truth.position_m[i].z(), 2);
    ++n;
  }
  return std::sqrt(s2 / double(n));
}

// The message of the E that f throws, or a text that no expected message contains.
template <typename E>
std::string thrown_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(nothing of the expected type thrown)";
}

}  // namespace radar::test
