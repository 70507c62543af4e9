// The process option table (option_table.h): every stage field once, ranges checked and named
// as typed, flags' sense, exclusions, presets, and the provenance that reproduces the options.
#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <map>
#include <set>

#include "libradar/files/geometry_file.h"
#include "libradar/process/option_table.h"
#include "tests/support.h"

using namespace radar;

namespace {

using Role = ProcessOption::Role;

ProcessOptions given(std::vector<std::pair<std::string, std::string>> values,
                     OptionSpelling spelling = OptionSpelling::CommandLine) {
  GivenOptions g;
  g.values = std::move(values);
  return make_process_options(g, spelling);
}

std::string refused(std::vector<std::pair<std::string, std::string>> values,
                    OptionSpelling spelling = OptionSpelling::CommandLine) {
  return test::thrown_message<ConfigError>([&] { given(values, spelling); });
}

// The fields the table sets, by their path ("smoothing.window_s").
std::multiset<std::string> table_fields() {
  std::multiset<std::string> out;
  for (const auto& o : process_option_table()) out.insert(o.field);
  return out;
}

template <class S>
void expect_every_field(const std::string& prefix, const std::set<std::string>& internal) {
  const auto fields = table_fields();
  for (const auto& f : S::fields()) {
    const std::string path = prefix.empty() ? f.key : prefix + "." + f.key;
    INFO(path);
    CHECK(fields.count(path) == (internal.count(path) ? 0u : 1u));
  }
}

// A result's provenance as the keywords (name, text) a user would give back.
std::vector<std::pair<std::string, std::string>> as_given(const std::string& json) {
  std::vector<std::pair<std::string, std::string>> out;
  const nlohmann::json doc = nlohmann::json::parse(json);
  for (const auto& [key, v] : doc.items()) {
    if (key == "effective" || v.is_null()) continue;
    const ProcessOption* o = nullptr;
    for (const auto& x : process_option_table())
      if (x.python_name() == key) o = &x;
    REQUIRE(o);
    out.emplace_back(o->name, v.is_string()    ? v.get<std::string>()
                              : v.is_boolean() ? (v.get<bool>() ? "true" : "false")
                                               : v.dump());
  }
  return out;
}

}  // namespace

TEST_CASE("Option table: every field of the process's stages is one option, once") {
  // Set by the motion model's decision, not by users; doppler is one of --phase's choices.
  const std::set<std::string> internal = {"locate.vertical", "locate.plane_azimuth_rad", "doppler"};
  expect_every_field<ProcessOptions>("", internal);
  expect_every_field<MotionDetectOptions>("motion", internal);
  expect_every_field<EllipseFitOptions>("iq", internal);
  expect_every_field<SmoothingOptions>("smoothing", internal);
  expect_every_field<LocateOptions>("locate", internal);
  expect_every_field<ImpactFitOptions>("impact", internal);
  expect_every_field<VerticalFitOptions>("vertical", internal);
  expect_every_field<LateralDriftOptions>("lateral_drift", internal);
  expect_every_field<PhaseOptions>("phase", internal);
  std::set<std::string> names;
  for (const auto& o : process_option_table()) {
    INFO(o.name);
    CHECK(names.insert(o.name).second);
    CHECK(!o.info.help.empty());
  }
}

TEST_CASE("Option table: a value out of range is refused, named as typed, with its range") {
  CHECK_THAT(refused({{"smoothing-window", "2"}}), Catch::Equals("--smoothing-window = 2: must be in [0, 1] s"));
  CHECK_THAT(refused({{"smoothing-window", "2"}}, OptionSpelling::Python),
             Catch::StartsWith("smoothing_window = 2: must be"));
  CHECK_THAT(refused({{"vertical-max-misfit", "0"}}), Catch::Contains("in (0, 0.01] m"));
  CHECK_THAT(refused({{"block", "1e-3x"}}), Catch::Contains("--block = \"1e-3x\": must be a number"));
  CHECK_THAT(refused({{"threads", "1.5"}}), Catch::Contains("must be an integer"));
  CHECK_THAT(refused({{"phase", "arctan"}}), Catch::Contains("must be one of atan2, increments, doppler"));
  CHECK_THAT(refused({{"rts", "maybe"}}), Catch::Contains("--rts = \"maybe\": must be true or false"));
  CHECK_THAT(refused({{"no-such-option", "1"}}), Catch::Contains("no-such-option"));
  // Every numeric option: just beyond each end of its range is refused, the ends themselves
  // (or a hair inside an open end) are taken.
  for (const auto& o : process_option_table()) {
    if (o.role != Role::Value || !o.info.choices.empty()) continue;
    INFO(o.name);
    const double below = o.info.lo - std::max(1.0, std::abs(o.info.lo)), above = o.info.hi + std::max(1.0, o.info.hi);
    CHECK_THAT(refused({{o.name, fmt::format("{}", below)}}), Catch::StartsWith("--" + o.name + " = "));
    CHECK_THAT(refused({{o.name, fmt::format("{}", above)}}), Catch::StartsWith("--" + o.name + " = "));
    if (o.info.kind == FieldInfo::Kind::Real && !o.info.lo_open)
      CHECK_NOTHROW(given({{o.name, fmt::format("{}", o.info.lo)}}));
  }
}

