#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/files/scene_json.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

// The bundled drop (tx and receivers on one side of the bed, 0.2 m fall) at 20 kHz, with
// the options' default seed and truth decimation: the noise these tests were written with.
SimOptions drop_options() {
  SimOptions o = test::bundled_sim();
  o.sample_rate_hz = 20e3;
  o.seed = SimOptions{}.seed;
  o.truth_decimation = SimOptions{}.truth_decimation;
  return o;
}

// Energy along the penetration, closed form: with E = v^2/2 the law reads
// dE/dz = g - a E - b (1 - exp(-z/lam)), a = 2 gamma/m, b = kappa lam/m, which is linear in E:
// E(z) e^{az} = E0 + (g - b)(e^{az} - 1)/a + b (e^{(a - 1/lam) z} - 1)/(a - 1/lam).
double energy_at_depth(const SimOptions& o, double E0, double z) {
  const double m = o.scene.mass_kg(), g = o.scene.gravity_mps2, lam = o.scene.drag_length_m;
  const double a = 2 * o.gamma_kg_per_m / m, b = o.kappa_n_per_m * lam / m, c = a - 1 / lam;
  const double lin = a == 0 ? z : std::expm1(a * z) / a;  // a -> 0 limit: z
  return std::exp(-a * z) * (E0 + (g - b) * lin + b * std::expm1(c * z) / c);
}

// First depth > 0 where the energy reaches zero: bracketed by a scan, then bisection.
double stop_depth(const SimOptions& o, double E0) {
  double lo = 1e-9, hi = lo;
  while (energy_at_depth(o, E0, hi) > 0) lo = hi, hi += 1e-4;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (energy_at_depth(o, E0, mid) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string temp_file(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("radar_test_sim_" + name + ".h5")).string();
}

template <typename E>
std::string message_of(const std::function<void()>& f) {
  return test::thrown_message<E>(f);
}

}  // namespace

TEST_CASE("Simulator: rest and free fall match the closed form") {
  SimOptions o = drop_options();
  o.lateral_velocity_mps = Vec3(0.03, -0.02, 5.0);  // z must be ignored
  const MotionModel mm(o);
  const Vec3 p0 = o.scene.initial_position_m;
  const double g = o.scene.gravity_mps2, tr = o.release_time_s;
  for (double t : {0.0, 0.02, tr}) {
    const MotionState s = mm.at(t);
    CHECK((s.position_m - p0).norm() == 0.0);
    CHECK(s.velocity_mps.norm() == 0.0);
  }
  REQUIRE(mm.contact_time_s() > tr + 0.2);
  for (double dt = 1e-3; tr + dt < mm.contact_time_s(); dt += 7e-3) {
    const MotionState s = mm.at(tr + dt);
    const Vec3 p = p0 + Vec3(0.03 * dt, -0.02 * dt, -0.5 * g * dt * dt);
    // Same formula evaluated in another order: only rounding (1e-16 of 0.2 m) differs.
    CHECK((s.position_m - p).norm() < 1e-13);
    CHECK((s.velocity_mps - Vec3(0.03, -0.02, -g * dt)).norm() < 1e-13);
  }
}

TEST_CASE("Simulator: impact speed equals sqrt(2 g h)") {
  SimOptions o = drop_options();
  const double h = o.scene.initial_position_m.z() - o.scene.contact_z_m();
  const MotionModel mm(o);
  // Both are one sqrt of exact inputs apart: 1e-9 is rounding with a wide margin.
  CHECK(mm.impact_speed_mps() == Approx(std::sqrt(2 * o.scene.gravity_mps2 * h)).epsilon(1e-9));
  CHECK(mm.contact_time_s() == Approx(o.release_time_s + std::sqrt(2 * h / o.scene.gravity_mps2)).epsilon(1e-12));
  // The motion is continuous through contact (the table starts at the contact state).
  const double tc = mm.contact_time_s();
  CHECK(std::abs(mm.at(tc - 1e-9).position_m.z() - mm.at(tc + 1e-9).position_m.z()) < 1e-8);
  CHECK(std::abs(mm.at(tc + 1e-9).velocity_mps.z() + mm.impact_speed_mps()) < 1e-6);
}

