// End to end: simulate a scene with known truth, process it, compare.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "libradar/base/errors.h"
#include "libradar/files/result_file.h"
#include "libradar/fit/impact_fit.h"
#include "libradar/process/online_recording.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

SimOptions scene(double height_m, std::uint64_t seed) {
  SimOptions o = test::sample_scene(height_m, seed);
  o.truth_decimation = 5;
  return o;
}

struct Outcome {
  ProcessResult result;
  Truth truth;
  double z_rmse_m = 0;  // over the motion, against /truth
};

Outcome run(const SimOptions& o, const ProcessOptions& po = ProcessOptions{}) {
  test::TempDir tmp("radar-test-pipeline");
  const std::string rec = tmp.file("run.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  Outcome out;
  out.result = process_recording(rec, po);
  RecordingReader rd(rec);
  out.truth = rd.read_truth();
  out.z_rmse_m = test::z_rmse_m(out.result.trajectory, out.truth);
  return out;
}

// The lab's requirement is 0.5 % (0.0025 m/s below 0.5 m/s) and 0.5 mm; the pipeline is held
// five times tighter: with g known the fit's statistical error is ~1e-4 m/s (12 sigma^2 /
// N T^2) and systematic height errors of tens of micrometres add g dz / v.
void check_impact(const Outcome& o) {
  REQUIRE(o.result.impact.found);
  const double v = o.result.impact.speed_mps, vt = o.truth.impact_speed_mps;
  if (vt >= 0.5)
    CHECK(std::abs(v - vt) < 1e-3 * vt);
  else
    CHECK(std::abs(v - vt) < 5e-4);
  CHECK(o.z_rmse_m < 1e-4);
}

}  // namespace

TEST_CASE("Pipeline: sim then process recovers the impact speed and the trajectory, several heights and seeds") {
  for (double h : {0.05, 0.3})
    for (std::uint64_t seed : {101u, 102u}) {
      INFO("height " << h << " seed " << seed);
      check_impact(run(scene(h, seed)));
    }
}

TEST_CASE("Pipeline: release at the surface gives a speed near zero and the penetration") {
  for (std::uint64_t seed : {103u, 104u}) {
    INFO("seed " << seed);
    const Outcome o = run(scene(0.0, seed));
    check_impact(o);
    CHECK(o.result.motion_model == "vertical");  // short arcs: only the joint fit determines gain and skew
  }
}

// /trajectory/z_error_modes_m: each error source's height pattern, compressed (docs/format.md).
// A pattern's square at a sample is a part of that height's variance, so the modes' squares
// summed can never exceed position_sigma_m's z (a truncated sum of the sources' squares);
// they must span the impact fit's window and the penetration, for the drag fit.
TEST_CASE("Pipeline: the heights' error modes span the fall's fit and the penetration, within each height's sigma") {
  const Outcome o = run(scene(0.1, 105));
  const Trajectory& tr = o.result.trajectory;
  REQUIRE(!tr.z_error_modes_m.empty());
  const std::size_t n = tr.z_error_modes_m.front().size();
  const auto [w0, w1] = fit_window(tr, o.result.impact);
  CHECK(tr.z_error_first <= w0);
  CHECK(tr.time_s[tr.z_error_first + n - 1] >= std::min(o.truth.stop_time_s, tr.time_s.back()));
  double systematic2 = 0, total2 = 0;
  for (std::size_t j = 0; j < n; ++j) {
    double m2 = 0;
    for (const auto& mode : tr.z_error_modes_m) m2 += mode[j] * mode[j];
    const double s = tr.position_sigma_m[tr.z_error_first + j].z();
    CHECK(m2 <= s * s * (1 + 1e-12));
    systematic2 += m2, total2 += s * s;
  }
  // Not nothing: here they are 16 % of the heights' variance over the span (the rest is the
  // smoothed noise); whether they are the right size is the drag fit's coverage test
  // (tests/libradar/fit/test_drag_coverage.cpp: kappa's pulls 1.35 without them).
  CHECK(systematic2 > 0.01 * total2);
}

TEST_CASE("Pipeline: int16 recordings and low SNR") {
  SimOptions o = scene(0.15, 105);
  o.sample_type = SampleType::Int16;
  o.snr_db = 28;
  check_impact(run(o));
}

