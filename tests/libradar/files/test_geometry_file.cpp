// The calibrated geometry file (geometry_file.h, docs/format.md "Geometry file").
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "libradar/base/errors.h"
#include "libradar/files/geometry_file.h"
#include "tests/support.h"

using namespace radar;
using Catch::Matchers::Contains;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// NaN equals NaN here: an undetermined sigma must stay undetermined.
bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }
bool same(const Vec3& a, const Vec3& b) { return same(a.x(), b.x()) && same(a.y(), b.y()) && same(a.z(), b.z()); }

CalibratedGeometry calibration() {
  CalibratedGeometry g;
  g.geometry = test::bundled_geometry();
  g.tx_sigma_m = Vec3(1e-4, 2e-4, kNaN);  // the data did not determine tx.z
  g.rx_sigma_m = {Vec3(1e-4, 1.5e-4, 3e-4), Vec3(1.1e-4, kNaN, 2e-4), Vec3(0.9e-4, 1e-4, 1e-4)};
  const int n = 12;
  g.covariance_m2 = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) g.covariance_m2(i, j) = (i == j ? 1e-8 : 1e-9 / (1 + i + j)) * (1 + 0.1 * i * j);
  for (int i = 0; i < n; ++i) g.covariance_m2(2, i) = g.covariance_m2(i, 2) = kNaN;  // tx.z's row and column
  g.receivers = {{1.1, 2e-3, 5 * M_PI / 180, 1e-3}, {0.85, kNaN, -8 * M_PI / 180, kNaN}, {1.2, 1e-3, 0.1745, 2e-4}};
  g.fit_json = R"({"cost": 1.25, "iterations": 17, "runs": ["a.h5", "b.h5"]})";
  g.provenance_json = R"({"toolkit_version": "0.9", "command_line": "radar calibrate a.h5 b.h5"})";
  return g;
}

// A valid document with `key` replaced by `value` (raw JSON), or removed when value is empty.
std::string with(const std::string& key, const std::string& value) {
  nlohmann::json j = nlohmann::json::parse(to_geometry_json(calibration()));
  if (value.empty()) j.erase(key);
  else j[key] = nlohmann::json::parse(value);
  return j.dump();
}

// calibration()'s receiver positions with rx[1] moved onto rx[0], as JSON.
std::string coincident_receivers() {
  const nlohmann::json rx = nlohmann::json::parse(to_geometry_json(calibration()))["rx_m"];
  return nlohmann::json::array({rx[0], rx[0], rx[2]}).dump();
}

std::string error_of(const std::string& text) {
  return test::thrown_message<DataError>([&] { parse_geometry_json(text, "calib.json"); });
}

}  // namespace

TEST_CASE("GeometryFile: round trip keeps every value, null sigmas and the covariance") {
  test::TempDir tmp("radar-test-geometry");
  const std::string path = tmp.file("calib.json");
  const CalibratedGeometry g = calibration();
  write_geometry_file(path, g, false);
  const CalibratedGeometry r = read_geometry_file(path);
  CHECK(r.geometry.tx == g.geometry.tx);  // exact: nlohmann writes the shortest round-tripping digits
  REQUIRE(r.geometry.rx.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(r.geometry.rx[k] == g.geometry.rx[k]);
    CHECK(same(r.rx_sigma_m[k], g.rx_sigma_m[k]));
  }
  CHECK(same(r.tx_sigma_m, g.tx_sigma_m));
  REQUIRE(r.covariance_m2.rows() == 12);
  REQUIRE(r.covariance_m2.cols() == 12);
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) CHECK(same(r.covariance_m2(i, j), g.covariance_m2(i, j)));
  REQUIRE(r.receivers.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(r.receivers[k].gain == g.receivers[k].gain);
    CHECK(same(r.receivers[k].gain_sigma, g.receivers[k].gain_sigma));
    // Stored in degrees: the conversion there and back may move the last bit.
    CHECK(r.receivers[k].skew_rad == Approx(g.receivers[k].skew_rad).epsilon(1e-15));
    CHECK(r.receivers[k].determined() == g.receivers[k].determined());
  }
  CHECK(nlohmann::json::parse(r.fit_json) == nlohmann::json::parse(g.fit_json));
  CHECK(nlohmann::json::parse(r.provenance_json) == nlohmann::json::parse(g.provenance_json));

  const auto constants = r.receiver_constants();
  REQUIRE(constants.size() == 3);
  CHECK(constants[0]->gain == 1.1);
  CHECK_FALSE(constants[1].has_value());  // undetermined: estimated per run
  CHECK(constants[2]->skew_rad == Approx(0.1745).epsilon(1e-15));
  CHECK(r.undetermined() == std::vector<std::string>{"tx.z", "rx[1].y", "receivers[1]"});
  const auto warnings = undetermined_warnings(r, path, true);
  REQUIRE(warnings.size() == 2);
  CHECK_THAT(warnings[0], Contains(path) && Contains("tx.z, rx[1].y"));
  CHECK_THAT(warnings[1], Contains("receivers[1]") && Contains("estimated"));
  CHECK(undetermined_warnings(r, path, false).size() == 1);  // receivers not used: nothing to say of them

  // Written text: nulls for NaN, the documented header.
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK_THAT(text, Contains("\"format\": \"radar-geometry\"") && Contains("\"version\": 1") && Contains("null"));
  CHECK_THAT(text, Contains("\"parameters\": [\"tx.x\",\"tx.y\",\"tx.z\",\"rx[0].x\""));
  // Writing again: refused unless asked, then atomic (no temporary left behind).
  CHECK_THAT(test::thrown_message<DataError>([&] { write_geometry_file(path, g, false); }),
             Contains(path) && Contains("exists"));
  write_geometry_file(path, calibration(), true);
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(tmp.dir)) files += e.is_regular_file();
  CHECK(files == 1);
}