TEST_CASE("Simulator: penetration obeys the drag law") {
  SimOptions o = drop_options();
  const MotionModel mm(o);
  const double E0 = 0.5 * mm.impact_speed_mps() * mm.impact_speed_mps();
  const double zc = o.scene.contact_z_m(), tc = mm.contact_time_s();
  REQUIRE(mm.stop_time_s() > tc);
  REQUIRE(mm.stop_time_s() < o.duration_s);
  // RK4 at 1 us (error ~h^4) with the stop bisected on the integrated step: ~1e-16 m
  // observed; 1e-11 m leaves room for rounding over the ~7e4 steps.
  CHECK(mm.z_max_m() == Approx(stop_depth(o, E0)).margin(1e-11));

  // Along the way v^2/2 = E(z): RK4 error is ~1e-14, the linear interpolation of v between
  // 1 us nodes |v''| h^2 / 8 ~ 1e-10 m/s; 1e-8 m^2/s^2 leaves margin.
  for (double t = tc; t < mm.stop_time_s(); t += 37e-6) {
    const MotionState s = mm.at(t);
    const double z = zc - s.position_m.z(), v = -s.velocity_mps.z();
    CHECK(0.5 * v * v == Approx(energy_at_depth(o, E0, z)).margin(1e-8));
  }

  // Independent integration: midpoint rule at 0.1 us, stop where v crosses zero (linear).
  const double m = o.scene.mass_kg(), g = o.scene.gravity_mps2, lam = o.scene.drag_length_m;
  auto acc = [&](double z, double v) {
    return g - (o.gamma_kg_per_m * v * v + o.kappa_n_per_m * lam * (1 - std::exp(-z / lam))) / m;
  };
  const double h = 1e-7;
  double z = 0, v = mm.impact_speed_mps(), t = 0;
  while (true) {
    const double zm = z + 0.5 * h * v, vm = v + 0.5 * h * acc(z, v);
    const double zn = z + h * vm, vn = v + h * acc(zm, vm);
    if (vn <= 0) {
      t += h * v / (v - vn);
      break;
    }
    z = zn, v = vn, t += h;
  }
  // Midpoint global error ~ h^2 * T * |v'''| ~ 1e-13 s; the linear crossing is exact to
  // ~h^2 |v''| / |v'| ~ 1e-14 s; 1e-9 s bounds both with margin.
  CHECK(mm.stop_time_s() - tc == Approx(t).margin(1e-9));
  // At rest after the stop (static friction), drift included.
  const MotionState late = mm.at(o.duration_s);
  CHECK(late.velocity_mps.norm() == 0.0);
  CHECK(zc - late.position_m.z() == mm.z_max_m());
}

TEST_CASE("Simulator: released at the surface with gamma = 0 stops at the work-integral root") {
  SimOptions o = drop_options();
  o.scene.initial_position_m.z() = o.scene.contact_z_m();
  o.gamma_kg_per_m = 0;
  o.kappa_n_per_m = 20;  // stiff bed: the stop is shallow (~4 mm), z << lam
  const MotionModel mm(o);
  CHECK(mm.impact_speed_mps() == 0.0);
  CHECK(mm.contact_time_s() == o.release_time_s);
  // Work balance from rest: m g z = kappa lam (z - lam (1 - exp(-z/lam))). Root by bisection.
  const double m = o.scene.mass_kg(), g = o.scene.gravity_mps2, lam = o.scene.drag_length_m, k = o.kappa_n_per_m;
  auto work = [&](double z) { return k * lam * (z + lam * std::expm1(-z / lam)) - m * g * z; };
  double lo = 1e-6, hi = lam;
  REQUIRE(work(lo) < 0);
  REQUIRE(work(hi) > 0);
  for (int i = 0; i < 200; ++i) (work(0.5 * (lo + hi)) < 0 ? lo : hi) = 0.5 * (lo + hi);
  CHECK(mm.z_max_m() == Approx(lo).margin(1e-11));  // RK4 at 1 us: see "obeys the drag law"
  // Small depth: z - lam(1 - e^{-z/lam}) = z^2/(2 lam) - z^3/(6 lam^2) + ..., so
  // z = z0 (1 + z0 / (3 lam)) + O(z0^3 / lam^2) with z0 = 2 m g / kappa.
  const double z0 = 2 * m * g / k;
  CHECK(std::abs(mm.z_max_m() - z0 * (1 + z0 / (3 * lam))) < z0 * z0 * z0 / (lam * lam));
}