TEST_CASE("Pipeline: lateral drift is detected and modelled as a drift") {
  SimOptions o = scene(0.2, 106);
  o.lateral_velocity_mps = Vec3(0.01, -0.005, 0);
  const Outcome out = run(o);
  // The vertical model misfits; the free 3-D solve's lateral positions follow a line, and z on
  // that line fits: lateral motion explains it (the free solve alone would leave z with the
  // one-sided geometry's lateral GDOP, ~7, measured 0.1 mm).
  CHECK(out.result.motion_model == "vertical+drift");
  const auto& notes = out.result.diagnostics;
  CHECK(std::any_of(notes.begin(), notes.end(),
                    [](const std::string& d) { return d.find("a constant lateral drift explains it") != std::string::npos; }));
  REQUIRE(out.result.impact.found);
  CHECK(std::abs(out.result.impact.speed_mps - out.truth.impact_speed_mps) < 3 * out.result.impact.speed_sigma_mps);
  CHECK(out.result.lateral_drift_mps.x() == Approx(0.01).margin(3 * out.result.lateral_drift_sigma_mps.x()));
  INFO("z RMSE " << out.z_rmse_m << " m");
  CHECK(out.z_rmse_m < 3e-5);
}

TEST_CASE("Pipeline: a vertical drop at 12 dB stays vertical on the fast path, lateral drift is still detected") {
  // The z-only solve's noise model under-predicts by up to 2.2x (vertical.max_reduced_chi2):
  // at 12 dB that once read as 46 um of misfit and solved the drop in 3-D, its impact sigma 8x.
  SimOptions o = scene(0.2, 5);
  o.snr_db = 12;
  ProcessOptions fast = ProcessOptions::preset(ProcessOptions::Mode::Fast);
  fast.motion_model = ProcessOptions::Motion::Auto;
  const Outcome v = run(o, fast);
  CHECK(v.result.motion_model == "vertical");
  CHECK(v.result.vertical_reduced_chi2 > 1.2);  // what the rule is for: beyond 1, within 3
  CHECK(v.result.vertical_reduced_chi2 < 3);
  REQUIRE(v.result.impact.found);
  // 3 sigma of the vertical solve's impact fit (5.6e-5 m/s at 12 dB).
  CHECK(std::abs(v.result.impact.speed_mps - v.truth.impact_speed_mps) < 3 * v.result.impact.speed_sigma_mps);
  o.lateral_velocity_mps = Vec3(0.01, 0, 0);  // 1 cm/s: reduced chi-square ~33 at 12 dB
  CHECK(run(o, fast).result.motion_model == "vertical+drift");
}

TEST_CASE("Pipeline: a declared bed index is applied inside the bed") {
  SimOptions o = scene(0.2, 107);
  o.scene.bed_refractive_index = 1.03;
  const Outcome out = run(o);
  check_impact(out);
  // Ignoring n = 1.03 would read ~3 mm of false depth at 9 cm (DESIGN.md §3).
  CHECK(out.z_rmse_m < 1e-4);
}

TEST_CASE("Pipeline: reading in small blocks gives exactly the batch result") {
  const SimOptions o = scene(0.1, 108);
  ProcessOptions small;
  small.read_samples = 1000;
  const Outcome a = run(o), b = run(o, small);
  CHECK(a.result.impact.speed_mps == b.result.impact.speed_mps);
  REQUIRE(a.result.trajectory.size() == b.result.trajectory.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.result.trajectory.size(); ++i)
    worst = std::max(worst, (a.result.trajectory.position_m[i] - b.result.trajectory.position_m[i]).norm());
  INFO("largest difference " << worst << " m");
  // The same arithmetic on every sample, whatever the read size, but for the FFT smoothing,
  // whose plans FFTW may choose differently from one call to the next: rounding (1e-16 m of
  // path times a GDOP of ~10) is all that may differ.
  CHECK(worst < 1e-12);
}

