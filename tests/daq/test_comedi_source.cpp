#include <catch2/catch.hpp>

#include <fstream>
#include <functional>

#include "daq/comedi_source.h"
#include "libradar/base/errors.h"
#include "tests/support.h"

using namespace radar;
using namespace radar::daq;

namespace {

// Three receivers on the bundled rig's antennas.
const std::string kConfig = R"({
  "subdevice": 0, "channels": [[0, 1], [2, 3], [4, 5]], "range_v": [-5, 5], "aref": "diff",
  "sample_rate_hz": 100000, "block_samples": 1000, "buffer_bytes": 1048576,
  "setup": {"carrier_frequency_hz": 2.4e10, "description": "bench",
            "geometry": )" + test::bundled_geometry_json() + R"(,
            "scene": {"projectile_radius_m": 0.005}}})";

[[maybe_unused]] std::string error_of(const std::function<void()>& f) {  // used with Comedi only
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("Comedi: the config file's keys are read") {
  const ComediOptions o = parse_comedi_options(kConfig, "comedi.json");
  CHECK(o.subdevice == 0);
  REQUIRE(o.channels.size() == 3);
  CHECK(o.channels[2] == std::pair{4, 5});
  CHECK(o.range_min_v == -5.0);
  CHECK(o.range_max_v == 5.0);
  CHECK(o.aref == AnalogReference::Differential);
  CHECK(o.sample_rate_hz == 100000.0);
  CHECK(o.block_samples == 1000);
  CHECK(o.buffer_bytes == 1048576);
  CHECK(o.setup.carrier_frequency_hz == 2.4e10);
  CHECK(o.setup.description == "bench");
  CHECK(o.setup.geometry.rx.size() == 3);
  CHECK(o.setup.scene.projectile_radius_m == 0.005);
}

TEST_CASE("Comedi: every invalid field is named") {
  const ComediOptions good = parse_comedi_options(kConfig, "comedi.json");
  const std::vector<std::pair<std::function<void(ComediOptions&)>, std::string>> cases = {
      {[](ComediOptions& o) { o.subdevice = -2; }, "comedi.subdevice = -2"},
      {[](ComediOptions& o) { o.channels.clear(); }, "comedi.channels count = 0"},
      {[](ComediOptions& o) { o.channels[1].second = 0; }, "comedi.channels entry = 0: must be named once"},
      {[](ComediOptions& o) { o.channels[0].first = -1; }, "comedi.channels entry = -1"},
      {[](ComediOptions& o) { o.range_min_v = 5; }, "comedi.range_v min = 5"},
      {[](ComediOptions& o) { o.range_max_v = 2000, o.range_min_v = -1; }, "comedi.range_v max = 2000"},
      {[](ComediOptions& o) { o.sample_rate_hz = 0; }, "comedi.sample_rate_hz = 0"},
      {[](ComediOptions& o) { o.sample_rate_hz = 2e7; }, "comedi.sample_rate_hz = 20000000"},
      {[](ComediOptions& o) { o.block_samples = 0; }, "comedi.block_samples = 0"},
      {[](ComediOptions& o) { o.buffer_bytes = 100; }, "comedi.buffer_bytes = 100"},
      {[](ComediOptions& o) { o.setup.geometry.rx.pop_back(); }, "comedi.setup.geometry.rx count = 2"},
  };
  CHECK_NOTHROW(good.validate());
  for (const auto& [mutate, message] : cases) {
    ComediOptions o = good;
    mutate(o);
    CHECK_THROWS_WITH(o.validate(), Catch::Contains(message));
    CHECK_THROWS_AS(o.validate(), ConfigError);
  }
}

TEST_CASE("Comedi: config syntax errors name the file and the key") {
  auto edit = [](const std::string& from, const std::string& to) {
    std::string s = kConfig;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {edit("\"aref\"", "\"arefs\""), "comedi.json: unknown key 'arefs'"},
      {edit("[[0, 1], [2, 3], [4, 5]]", "[0, 1, 2, 3, 4, 5]"), "key 'channels[0]' must be an [I, Q] pair"},
      {edit("[0, 1]", "[0, 1.5]"), "key 'channels[0]' must be an integer"},
      {edit("\"diff\"", "\"differential\""), "key 'aref' must be"},
      {edit("[-5, 5]", "[-5]"), "key 'range_v' must be [min, max]"},
      {edit("\"block_samples\": 1000", "\"block_samples\": -3"), "key 'block_samples' must be >= 0"},
      {edit("\"description\"", "\"sample_rate_hz\": 1, \"description\""), "key 'setup.sample_rate_hz' is set by the source"},
      {edit("\"projectile_radius_m\"", "\"projectile_radus_m\""), "unknown key 'scene.projectile_radus_m'"},
      {edit("\"setup\"", "\"setup\": 1, \"x\""), "unknown key 'x'"},
      {"{\"channels\": ", "comedi.json: not valid JSON"},
  };
  for (const auto& [text, message] : cases) {
    CHECK_THROWS_WITH(parse_comedi_options(text, "comedi.json"), Catch::Contains(message));
    CHECK_THROWS_AS(parse_comedi_options(text, "comedi.json"), DataError);
  }
  CHECK_THROWS_WITH(load_comedi_options("/nonexistent/comedi.json"),
                    "/nonexistent/comedi.json: cannot open: No such file or directory");
}

TEST_CASE("Comedi: raw counts convert to int16 centred on the range midpoint") {
  struct Card {
    std::uint32_t maxdata;
    double min_v, max_v;
    unsigned shift;
    std::int32_t midpoint;
  };
  // 12, 16, 18 and 24 bits, bipolar and unipolar ranges.
  for (const Card& card : {Card{4095, -10, 10, 0, 2048}, Card{65535, -10, 10, 0, 32768}, Card{65535, 0, 5, 0, 32768},
                           Card{262143, -2.5, 2.5, 2, 32768}, Card{16777215, -1, 1, 8, 32768}}) {
    INFO("maxdata " << card.maxdata << " range [" << card.min_v << ", " << card.max_v << "]");
    const CountConversion c = count_conversion(card.maxdata, card.min_v, card.max_v);
    CHECK(c.shift == card.shift);
    CHECK(c.midpoint == card.midpoint);
    CHECK(to_count(0, c) == -card.midpoint);
    CHECK(to_count(card.maxdata, c) == card.midpoint - 1);
    const double span = card.max_v - card.min_v, mid = 0.5 * (card.min_v + card.max_v);
    // comedi_to_phys: min + raw * span / maxdata. The counts reproduce it to half a raw code
    // (the midpoint of an even number of codes falls between two of them) plus the raw
    // bits dropped (shift): (0.5 + dropped) / 2^shift counts, below one.
    for (std::uint32_t raw : {0u, 1u, 3u, card.maxdata / 3, card.maxdata / 2, card.maxdata / 2 + 1, card.maxdata - 1, card.maxdata}) {
      const double phys = card.min_v + raw * span / card.maxdata;
      const double dropped = raw & ((1u << c.shift) - 1);
      CHECK(std::abs(mid + to_count(raw, c) * c.scale_v - phys) <= ((0.5 + dropped) / (1u << c.shift) + 1e-9) * c.scale_v);
    }
  }
  CHECK_THROWS_AS(count_conversion(0, -1, 1), ConfigError);
  CHECK_THROWS_WITH(count_conversion(0, -1, 1), Catch::Contains("comedi maxdata"));
  CHECK_THROWS_AS(count_conversion(4095, 1, 1), ConfigError);
  CHECK_THROWS_WITH(count_conversion(4095, 1, 1), Catch::Contains("comedi range min"));
}

TEST_CASE("Comedi: a missing device fails with one line naming it") {
  test::TempDir tmp("comedi");
  const std::string config = tmp.file("comedi.json");
  std::ofstream(config) << kConfig;
#ifdef RADAR_HAVE_COMEDI
  CHECK(error_of([&] { open_comedi("/dev/comedi-missing", config); }) ==
        "/dev/comedi-missing: cannot open: No such file or directory");
  CHECK_THROWS_AS(open_comedi("/dev/comedi-missing", config), DataError);
  // A file that opens but answers no Comedi ioctl.
  CHECK(error_of([&] { open_comedi("/dev/null", config); }) ==
        "/dev/null: cannot open: not a Comedi device (Inappropriate ioctl for device)");
  // The config is read before the device is touched.
  CHECK(error_of([&] { open_comedi("/dev/null", tmp.file("none.json")); }).find("none.json: cannot open") != std::string::npos);
#else
  CHECK_THROWS_AS(open_comedi("/dev/comedi0", config), ConfigError);
  CHECK_THROWS_WITH(open_comedi("/dev/comedi0", config), Catch::Contains("built without Comedi"));
#endif
}
