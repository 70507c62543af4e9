// Calibration sets (libradar/sim/sim_rig.h, docs/scene.md): a nominal geometry in the file, the
// true one in /truth and in the signal; release points; perturbed nominal geometries.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/files/scene_json.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/sim_rig.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;
using Catch::Contains;

namespace {

// The bundled rig at a tenth of its sample rate: the same motion, files of a few hundred kB.
SimOptions rig_scene() {
  SimOptions o = load_sim_scene(RADAR_SOURCE_DIR "/data-samples/rig.json");
  o.sample_rate_hz = 20e3;
  return o;
}

std::vector<double> all_samples(RecordingReader& rec) {
  const RecordingInfo& info = rec.info();
  std::vector<double> v(info.num_samples * info.num_receivers() * 2);
  rec.read(0, info.num_samples, v.data());
  return v;
}

bool same(const Geometry& a, const Geometry& b) { return a.tx == b.tx && a.rx == b.rx; }

std::string config_error(const std::function<void()>& f) { return test::thrown_message<ConfigError>(f); }

}  // namespace

TEST_CASE("Simulator: a nominal geometry is what the file carries, the truth keeps the true one") {
  const test::TempDir tmp("radar-test-rig");
  const SimOptions o = rig_scene();
  REQUIRE(o.nominal_geometry);
  // The rig's tape measure: every coordinate within 2 cm, the worst at least 1 cm off.
  double worst = (o.nominal_geometry->tx - o.geometry.tx).cwiseAbs().maxCoeff();
  for (std::size_t k = 0; k < o.geometry.rx.size(); ++k)
    worst = std::max(worst, (o.nominal_geometry->rx[k] - o.geometry.rx[k]).cwiseAbs().maxCoeff());
  CHECK(worst >= 0.01);
  CHECK(worst <= 0.02);
  const std::string path = tmp.file("nominal.h5");
  simulate_to_file(o, path, Provenance::current("test", to_scene_json(o)), false);
  RecordingReader rec(path);
  CHECK(same(rec.info().geometry, *o.nominal_geometry));  // float64 on disk: exact
  const Truth truth = rec.read_truth();
  REQUIRE(truth.geometry);
  CHECK(same(*truth.geometry, o.geometry));
  REQUIRE(truth.phase0_rad.size() == 3);
  CHECK(truth.phase0_rad[1] == o.receivers[1].phase0_rad);
  CHECK(truth.skew_rad[2] == o.receivers[2].skew_deg * M_PI / 180);

  // The effective options keep it (provenance), and a scene without one writes no key.
  const SimOptions r = parse_sim_scene(to_scene_json(o), "effective");
  REQUIRE(r.nominal_geometry);
  CHECK(same(*r.nominal_geometry, *o.nominal_geometry));
  CHECK(to_scene_json(r) == to_scene_json(o));
  SimOptions plain = o;
  plain.nominal_geometry.reset();
  CHECK(to_scene_json(plain).find("nominal_geometry") == std::string::npos);
  CHECK_FALSE(parse_sim_scene(to_scene_json(plain), "effective").nominal_geometry);
}

TEST_CASE("Simulator: the signal under a nominal geometry is the true geometry's, sample for sample") {
  const test::TempDir tmp("radar-test-rig");
  SimOptions nominal = rig_scene();
  SimOptions plain = nominal;
  plain.nominal_geometry.reset();
  for (SampleType type : {SampleType::Float32, SampleType::Int16}) {
    nominal.sample_type = plain.sample_type = type;
    simulate_to_file(nominal, tmp.file("n.h5"), Provenance::current("test"), true);
    simulate_to_file(plain, tmp.file("p.h5"), Provenance::current("test"), true);
    RecordingReader a(tmp.file("n.h5")), b(tmp.file("p.h5"));
    CHECK(a.info().scale == b.info().scale);  // int16: the scale follows the true geometry too
    CHECK(all_samples(a) == all_samples(b));
    const Truth ta = a.read_truth(), tb = b.read_truth();
    CHECK(ta.path_m == tb.path_m);
    CHECK(ta.position_m == tb.position_m);
    CHECK(same(b.info().geometry, plain.geometry));  // no nominal: the file carries the truth
    REQUIRE(tb.geometry);
    CHECK(same(*tb.geometry, plain.geometry));
  }
}