TEST_CASE("Option table: flags set their field, in Python False sets it back") {
  CHECK(given({{"free-g", "true"}}).impact.gravity == ImpactFitOptions::Gravity::Free);
  CHECK(given({{"free-g", "false"}}, OptionSpelling::Python).impact.gravity == ImpactFitOptions::Gravity::Known);
  CHECK_FALSE(given({{"no-ideal-fallback", "true"}}).ideal_fallback);
  CHECK_FALSE(given({{"algebraic-iq", "true"}}).iq.geometric);
  CHECK_FALSE(given({{"estimate-iq", "true"}}).scene_receiver_constants);
  CHECK(given({{"phase", "doppler"}}).doppler);
  CHECK(given({{"lateral-drift", "on"}}).lateral_drift == ProcessOptions::Declared::Yes);
  CHECK(given({{"bed-index", "known"}}).estimate_bed_index == ProcessOptions::Declared::No);
  CHECK(std::isnan(given({}).plane_azimuth_deg));
}

TEST_CASE("Option table: the mode's preset first, the options over it") {
  CHECK(given({{"mode", "accurate"}}).locate.mode == LocateOptions::Mode::Accurate);
  CHECK(given({{"locate", "closed-form"}, {"mode", "accurate"}}).locate.mode == LocateOptions::Mode::ClosedForm);
  CHECK(given({{"mode", "batch"}}).batch);
  CHECK(given({}).phase.method == PhaseOptions::Method::Increments);
  GivenOptions none;
  CHECK(make_process_options(none, OptionSpelling::CommandLine, ProcessOptions::Mode::Accurate).locate.mode ==
        LocateOptions::Mode::Accurate);
  CHECK_THAT(refused({{"mode", "fastest"}}), Catch::Contains("--mode = \"fastest\": must be one of fast, accurate, batch"));
}

TEST_CASE("Option table: the provenance given back reproduces the options") {
  const std::vector<std::vector<std::pair<std::string, std::string>>> runs = {
      {},
      {{"mode", "batch"}, {"phase", "doppler"}, {"block", "0.0005"}},
      {{"mode", "accurate"}, {"free-g", "true"}, {"smoothing-window", "0.003"}, {"plane-azimuth", "30"},
       {"motion-model", "planar"}, {"vertical-max-iterations", "150"}, {"locate-tolerance", "1e-9"}},
      {{"no-ideal-fallback", "true"}, {"estimate-iq", "true"}, {"iq-algebraic", "taubin"}, {"threads", "2"},
       {"fine-means-max-samples", "1099511627776"}}};
  for (const auto& run : runs) {
    const std::string json = process_options_json(given(run));
    INFO(json);
    CHECK(process_options_json(given(as_given(json), OptionSpelling::Python)) == json);
  }
}

TEST_CASE("Option table: a geometry file's receiver constants unless others are given or estimated") {
  test::TempDir tmp;
  CalibratedGeometry cal;
  cal.geometry = test::sample_scene(0.2, 1).geometry;
  cal.rx_sigma_m.assign(3, Vec3::Constant(1e-3));
  cal.receivers = {{1.1, 0.01, 0.05, 0.001}, {0.9, 0.01, -0.02, 0.001}, {1.0, 0.01, 0.0, 0.001}};
  write_geometry_file(tmp.file("g.json"), cal, false);
  std::ofstream(tmp.file("c.json")) << R"([{"gain": 1.2, "skew_deg": 2}, null, null])";
  const ProcessOptions g = given({{"geometry", tmp.file("g.json")}});
  REQUIRE(g.receiver_constants.size() == 3);
  CHECK(g.receiver_constants[0]->gain == 1.1);
  CHECK(g.geometry_source == tmp.file("g.json"));
  CHECK(given({{"geometry", tmp.file("g.json")}, {"receiver-constants", tmp.file("c.json")}}).receiver_constants[0]->gain ==
        1.2);
  CHECK(given({{"geometry", tmp.file("g.json")}, {"estimate-iq", "true"}}).receiver_constants.empty());
  CHECK_THAT(refused({{"estimate-iq", "true"}, {"receiver-constants", tmp.file("c.json")}}),
             Catch::Contains("--estimate-iq cannot be given with --receiver-constants"));
  const auto json = nlohmann::json::parse(process_options_json(g));
  CHECK(json["geometry"] == tmp.file("g.json"));
  CHECK(json["effective"]["geometry"]["rx"][2][0] == cal.geometry.rx[2].x());
}

TEST_CASE("Option table: a scene's motion models are --motion-model's names") {
  for (const char* m : kSceneMotionModels) CHECK(to_string(parse_enum<ProcessOptions::Motion>(m, "test")) == m);
  Scene s;
  s.motion_model = "sideways";
  CHECK_THAT(test::thrown_message<ConfigError>([&] { s.validate(); }),
             Catch::Contains("scene.motion_model = \"sideways\": must be one of auto, vertical, planar, free"));
}