TEST_CASE("Simulator: a bed too weak to hold the sphere stops it at the floor") {
  SimOptions o = drop_options();
  SECTION("no drag: the closed form of uniform acceleration") {
    o.gamma_kg_per_m = 0;
    o.kappa_n_per_m = 0;
    const MotionModel mm(o);
    const double v0 = mm.impact_speed_mps(), g = o.scene.gravity_mps2, D = o.scene.bed_depth_m;
    CHECK(mm.z_max_m() == D);
    // RK4 is exact for a constant acceleration; the floor event is bisected to 1e-18 s.
    CHECK(mm.stop_time_s() - mm.contact_time_s() == Approx((std::sqrt(v0 * v0 + 2 * g * D) - v0) / g).margin(1e-12));
  }
  SECTION("kappa lam < m g: gravity wins at every depth") {
    o.kappa_n_per_m = 0.5 * o.scene.mass_kg() * o.scene.gravity_mps2 / o.scene.drag_length_m;
    o.gamma_kg_per_m = 0.5;  // slow, but never stopping
    o.duration_s = 3.0;
    const MotionModel mm(o);
    CHECK(mm.z_max_m() == o.scene.bed_depth_m);
    CHECK(mm.stop_time_s() > mm.contact_time_s());
  }
}

TEST_CASE("Simulator: scene JSON errors name the key, the file and the byte") {
  const std::string good = R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"scene":{"bed_radius_m":0.2},
                               "receivers":[{"gain":1.1}]})";
  CHECK(parse_sim_scene(good, "s.json").scene.bed_radius_m == 0.2);
  auto data_error = [](const std::string& text) {
    return message_of<DataError>([&] { parse_sim_scene(text, "scene.json"); });
  };
  CHECK(data_error(R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"scene":{"bed_radus_m":0.2}})") ==
        "scene.json: unknown key 'scene.bed_radus_m'");
  CHECK_THAT(data_error(R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"snr":3})"),
             Catch::Contains("unknown key 'snr'"));
  CHECK_THAT(data_error(R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"receivers":[{},{"gian":1}]})"),
             Catch::Contains("unknown key 'receivers[1].gian'"));
  CHECK_THAT(data_error(R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"scene":{"gravity_mps2":"9.81"}})"),
             Catch::Contains("'scene.gravity_mps2' must be a number"));
  CHECK_THAT(data_error(R"({"geometry":{"tx":[1,0],"rx":[[1,0.2,1]]}})"), Catch::Contains("'geometry.tx'"));
  CHECK_THAT(data_error(R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"seed":-3})"), Catch::Contains("'seed'"));
  CHECK_THAT(data_error(R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1]]},"sample_type":"int32"})"),
             Catch::Contains("'sample_type'"));
  const std::string syntax = data_error("{\"duration_s\": 0.4,,}");
  CHECK_THAT(syntax, Catch::StartsWith("scene.json: JSON syntax error at byte 20"));
  CHECK_THAT(message_of<DataError>([] { load_sim_scene("/nonexistent/scene.json"); }),
             Catch::StartsWith("/nonexistent/scene.json: cannot open"));
}

TEST_CASE("Simulator: effective options round-trip through JSON") {
  SimOptions o = drop_options();
  o.seed = 0xfedcba9876543210ULL;
  o.sample_type = SampleType::Int16;
  o.lateral_velocity_mps = Vec3(0.1 / 3, -0.2, 0);
  o.description = "round \"trip\"";
  const SimOptions r = parse_sim_scene(to_scene_json(o), "effective");
  CHECK(to_scene_json(r) == to_scene_json(o));  // every field, shortest round-trip doubles
  CHECK(r.seed == o.seed);
  CHECK(r.lateral_velocity_mps.x() == o.lateral_velocity_mps.x());
}

