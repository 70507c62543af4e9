#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <functional>

#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"
#include "libradar/recording/setup.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;
using Catch::Contains;
using Catch::StartsWith;

namespace {

// Every field away from its default: a round trip that drops one cannot pass.
Setup lab_setup() {
  Setup s;
  s.sample_rate_hz = 123456.75;
  s.carrier_frequency_hz = 24.125e9;
  s.sample_type = SampleType::Int16;
  s.description = "bench 2, \"old\" horn";
  s.geometry = test::bundled_geometry();
  s.scene = test::bundled_sim().scene;
  s.scene.bed_refractive_index = 1.03;
  s.scene.motion_model = "planar";
  s.scene.plane_azimuth_deg = 30;
  s.scene.bed_index_model = "estimate";
  s.scene.lateral_drift = true;
  s.scene.receiver_constants = {ReceiverConstants{1.25, 0.0}, std::nullopt, ReceiverConstants{0.875, 0.0}};
  return s;
}

std::string config_error(const Setup& s, const std::string& prefix = "setup.") {
  return test::thrown_message<ConfigError>([&] { s.validate(prefix); });
}

std::string data_error(const std::string& text, SimulationKeys keys = SimulationKeys::Refused) {
  return test::thrown_message<DataError>([&] { parse_setup(text, "lab.json", keys); });
}

const std::string kGeometry = R"("geometry": {"tx": [0, 0, 1], "rx": [[1, 0, 1]]})";

}  // namespace

TEST_CASE("Setup: the defaults are valid once there is an antenna, and are the simulator's") {
  Setup s;
  CHECK(s.sample_rate_hz == 200e3);
  CHECK(s.carrier_frequency_hz == 10e9);
  CHECK(s.sample_type == SampleType::Float32);
  CHECK(s.description.empty());
  // No antenna has a default position: a set-up without one describes no rig.
  CHECK_THAT(config_error(s), StartsWith("geometry.rx count = 0"));
  s.geometry = test::bundled_geometry();
  CHECK_NOTHROW(s.validate());
  CHECK_NOTHROW(lab_setup().validate());
  // A scene file that sets none of the set-up's keys simulates the default set-up.
  const SimOptions sim;
  CHECK(to_setup_json(sim) == to_setup_json(Setup{}));
}

TEST_CASE("Setup: validate() names each bad field") {
  struct Case {
    std::function<void(Setup&)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](Setup& s) { s.sample_rate_hz = 0; }, "setup.sample_rate_hz = 0"},
      {[](Setup& s) { s.sample_rate_hz = NAN; }, "setup.sample_rate_hz = nan"},
      {[](Setup& s) { s.carrier_frequency_hz = -1; }, "setup.carrier_frequency_hz = -1"},
      {[](Setup& s) { s.carrier_frequency_hz = INFINITY; }, "setup.carrier_frequency_hz = inf"},
      {[](Setup& s) { s.geometry.rx.clear(), s.scene.receiver_constants.clear(); }, "geometry.rx count = 0"},
      {[](Setup& s) { s.geometry.rx[1] = s.geometry.rx[0]; }, "geometry.rx[1]"},
      {[](Setup& s) { s.geometry.tx.y() = NAN; }, "geometry.tx[1] = nan"},
      {[](Setup& s) { s.scene.gravity_mps2 = 0; }, "scene.gravity_mps2 = 0"},
      {[](Setup& s) { s.scene.bed_refractive_index = 0.9; }, "scene.bed_refractive_index = 0.9"},
      {[](Setup& s) { s.scene.motion_model = "sideways"; }, "scene.motion_model"},
      {[](Setup& s) { s.scene.receiver_constants.pop_back(); }, "scene.receiver_constants count = 2"},
      {[](Setup& s) { s.scene.receiver_constants[2]->gain = 0; }, "scene.receiver_constants[2].gain"},
  };
  for (const Case& c : cases) {
    Setup s = lab_setup();
    c.edit(s);
    const std::string msg = config_error(s);
    INFO(msg);
    CHECK_THAT(msg, StartsWith(c.message));
  }
  // The rates under the name of what holds the set-up: a recording's attributes, a card's config.
  Setup s = lab_setup();
  s.sample_rate_hz = -5;
  CHECK_THAT(config_error(s, ""), StartsWith("sample_rate_hz = -5: must be > 0 Hz"));
  CHECK_THAT(config_error(s, "comedi.setup."), StartsWith("comedi.setup.sample_rate_hz = -5"));
  // No upper bound: a recording at any rate is readable; the simulator caps its own.
  s.sample_rate_hz = 1e9;
  CHECK_NOTHROW(s.validate());
  SimOptions sim = test::bundled_sim();
  sim.sample_rate_hz = 1e9;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { sim.validate(); }), StartsWith("sim.sample_rate_hz = 1000000000: must be in (0, 1e7] Hz"));
}