TEST_CASE("Simulator: a perturbed nominal geometry is deterministic per seed with the requested spread") {
  const Geometry g = rig_scene().geometry;
  const double sigma = 0.01;
  CHECK(same(perturb_geometry(g, sigma, 7), perturb_geometry(g, sigma, 7)));
  CHECK_FALSE(same(perturb_geometry(g, sigma, 7), perturb_geometry(g, sigma, 8)));
  CHECK(same(perturb_geometry(g, 0.0, 7), g));

  // 12 coordinates x 2000 seeds = 24000 offsets. Their mean has a standard error of
  // sigma / sqrt(24000) = 0.0065 sigma and their RMS a relative one of 1 / sqrt(2 * 24000)
  // = 0.46 %: 4 standard errors (0.026 sigma, 1.8 %) fail a correct generator once in ~16000.
  // Neighbouring coordinates (the Box-Muller pair) must be uncorrelated: |r| < 4 / sqrt(n).
  double sum = 0, sum2 = 0, cross = 0;
  std::size_t n = 0, pairs = 0;
  for (std::uint64_t seed = 1; seed <= 2000; ++seed) {
    const Geometry p = perturb_geometry(g, sigma, seed);
    std::vector<double> d;
    for (int c = 0; c < 3; ++c) d.push_back(p.tx[c] - g.tx[c]);
    for (std::size_t k = 0; k < g.rx.size(); ++k)
      for (int c = 0; c < 3; ++c) d.push_back(p.rx[k][c] - g.rx[k][c]);
    for (std::size_t i = 0; i < d.size(); ++i) {
      sum += d[i], sum2 += d[i] * d[i], ++n;
      if (i + 1 < d.size()) cross += d[i] * d[i + 1], ++pairs;
    }
  }
  CHECK(std::abs(sum / n) < 4 * sigma / std::sqrt(double(n)));
  CHECK(std::sqrt(sum2 / n) == Approx(sigma).epsilon(4 / std::sqrt(2.0 * n)));
  CHECK(std::abs(cross / pairs / (sigma * sigma)) < 4 / std::sqrt(double(pairs)));

  // Applied: the nominal geometry and a description saying how; the truth untouched.
  SimOptions o = rig_scene();
  o.nominal_geometry.reset();
  SimRigOptions rig;
  rig.nominal_offset_sigma_m = sigma;
  rig.nominal_seed = 7;
  apply_sim_rig(rig, o);
  REQUIRE(o.nominal_geometry);
  CHECK(same(*o.nominal_geometry, perturb_geometry(g, sigma, 7)));
  CHECK(same(o.geometry, g));
  CHECK_THAT(o.description, Contains("N(0, (0.01 m)^2) per coordinate, seed 7"));

  // Excluded by a scene's own nominal geometry; sigma in [0, 0.1] m.
  SimOptions with_nominal = rig_scene();
  CHECK_THAT(config_error([&] { apply_sim_rig(rig, with_nominal); }),
             Contains("--nominal-offset") && Contains("nominal_geometry already"));
  for (double bad : {-0.001, 0.2, double(NAN)}) {
    rig.nominal_offset_sigma_m = bad;
    CHECK_THAT(config_error([&] { apply_sim_rig(rig, o); }), Contains("--nominal-offset") && Contains("[0, 0.1] m"));
  }
}