TEST_CASE("Simulator: bad ranges are rejected naming the field") {
  struct Case {
    std::function<void(SimOptions&)> edit;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](SimOptions& o) { o.snr_db = 500; }, "sim.snr_db"},
      {[](SimOptions& o) { o.sample_rate_hz = 0; }, "sim.sample_rate_hz"},
      {[](SimOptions& o) { o.carrier_frequency_hz = -1; }, "sim.carrier_frequency_hz"},
      {[](SimOptions& o) { o.duration_s = 4000; }, "sim.duration_s"},
      {[](SimOptions& o) { o.release_time_s = o.duration_s; }, "sim.release_time_s"},
      {[](SimOptions& o) { o.amplitude_v = 0; }, "sim.amplitude_v"},
      {[](SimOptions& o) { o.gamma_kg_per_m = -0.1; }, "sim.gamma_kg_per_m"},
      {[](SimOptions& o) { o.kappa_n_per_m = NAN; }, "sim.kappa_n_per_m"},
      {[](SimOptions& o) { o.lateral_velocity_mps.y() = INFINITY; }, "sim.lateral_velocity_mps[1]"},
      {[](SimOptions& o) { o.int16_scale_v = -1; }, "sim.int16_scale_v"},
      {[](SimOptions& o) { o.truth_decimation = 0; }, "sim.truth_decimation"},
      {[](SimOptions& o) { o.receivers.pop_back(); }, "sim.receivers count"},
      {[](SimOptions& o) { o.receivers[1].gain = 0; }, "sim.receivers[1].gain"},
      {[](SimOptions& o) { o.receivers[0].skew_deg = 45; }, "sim.receivers[0].skew_deg"},
      {[](SimOptions& o) { o.receivers[2].dc_q = NAN; }, "sim.receivers[2].dc_q"},
      {[](SimOptions& o) { o.geometry.rx.clear(), o.receivers.clear(); }, "geometry.rx"},
      {[](SimOptions& o) { o.geometry.rx[1] = o.geometry.rx[0]; }, "geometry.rx[1]"},
      {[](SimOptions& o) { o.scene.gravity_mps2 = 0; }, "scene.gravity_mps2"},
      {[](SimOptions& o) { o.scene.bed_refractive_index = 0.9; }, "scene.bed_refractive_index"},
  };
  REQUIRE_NOTHROW(drop_options().validate());
  for (const Case& c : cases) {
    SimOptions o = drop_options();
    c.edit(o);
    const std::string msg = message_of<ConfigError>([&] { o.validate(); });
    INFO(msg);
    CHECK_THAT(msg, Catch::StartsWith(c.field));
  }
  // simulate_to_file validates before it creates anything.
  SimOptions o = drop_options();
  o.snr_db = 500;
  const std::string path = temp_file("bad_range");
  CHECK_THROWS_AS(simulate_to_file(o, path, Provenance{}, true), ConfigError);
  CHECK_THROWS_WITH(simulate_to_file(o, path, Provenance{}, true), Catch::StartsWith("sim.snr_db"));
  CHECK_FALSE(std::filesystem::exists(path));
}

TEST_CASE("Simulator: the bundled scene stops inside the bed within the recording") {
  const SimOptions o = test::bundled_sim();
  REQUIRE_NOTHROW(o.validate());
  const MotionModel mm(o);
  CHECK(mm.contact_time_s() < o.duration_s);
  CHECK(mm.stop_time_s() > mm.contact_time_s());
  CHECK(mm.stop_time_s() < o.duration_s - 0.02);  // some rest after the stop, for the fits
  CHECK(mm.z_max_m() > 0.02);
  CHECK(mm.z_max_m() < 0.15);
  CHECK(mm.z_max_m() < o.scene.bed_depth_m);  // stopped by the beads, not the floor
}

TEST_CASE("Simulator: IQ noise matches the SNR") {
  SimOptions o = drop_options();
  o.duration_s = 1.0;
  o.release_time_s = 0.99;  // 19800 samples at rest: the signal is constant, the spread is noise
  o.snr_db = 20;
  const std::string path = temp_file("noise");
  simulate_to_file(o, path, Provenance::current("test"), true);
  RecordingReader rec(path);
  const std::size_t R = 3, N = 19800;
  std::vector<double> x(N * R * 2);
  rec.read(0, N, x.data());
  const double sigma = o.amplitude_v / std::sqrt(2 * std::pow(10.0, o.snr_db / 10));
  for (std::size_t c = 0; c < R * 2; ++c) {
    double s1 = 0, s2 = 0;
    for (std::size_t n = 0; n < N; ++n) s1 += x[n * R * 2 + c];
    for (std::size_t n = 0; n < N; ++n) s2 += std::pow(x[n * R * 2 + c] - s1 / N, 2);
    // A sample std of N Gaussian values has relative spread 1/sqrt(2N) = 0.5 %: 3 % is 6 of them.
    CHECK(std::sqrt(s2 / (N - 1)) == Approx(sigma).epsilon(0.03));
  }
  std::filesystem::remove(path);
}