TEST_CASE("Pipeline: one thread and two give the same result, bit for bit") {
  const SimOptions o = scene(0.1, 109);
  for (auto mode : {ProcessOptions::Mode::Fast, ProcessOptions::Mode::Accurate}) {
    ProcessOptions one = ProcessOptions::preset(mode), two = one;
    one.num_threads = 1, two.num_threads = 2;
    const Outcome a = run(o, one), b = run(o, two);
    CHECK(a.result.impact.speed_mps == b.result.impact.speed_mps);
    CHECK(a.result.impact.speed_sigma_mps == b.result.impact.speed_sigma_mps);
    REQUIRE(a.result.trajectory.size() == b.result.trajectory.size());
    std::size_t differ = 0;  // the threads read ahead and fit receivers side by side: nothing else changes
    for (std::size_t i = 0; i < a.result.trajectory.size(); ++i)
      differ += a.result.trajectory.position_m[i] != b.result.trajectory.position_m[i];
    CHECK(differ == 0);
    for (std::size_t k = 0; k < a.result.iq.size(); ++k) CHECK(a.result.iq[k].gain == b.result.iq[k].gain);
  }
}

TEST_CASE("Pipeline: a long rest is scanned in coarse blocks and only the motion's read finely") {
  SimOptions o = scene(0.1, 110);
  o.release_time_s = 1.5, o.duration_s = 2.2;  // 1.5 s of rest before the drop, 0.4 s after it
  ProcessOptions coarse;
  coarse.fine_means_max_samples = 0;  // every recording takes the coarse scan
  const Outcome a = run(o), b = run(o, coarse);
  // Both find the same motion (to a block) and the same answer: the fine means cover the
  // motion and 0.1 s of rest each side, which is all the fits and the noise estimate need.
  CHECK(b.result.motion.start_time_s == Approx(a.result.motion.start_time_s).margin(1e-4));
  CHECK(b.result.motion.stop_time_s == Approx(a.result.motion.stop_time_s).margin(1e-3));
  CHECK(std::abs(b.result.impact.speed_mps - b.truth.impact_speed_mps) < 1e-4);
  CHECK(b.z_rmse_m < 5e-5);
  CHECK(std::abs(b.result.impact.speed_mps - a.result.impact.speed_mps) < 2e-5);  // a few sigma (5e-6 m/s)
}