TEST_CASE("GeometryFile: a minimal file holds the positions only") {
  const CalibratedGeometry g =
      parse_geometry_json(R"({"tx_m": [0, -0.3, 0.6], "rx_m": [[0.3, 0, 0.6], [-0.3, 0, 0.6], [0, 0.3, 0.65]]})", "m.json");
  CHECK(g.geometry.rx[2] == Vec3(0, 0.3, 0.65));
  CHECK(g.tx_sigma_m == Vec3::Zero());  // absent sigmas: given as exact, nothing undetermined
  CHECK(g.rx_sigma_m.size() == 3);
  CHECK(g.covariance_m2.size() == 0);
  CHECK(g.receiver_constants().empty());  // no receivers calibrated: the scene's or the fit's
  CHECK(g.undetermined().empty());
  CHECK(g.fit_json.empty());
  // And back: only what it holds is written, and reads the same.
  const CalibratedGeometry r = parse_geometry_json(to_geometry_json(g), "m2.json");
  CHECK(r.geometry.tx == g.geometry.tx);
  CHECK(r.receivers.empty());
  CHECK_THAT(to_geometry_json(g), !Contains("covariance_m2") && !Contains("receivers") && !Contains("fit"));
}

TEST_CASE("GeometryFile: every bad input names the file and the key") {
  struct Case {
    std::string text, needle;
  };
  const std::string rx = R"("rx_m": [[0.3, 0, 0.6], [-0.3, 0, 0.6], [0, 0.3, 0.65]])";
  const Case cases[] = {
      {"{\"tx_m\": [0, 0, 0],", "JSON syntax error at byte"},
      // Python's json.dump writes NaN unless told allow_nan=False: not JSON, null is.
      {"{\"tx_m\": [0, 0, NaN], " + rx + "}", "JSON syntax error"},
      {"[1, 2]", "must be a JSON object"},
      {with("geometry", R"({"tx": [0, 0, 0]})"), "unknown key 'geometry'"},
      {with("tx_m", ""), "missing key 'tx_m'"},
      {with("rx_m", ""), "missing key 'rx_m'"},
      {with("format", R"("radar-iq")"), "key 'format' must be \"radar-geometry\""},
      {with("version", "2"), "unsupported version 2"},
      {with("version", "\"1\""), "key 'version' must be a non-negative integer"},
      {with("tx_m", "[0, 0]"), "key 'tx_m' must have 3 elements"},
      {with("tx_m", R"([0, "a", 0])"), "key 'tx_m[1]' must be a number"},
      {with("tx_m", "[0, 0, null]"), "key 'tx_m[2]' must be a number"},  // a position is never undetermined
      {with("rx_m", "[]"), "key 'rx_m' must list at least one receiver"},
      {with("rx_m", "{}"), "key 'rx_m' must be an array"},
      {with("rx_m", coincident_receivers()), "rx[1] distance to rx[0]"},
      {with("tx_sigma_m", "[-1e-4, 0, 0]"), "tx_sigma_m[0] = -0.0001"},
      {"{\"tx_m\": [0, -0.3, 0.6], " + rx + ", \"tx_sigma_m\": [0, 0, 1e999]}", "number overflow parsing '1e999'"},
      {with("rx_sigma_m", "[[0, 0, 0]]"), "key 'rx_sigma_m' must have 3 elements"},
      {with("rx_sigma_m", R"([[0, 0, 0], [0, 0, 0], [0, "x", 0]])"), "key 'rx_sigma_m[2][1]' must be a number or null"},
      {with("covariance_m2", R"({"matrix": []})"), "key 'covariance_m2' must contain 'parameters' and 'matrix'"},
      {with("covariance_m2", R"({"parameters": [], "matrix": [], "rows": 12})"), "unknown key 'covariance_m2.rows'"},
      {with("covariance_m2", "[]"), "key 'covariance_m2' must be an object"},
      {with("covariance_m2", R"({"parameters": ["tx.x"], "matrix": []})"), "key 'covariance_m2.parameters' must have 12"},
      {with("receivers", "[]"), "key 'receivers' must have 3 elements"},
      {with("receivers", R"([{"gain": 1}, {"gain": 1, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}])"),
       "key 'receivers[0]' must contain 'gain' and 'skew_deg'"},
      {with("receivers", R"([{"gain": 1, "skew_deg": 0, "dc_i": 0}, {"gain": 1, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}])"),
       "unknown key 'receivers[0].dc_i'"},
      {with("receivers", R"([{"gain": 1, "skew_deg": 0}, {"gain": 0, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}])"),
       "receivers[1].gain = 0: must be in (0, 10]"},
      {with("receivers", R"([{"gain": 1, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}, {"gain": 1, "skew_deg": 50}])"),
       "receivers[2].skew_deg = 50"},
      {with("receivers", R"([{"gain": 1, "skew_deg": 0, "gain_sigma": -1}, {"gain": 1, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}])"),
       "receivers[0].gain_sigma = -1"},
      {with("receivers", R"([{"gain": null, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}, {"gain": 1, "skew_deg": 0}])"),
       "key 'receivers[0].gain' must be a number"},
      {with("fit", "[1]"), "key 'fit' must be an object"},
      {with("provenance", R"("radar calibrate")"), "key 'provenance' must be an object"},
  };
  for (const Case& c : cases) {
    INFO(c.text);
    CHECK_THAT(error_of(c.text), Contains("calib.json: ") && Contains(c.needle));
  }

  // The covariance matrix, element by element.
  auto matrix_error = [](auto&& change) {
    nlohmann::json j = nlohmann::json::parse(to_geometry_json(calibration()));
    change(j["covariance_m2"]);
    return error_of(j.dump());
  };
  CHECK_THAT(matrix_error([](nlohmann::json& c) { c["parameters"][3] = "rx[0].y"; }),
             Contains("key 'covariance_m2.parameters[3]' must be \"rx[0].x\""));
  CHECK_THAT(matrix_error([](nlohmann::json& c) { c["matrix"][4].erase(0); }),
             Contains("key 'covariance_m2.matrix[4]' must have 12 elements"));
  CHECK_THAT(matrix_error([](nlohmann::json& c) { c["matrix"][5][6] = "x"; }),
             Contains("key 'covariance_m2.matrix[5][6]' must be a number or null"));
  CHECK_THAT(matrix_error([](nlohmann::json& c) { c["matrix"][3][3] = -1e-8; }),
             Contains("covariance_m2.matrix[3][3] = -1e-08: must be >= 0"));
  CHECK_THAT(matrix_error([](nlohmann::json& c) { c["matrix"][0][1] = 1e-6; }),
             Contains("covariance_m2.matrix[0][1] = 1e-06") && Contains("symmetric"));
  CHECK_THAT(matrix_error([](nlohmann::json& c) { c["matrix"][0][2] = 0.0; }),  // null on one side only
             Contains("covariance_m2.matrix[0][2] = 0") && Contains("symmetric"));

  CHECK_THAT(test::thrown_message<DataError>([] { read_geometry_file("/nonexistent/calib.json"); }),
             Contains("/nonexistent/calib.json: cannot open"));
}