TEST_CASE("Setup: parse_setup(to_setup_json(s)) reproduces s") {
  const Setup s = lab_setup();
  const std::string once = to_setup_json(s);
  const Setup back = parse_setup(once, "written");
  CHECK(to_setup_json(back) == once);  // every field, shortest round-trip doubles
  CHECK(back.sample_rate_hz == s.sample_rate_hz);
  CHECK(back.carrier_frequency_hz == s.carrier_frequency_hz);
  CHECK(back.sample_type == SampleType::Int16);
  CHECK(back.description == s.description);
  CHECK(back.geometry.rx == s.geometry.rx);
  CHECK(back.scene.initial_position_m == s.scene.initial_position_m);
  CHECK(back.scene.lateral_drift);
  REQUIRE(back.scene.receiver_constants.size() == 3);
  CHECK_FALSE(back.scene.receiver_constants[1]);
  CHECK(back.scene.receiver_constants[2]->gain == 0.875);
  // Through a file, as the tools read one.
  test::TempDir tmp("setup");
  std::ofstream(tmp.file("lab.json")) << once;
  CHECK(to_setup_json(load_setup(tmp.file("lab.json"))) == once);
  CHECK_THAT(test::thrown_message<DataError>([] { load_setup("/nonexistent/lab.json"); }),
             StartsWith("/nonexistent/lab.json: cannot open"));
}

TEST_CASE("Setup: a set-up file refuses the simulator's keys, a hello or a card's config ignores them") {
  const std::string with_snr = "{" + kGeometry + R"(, "snr_db": 12, "drag": {"gamma": "not read"}})";
  CHECK_THAT(data_error(with_snr), StartsWith("lab.json: unknown key 'drag': a scene file's simulation key"));
  const Setup ignored = parse_setup(with_snr, "hello", SimulationKeys::Ignored);
  CHECK(to_setup_json(ignored) == to_setup_json(parse_setup("{" + kGeometry + "}", "plain")));
  // Keys that are nobody's are errors either way, at any level, naming the key path.
  for (SimulationKeys keys : {SimulationKeys::Refused, SimulationKeys::Ignored}) {
    CHECK(data_error("{" + kGeometry + R"(, "snr": 3})", keys) == "lab.json: unknown key 'snr'");
    CHECK(data_error("{" + kGeometry + R"(, "scene": {"bed_radus_m": 0.2}})", keys) ==
          "lab.json: unknown key 'scene.bed_radus_m'");
    CHECK_THAT(data_error("{" + kGeometry + R"(, "scene": {"gravity_mps2": "9.81"}})", keys),
               Contains("key 'scene.gravity_mps2' must be a number, got string"));
    CHECK_THAT(data_error("{" + kGeometry + R"(, "sample_type": "int32"})", keys), Contains("key 'sample_type' must be"));
    CHECK_THAT(data_error(R"({"scene": {}})", keys), Contains("missing key 'geometry'"));
    CHECK_THAT(data_error(R"({"geometry": {"tx": [0, 0], "rx": []}})", keys), Contains("key 'geometry.tx'"));
    CHECK_THAT(data_error("[1]", keys), Contains("the document must be a JSON object"));
    CHECK_THAT(data_error("{" + kGeometry, keys), Contains("JSON syntax error at byte"));
  }
  // The bundled scene file is a set-up and a simulation: its set-up is the simulator's.
  const std::string scene_file = std::string(RADAR_SOURCE_DIR) + "/data-samples/drop_h20cm.json";
  CHECK_THAT(test::thrown_message<DataError>([&] { load_setup(scene_file); }), Contains("a scene file's simulation key"));
  CHECK(to_setup_json(load_setup(scene_file, SimulationKeys::Ignored)) == to_setup_json(test::bundled_sim()));
}

TEST_CASE("Setup: parse_sim_scene(to_scene_json(opt)) still reproduces opt, the set-up included") {
  SimOptions o = test::bundled_sim();
  static_cast<Setup&>(o) = lab_setup();
  o.seed = 0xfedcba9876543210ULL;
  o.snr_db = 21.5;
  o.nominal_geometry = o.geometry;
  o.nominal_geometry->tx.x() += 0.004;
  const std::string once = to_scene_json(o);
  const SimOptions r = parse_sim_scene(once, "effective");
  CHECK(to_scene_json(r) == once);
  CHECK(to_setup_json(r) == to_setup_json(lab_setup()));
  CHECK(r.seed == o.seed);
  CHECK(r.nominal_geometry->tx == o.nominal_geometry->tx);
  // The set-up of a scene is what a set-up parser reads of it.
  CHECK(to_setup_json(parse_setup(once, "scene", SimulationKeys::Ignored)) == to_setup_json(lab_setup()));
}

TEST_CASE("Setup: a recording's info is its set-up plus the run's") {
  const Setup s = lab_setup();
  RecordingInfo info(s);
  CHECK(to_setup_json(info) == to_setup_json(s));
  CHECK(info.num_samples == 0);
  info.scale = 1e-4;
  CHECK_NOTHROW(info.validate());
  info.carrier_frequency_hz = 0;  // a recording names its attributes without a prefix
  CHECK_THAT(test::thrown_message<ConfigError>([&] { info.validate(); }), StartsWith("carrier_frequency_hz = 0"));
  // A simulated recording carries the simulated set-up, but the antennas the lab believes.
  SimOptions o = test::bundled_sim();
  static_cast<Setup&>(o) = s;
  o.nominal_geometry = o.geometry;
  o.nominal_geometry->rx[0].z() += 0.01;
  const RecordingInfo sim = sim_recording_info(o);
  CHECK(sim.geometry.rx == o.nominal_geometry->rx);
  Setup expected = s;
  expected.geometry = *o.nominal_geometry;
  CHECK(to_setup_json(sim) == to_setup_json(expected));
}