TEST_CASE("Simulator: noise-free IQ lies on the receiver's ellipse") {
  SimOptions o = drop_options();
  o.snr_db = 400;  // sigma ~ 1e-20 V: below float32 rounding
  o.truth_decimation = 1;
  o.lateral_velocity_mps = Vec3(0.02, 0.01, 0);
  const std::string path = temp_file("ellipse");
  simulate_to_file(o, path, Provenance::current("test"), true);
  RecordingReader rec(path);
  const Truth truth = rec.read_truth();
  const std::size_t R = 3, N = rec.info().num_samples;
  REQUIRE(truth.time_s.size() == N);
  CHECK(truth.impact_speed_mps == Approx(MotionModel(o).impact_speed_mps()));
  std::vector<double> x(N * R * 2);
  rec.read(0, N, x.data());
  const double lambda = wavelength_m(o.carrier_frequency_hz, o.scene), A = o.amplitude_v;
  const Vec3 p0 = o.scene.initial_position_m, tx = o.geometry.tx;
  double worst_model = 0, worst_ellipse = 0;
  for (std::size_t k = 0; k < R; ++k) {
    const SimReceiver& r = o.receivers[k];
    const double psi = r.skew_deg * M_PI / 180;
    CHECK(truth.gain[k] == r.gain);
    CHECK(truth.skew_rad[k] == Approx(psi));
    CHECK(truth.dc_i_v[k] == Approx(r.dc_i * A));
    CHECK(truth.dc_q_v[k] == Approx(r.dc_q * A));
    const Vec3 rx = o.geometry.rx[k];
    for (std::size_t n = 0; n < N; ++n) {
      const Vec3 p = truth.position_m[n];
      const double a = A * (p0 - tx).norm() * (p0 - rx).norm() / ((p - tx).norm() * (p - rx).norm());
      const double phi = 2 * M_PI * truth.path_m[n * R + k] / lambda + r.phase0_rad;
      const double I = x[(n * R + k) * 2], Q = x[(n * R + k) * 2 + 1];
      worst_model = std::max({worst_model, std::abs(I - a * std::cos(phi) - r.dc_i * A),
                              std::abs(Q - r.gain * a * std::sin(phi + psi) - r.dc_q * A)});
      // Phase-free: c = cos(phi), s = sin(phi + psi) give sin(phi) = (s - c sin psi) / cos psi.
      const double c = (I - r.dc_i * A) / a, s = (Q - r.dc_q * A) / (r.gain * a);
      const double sn = (s - c * std::sin(psi)) / std::cos(psi);
      worst_ellipse = std::max(worst_ellipse, std::abs(c * c + sn * sn - 1));
    }
  }
  // float32 storage rounds |v| < 1 V to 6e-8 V; the phase recomputed from the stored path
  // (~3 m / 3 cm = 100 cycles) agrees to 1e-13 rad. The ellipse residual divides by a*g*cos psi.
  CHECK(worst_model < 2e-7);
  CHECK(worst_ellipse < 2e-6);
  std::filesystem::remove(path);
}

TEST_CASE("Simulator: int16 scale maps the largest sample near 30000 counts") {
  SimOptions o = drop_options();
  o.sample_type = SampleType::Int16;
  const std::string path = temp_file("int16");
  simulate_to_file(o, path, Provenance::current("test"), true);
  RecordingReader rec(path);
  const double scale = rec.info().scale;
  const std::size_t R = 3, N = rec.info().num_samples;
  std::vector<double> x(N * R * 2);
  rec.read(0, N, x.data());
  double peak = 0;
  for (double v : x) peak = std::max(peak, std::abs(v) / scale);
  // The scale puts the noise-free peak plus 5 sigma at 30000; the observed peak is that
  // peak plus the largest noise near it (about 4 sigma over ~1e4 cycles): just below 30000,
  // and within 5 % unless the noise is improbably negative at every crest.
  CHECK(peak <= 30000.5);
  CHECK(peak > 28500);
  std::filesystem::remove(path);
}

