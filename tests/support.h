#pragma once
// Shared by the test files: a scratch directory removed at the end of the test, and the
// bundled scene (data-samples/drop_h20cm.json) for the tests of its rig.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/base/memory.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"
#include "libradar/process/pipeline.h"
#include "libradar/sim/score.h"
#include "libradar/sim/simulator.h"

namespace radar::test {

// Pulls (error / reported sigma) of a coverage test: the fraction within k sigmas and the RMS.
struct Pulls {
  std::vector<double> p;
  void add(double x) { p.push_back(x); }
  double within(double k) const {
    return double(std::count_if(p.begin(), p.end(), [k](double x) { return std::abs(x) <= k; })) / double(p.size());
  }
  double rms() const {
    double s = 0;
    for (double x : p) s += x * x;
    return std::sqrt(s / double(p.size()));
  }
};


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

// The bundled scene, data-samples/drop_h20cm.json, as load_sim_scene reads it (read once).
inline SimOptions bundled_sim() {
  static const SimOptions o = load_sim_scene(std::string(RADAR_SOURCE_DIR) + "/data-samples/drop_h20cm.json");
  return o;
}

// The bundled rig's antennas: its transmitter and three receivers.
inline Geometry bundled_geometry() { return bundled_sim().geometry; }

// The bundled rig's transmitter and first `receivers` receivers as the "geometry" object of
// a setup file, {"tx": [x, y, z], "rx": [[x, y, z], ...]}, in shortest round-trip digits.
inline std::string bundled_geometry_json(std::size_t receivers = 3) {
  const Geometry g = bundled_geometry();
  const auto vec = [](const Vec3& v) {
    std::string s = "[";
    for (int i = 0; i < 3; ++i) {
      char buf[32];
      s.append(buf, std::to_chars(buf, buf + sizeof buf, v[i]).ptr).append(i < 2 ? ", " : "]");
    }
    return s;
  };
  std::string rx;
  for (std::size_t k = 0; k < receivers; ++k) rx += (k ? ", " : "") + vec(g.rx.at(k));
  return "{\"tx\": " + vec(g.tx) + ", \"rx\": [" + rx + "]}";
}

// The bundled drop released `height_m` above contact, long enough to stop in the bed.
inline SimOptions sample_scene(double height_m, std::uint64_t seed) {
  SimOptions o = bundled_sim();
  o.scene.initial_position_m.z() = o.scene.contact_z_m() + height_m;
  o.seed = seed;
  o.duration_s = 0.25 + std::sqrt(2 * height_m / o.scene.gravity_mps2);
  return o;
}

// A valid 3-receiver recording description for the recording tests.
inline RecordingInfo make_info(SampleType type, std::size_t chunk = 1000) {
  RecordingInfo info;
  info.sample_rate_hz = 200e3;
  info.carrier_frequency_hz = 10.5e9;
  info.start_time = "2024-05-01T12:00:00Z";
  info.description = "unit test";
  info.sample_type = type;
  info.scale = 1e-4;
  info.chunk_samples = chunk;
  info.geometry.tx = Vec3(0.0, -0.3, 0.6);
  info.geometry.rx = {Vec3(0.3, 0.0, 0.6), Vec3(-0.3, 0.0, 0.6), Vec3(0.0, 0.3, 0.65)};
  info.scene.initial_position_m = Vec3(0.0, 0.0, 0.4);
  info.scene.bed_surface_z_m = 0.05;
  info.scene.projectile_radius_m = 0.005;
  info.scene.bed_refractive_index = 1.03;
  return info;
}

// Edits a valid HDF5 file in place with the raw API, to change it in one precise way.
inline void mutate(const std::string& path, const std::function<void(h5::Node&)>& edit) {
  h5::Node root{h5::Handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose), path, "/"};
  if (!root.handle.valid()) throw std::runtime_error(path + ": cannot open for writing");
  edit(root);
}

inline double z_rmse_m(const Trajectory& tr, const Truth& truth) { return height_rmse_m(tr, truth); }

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

// The ConfigError message of building a T from default options with one change applied:
// for the tests that try every invalid field of a stage constructed from its options.
template <typename T, typename Options, typename Change>
std::string construction_error(Change change) {
  Options o;
  change(o);
  return thrown_message<ConfigError>([&] { T t(o); });
}

}  // namespace radar::test