TEST_CASE("GeometryFile: an invalid geometry is refused before anything is written") {
  test::TempDir tmp("radar-test-geometry");
  const std::string path = tmp.file("bad.json");
  auto refused = [&](auto&& change) {
    CalibratedGeometry g = calibration();
    change(g);
    const std::string m = test::thrown_message<ConfigError>([&] { write_geometry_file(path, g, false); });
    CHECK_FALSE(std::filesystem::exists(path));
    return m;
  };
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.rx_sigma_m.pop_back(); }), Contains("rx_sigma_m size = 2"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.covariance_m2.conservativeResize(11, 11); }),
             Contains("covariance_m2 rows = 11"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.receivers.pop_back(); }), Contains("receivers size = 2"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.geometry.tx.x() = kNaN; }), Contains("geometry.tx"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.fit_json = "[1]"; }), Contains("fit: must be empty or a JSON object"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.rx_sigma_m[0].z() = -1; }), Contains("rx_sigma_m[0][2] = -1"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.tx_sigma_m.z() = HUGE_VAL; }), Contains("tx_sigma_m[2] = inf"));
  CHECK_THAT(refused([](CalibratedGeometry& g) { g.covariance_m2(4, 4) = HUGE_VAL; }),
             Contains("covariance_m2.matrix[4][4] = inf"));
}