TEST_CASE("Simulator: a bad nominal_geometry names the key") {
  const std::string head = R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1],[1,-0.2,1],[1,0,0.7]]},"nominal_geometry":)";
  const auto parsed = [&](const std::string& nominal) { return parse_sim_scene(head + nominal + "}", "scene.json"); };
  const SimOptions ok = parsed(R"({"tx":[1.01,0,1],"rx":[[1,0.21,1],[1,-0.2,1],[1,0,0.69]]})");
  ok.validate();
  REQUIRE(ok.nominal_geometry);
  CHECK(ok.nominal_geometry->rx[2].z() == 0.69);

  const auto data_error = [&](const std::string& nominal) {
    return test::thrown_message<DataError>([&] { parsed(nominal); });
  };
  CHECK_THAT(data_error(R"({"tx":[1,0,1]})"), Contains("key 'nominal_geometry' must contain 'tx' and 'rx'"));
  CHECK_THAT(data_error(R"({"tx":[1,0,1],"rx":[[1,0.2,1],[1,-0.2]]})"),
             Contains("key 'nominal_geometry.rx[1]' must have 3 elements"));
  CHECK_THAT(data_error(R"({"tx":[1,0,"1"],"rx":[]})"), Contains("key 'nominal_geometry.tx[2]' must be a number"));
  CHECK_THAT(data_error(R"({"tx":[1,0,1],"rx":[],"rz":[]})"), Contains("unknown key 'nominal_geometry.rz'"));

  CHECK_THAT(config_error([&] { parsed(R"({"tx":[1,0,1],"rx":[[1,0.2,1],[1,-0.2,1]]})").validate(); }),
             Contains("nominal_geometry.rx count = 2") && Contains("number of geometry.rx (3)"));
  CHECK_THAT(config_error([&] { parsed(R"({"tx":[1,0,1],"rx":[[1,0.2,1],[1,0.2,1],[1,0,0.7]]})").validate(); }),
             Contains("nominal_geometry.rx[1] distance to rx[0]"));
  SimOptions o = ok;  // JSON has no NaN: the options directly
  o.nominal_geometry->tx.y() = NAN;
  CHECK_THAT(config_error([&] { o.validate(); }), Contains("nominal_geometry.tx[1]"));
  o.nominal_geometry->tx.y() = 0;
  o.nominal_geometry->rx[2].x() = INFINITY;
  CHECK_THAT(config_error([&] { o.validate(); }), Contains("nominal_geometry.rx[2][0]"));
}

TEST_CASE("Simulator: a release point replaces the initial position and keeps the duration") {
  CHECK(parse_point("0.05,-0.04,0.21", "--release-point") == Vec3(0.05, -0.04, 0.21));
  CHECK(parse_point("-1e-2,0,2", "p") == Vec3(-0.01, 0, 2));
  for (const char* bad : {"", "1,2", "1,2,3,4", "1,2,3,", ",1,2", "1,x,3", "1,nan,3", "1,2,inf", "1;2;3", "1, 2,3 "})
    CHECK_THAT(config_error([&] { parse_point(bad, "--release-point"); }),
               Contains("--release-point = \"" + std::string(bad) + "\"") && Contains("X,Y,Z"));

  SimOptions o = rig_scene();
  const double duration = o.duration_s;
  SimRigOptions rig;
  rig.release_point_m = Vec3(0.05, -0.04, 0.215);
  apply_sim_rig(rig, o);
  CHECK(o.scene.initial_position_m == *rig.release_point_m);
  CHECK(o.duration_s == duration);
  const MotionModel mm(o);
  CHECK(mm.at(o.release_time_s).position_m == *rig.release_point_m);
  CHECK(mm.impact_speed_mps() == Approx(std::sqrt(2 * 9.81 * 0.21)).epsilon(1e-12));
  CHECK(mm.contact_time_s() < duration);

  const auto error_for = [&](const Vec3& p) {
    SimOptions s = rig_scene();
    rig.release_point_m = p;
    return config_error([&] { apply_sim_rig(rig, s); });
  };
  CHECK_THAT(error_for(Vec3(0.12, 0.1, 0.2)), Contains("--release-point = 0.12,0.1,0.2") && Contains("inside the bed"));
  CHECK_THAT(error_for(Vec3(0, 0, 0.005)), Contains("--release-point") && Contains("above first contact"));
  CHECK_THAT(error_for(Vec3(0, NAN, 0.2)), Contains("--release-point") && Contains("finite"));
  // 0.3 s with the release at 0.04 s: 0.26 s of fall, 0.33 m. From 0.4 m it lands too late.
  CHECK_THAT(error_for(Vec3(0, 0, 0.4)), Contains("--release-point") && Contains("after the recording ends") &&
                                             Contains("duration_s = 0.3"));
  SimOptions s = rig_scene();
  rig.release_point_m = Vec3(0, 0, 0.3);  // lands at 0.285 s, before the end
  apply_sim_rig(rig, s);
  CHECK(MotionModel(s).contact_time_s() < s.duration_s);
}