TEST_CASE("Pipeline: no motion is a processing error naming the file") {
  SimOptions o = scene(0.1, 109);
  o.release_time_s = o.duration_s - 1e-3;  // still at rest until the very end
  test::TempDir tmp("radar-test-pipeline");
  const std::string rec = tmp.file("still.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  CHECK_THROWS_AS(process_recording(rec, ProcessOptions{}), ProcessingError);
  CHECK_THROWS_WITH(process_recording(rec, ProcessOptions{}), Catch::Contains("still.h5") && Catch::Contains("no motion"));
}

TEST_CASE("Pipeline: a scene's receiver constants give the circle fit by default and a better depth on short arcs") {
  SimOptions o = scene(0.0, 110);  // released at the surface into a stiff bed (the bench's
  o.kappa_n_per_m = 20;            // short-arc scene): arcs of 0.1-0.3 turns
  for (const SimReceiver& r : o.receivers) o.scene.receiver_constants.push_back(ReceiverConstants{r.gain, r.skew_deg * M_PI / 180});
  const Outcome declared = run(o);
  ProcessOptions estimate;  // the CLI's --estimate-iq
  estimate.scene_receiver_constants = false;
  const Outcome estimated = run(o, estimate);
  for (const ReceiverCorrection& c : declared.result.iq) CHECK(c.method == "constants");
  for (const ReceiverCorrection& c : estimated.result.iq) CHECK(c.method != "constants");
  INFO("z RMSE: scene's constants " << declared.z_rmse_m << " m, estimated " << estimated.z_rmse_m << " m");
  // docs/processing.md: the joint fit leaves the depth scale known to 0.5-1 mm on such arcs;
  // the circle fit with the calibrated constants to micrometres.
  CHECK(declared.z_rmse_m < 5e-5);
  CHECK(declared.z_rmse_m < 0.5 * estimated.z_rmse_m);
}

TEST_CASE("Pipeline: geometry override") {
  // The recording's stored geometry is ~2 cm off (a tape measure's error); the true one is
  // given as the options' geometry (what `radar process --geometry` does with a calibration).
  test::TempDir tmp("radar-test-pipeline");
  const SimOptions o = scene(0.2, 131);
  const std::string good = tmp.file("good.h5"), bad = tmp.file("bad.h5");
  simulate_to_file(o, good, Provenance::current("test"), false);
  std::filesystem::copy_file(good, bad);
  Geometry wrong = o.geometry;
  wrong.tx += Vec3(0.015, 0.0, -0.01);
  wrong.rx[0] += Vec3(0.0, 0.01, 0.02);
  wrong.rx[2] += Vec3(-0.02, 0.0, 0.0);
  test::mutate(bad, [&](h5::Node& f) {
    const h5::Node g = h5::open_group(f, "geometry");
    H5Ldelete(g.id(), "tx", H5P_DEFAULT);
    H5Ldelete(g.id(), "rx", H5P_DEFAULT);
    h5::write_doubles(g, "tx", wrong.tx.data(), {3});
    std::vector<double> rx;
    for (const Vec3& r : wrong.rx) rx.insert(rx.end(), {r.x(), r.y(), r.z()});
    h5::write_doubles(g, "rx", rx.data(), {3, 3});
  });
  REQUIRE(RecordingReader(bad).info().geometry.rx[2] == wrong.rx[2]);
  const Truth truth = RecordingReader(good).read_truth();
  ProcessOptions given;
  given.geometry = o.geometry;
  given.geometry_source = "calib.json";
  const ProcessResult reference = process_recording(good, ProcessOptions{});
  const ProcessResult fixed = process_recording(bad, given);
  const ProcessResult off = process_recording(bad, ProcessOptions{});
  // Every stage used the given geometry: the result is the unedited recording's, bit for bit.
  CHECK(fixed.trajectory.position_m == reference.trajectory.position_m);
  CHECK(fixed.impact.speed_mps == reference.impact.speed_mps);
  CHECK(fixed.geometry_source == "calib.json");
  CHECK(off.geometry_source == "recording");
  const double vt = truth.impact_speed_mps;
  const double z_fixed = test::z_rmse_m(fixed.trajectory, truth), z_off = test::z_rmse_m(off.trajectory, truth);
  INFO("speed error: given " << fixed.impact.speed_mps - vt << " m/s (sigma " << fixed.impact.speed_sigma_mps
       << "), stored " << off.impact.speed_mps - vt << " m/s; z RMSE given " << z_fixed << " m, stored " << z_off
       << " m (" << off.motion_model << " model)");
  // The impact fit's own sigma, with room for the smoothing's few um/s of systematic error
  // (README: fast mode 1e-5 m/s against a sigma of 5e-6).
  CHECK(std::abs(fixed.impact.speed_mps - vt) < 4 * fixed.impact.speed_sigma_mps);
  // One sample's Cramer-Rao bound through the smoothing's noise gain (0.075, docs/processing.md),
  // plus the few um its kinks at release and contact leave.
  CHECK(z_fixed < 0.075 * fixed.crb_z_sigma_m + 5e-6);
  // Measured: 2 cm off leaves 0.37 mm of height error (86x) and 3.7e-4 m/s of speed (50x).
  CHECK(z_off > 20 * z_fixed);
  CHECK(std::abs(off.impact.speed_mps - vt) > 10 * std::abs(fixed.impact.speed_mps - vt));

  // The online tracker too: the same drop, the same positions.
  OnlineTrackerOptions online;
  online.process.geometry = o.geometry;
  const OnlineRun a = track_recording_online(good, OnlineTrackerOptions{});
  const OnlineRun b = track_recording_online(bad, online);
  CHECK(b.result.trajectory.position_m == a.result.trajectory.position_m);
  CHECK(b.result.geometry_source == "options");

  // The result file says which geometry was used, and the options hold it.
  const std::string res = tmp.file("result.h5");
  write_result(res, fixed, Provenance::current("test", given.to_json()), bad, false);
  CHECK(read_result(res).geometry_source == "calib.json");
  CHECK(nlohmann::json::parse(given.to_json())["effective"]["geometry"]["rx"][2][0] == o.geometry.rx[2].x());

  // Another receiver count is refused, naming both counts.
  ProcessOptions four = given;
  four.geometry->rx.push_back(Vec3(1.5, 0.0, 1.0));
  CHECK_THAT(test::thrown_message<ConfigError>([&] { process_recording(bad, four); }),
             Catch::Contains("calib.json") && Catch::Contains("4 receivers") && Catch::Contains("bad.h5 has 3"));
  online.process = four;
  CHECK_THAT(test::thrown_message<ConfigError>([&] { track_recording_online(bad, online); }),
             Catch::Contains("4 receivers") && Catch::Contains("has 3"));
}