TEST_CASE("Simulator: the bundled recording matches its scene") {
  const std::string h5 = RADAR_SOURCE_DIR "/data-samples/drop_h20cm.h5";
  const SimOptions o = test::bundled_sim();
  RecordingReader rec(h5);
  const Truth truth = rec.read_truth();
  const MotionModel mm(o);
  // Exact copies of the same computation: a mismatch means the .h5 is stale (data-samples/README.md).
  CHECK(truth.impact_speed_mps == mm.impact_speed_mps());
  CHECK(truth.z_max_m == mm.z_max_m());
  CHECK(truth.stop_time_s == mm.stop_time_s());
  CHECK(rec.info().num_samples == static_cast<std::size_t>(std::llround(o.duration_s * o.sample_rate_hz)));
}

TEST_CASE("Simulator: the scene's declarations parse, round-trip, and bad ones name the key") {
  const std::string head = R"({"geometry":{"tx":[1,0,1],"rx":[[1,0.2,1],[1,-0.2,1],[1,0,0.7]]},"scene":)";
  const SimOptions o = parse_sim_scene(
      head + R"({"receiver_constants":[{"gain":1.1,"skew_deg":4},null,{"gain":0.9,"skew_deg":-3}],)"
             R"("bed_index_model":"estimate","lateral_drift":true}})",
      "scene.json");
  REQUIRE(o.scene.receiver_constants.size() == 3);
  CHECK(o.scene.receiver_constants[0]->gain == 1.1);
  CHECK(o.scene.receiver_constants[0]->skew_rad == Approx(4 * M_PI / 180).epsilon(1e-15));
  CHECK_FALSE(o.scene.receiver_constants[1]);
  CHECK(o.scene.bed_index_model == "estimate");
  CHECK(o.scene.lateral_drift);
  o.validate();
  const SimOptions r = parse_sim_scene(to_scene_json(o), "effective");
  REQUIRE(r.scene.receiver_constants.size() == 3);
  CHECK(r.scene.receiver_constants[2]->skew_rad == Approx(o.scene.receiver_constants[2]->skew_rad).epsilon(1e-15));
  CHECK_FALSE(r.scene.receiver_constants[1]);
  CHECK(r.scene.bed_index_model == "estimate");
  CHECK(r.scene.lateral_drift);

  const auto data_error = [&](const std::string& scene) {
    return test::thrown_message<DataError>([&] { parse_sim_scene(head + scene + "}", "scene.json"); });
  };
  CHECK(data_error(R"({"lateral_drfit":true})") == "scene.json: unknown key 'scene.lateral_drfit'");
  CHECK_THAT(data_error(R"({"lateral_drift":1})"), Catch::Contains("'scene.lateral_drift' must be true or false"));
  CHECK_THAT(data_error(R"({"bed_index_model":2})"), Catch::Contains("'scene.bed_index_model' must be a string"));
  CHECK_THAT(data_error(R"({"receiver_constants":{"gain":1}})"),
             Catch::Contains("'scene.receiver_constants' must be an array"));
  CHECK_THAT(data_error(R"({"receiver_constants":[null,{"gain":1}]})"),
             Catch::Contains("'scene.receiver_constants[1]' must contain 'gain' and 'skew_deg'"));
  CHECK_THAT(data_error(R"({"receiver_constants":[{"gain":1,"skew_deg":0,"dc_i":0}]})"),
             Catch::Contains("unknown key 'scene.receiver_constants[0].dc_i'"));

  const auto config_error = [&](const std::string& scene) {
    return test::thrown_message<ConfigError>([&] { parse_sim_scene(head + scene + "}", "scene.json").validate(); });
  };
  CHECK_THAT(config_error(R"({"receiver_constants":[null,null]})"),
             Catch::Contains("scene.receiver_constants count") && Catch::Contains("number of receivers (3)"));
  CHECK_THAT(config_error(R"({"receiver_constants":[null,{"gain":0,"skew_deg":0},null]})"),
             Catch::Contains("scene.receiver_constants[1].gain"));
  CHECK_THAT(config_error(R"({"receiver_constants":[null,null,{"gain":1,"skew_deg":50}]})"),
             Catch::Contains("scene.receiver_constants[2].skew_deg"));
  CHECK_THAT(config_error(R"({"bed_index_model":"unknown"})"),
             Catch::Contains("scene.bed_index_model") && Catch::Contains("known or estimate"));
}
