// The estimator ladder end to end: one simulated drop through each rung of the pipeline,
// each checked against the truth with a tolerance from its own bound; and processing on two
// threads at once equals processing on one.
#include <catch2/catch.hpp>

#include <cmath>
#include <thread>

#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

struct Drop {
  test::TempDir tmp{"radar-test-rungs"};
  std::string file = tmp.file("drop.h5");
  Truth truth;
  explicit Drop(const SimOptions& o) {
    simulate_to_file(o, file, Provenance::current("test"), false);
    truth = RecordingReader(file).read_truth();
  }
};

const Drop& nominal() {
  static const Drop d(test::sample_scene(0.2, 301));
  return d;
}

}  // namespace

TEST_CASE("Pipeline: every rung recovers the nominal drop within its own bound") {
  const Drop& d = nominal();
  struct Rung {
    const char* name;
    void (*edit)(ProcessOptions&);
    double speed_tol_mps, z_tol_m;
  };
  // Tolerances: the default rungs sit ~1e-5 m/s and ~10 um from the truth here (sigma 5e-6
  // m/s, per-sample z bound 50 um smoothed 13x); the increments and the low-pass change the
  // phase by far less than the noise; g free multiplies the speed sigma by ~6 (contact beyond
  // the window, 192/12 in variance at the window's end); Doppler-aided unwrapping picks the
  // same cycles at 33 dB; the closed form solves the same equations as Gauss-Newton (no bed
// here); the batch solve is held to its parabola's far smaller sigma; the
  // RTS smoother to the default's (its white-jerk prior smooths about as much as the window).
  const Rung rungs[] = {
      {"default", [](ProcessOptions&) {}, 1e-4, 5e-5},
      {"increments", [](ProcessOptions& o) { o.phase.method = PhaseOptions::Method::Increments; }, 1e-4, 5e-5},
      {"std atan2", [](ProcessOptions& o) { o.phase.arctan = PhaseOptions::Arctan::Std; }, 1e-4, 5e-5},
      {"iq low-pass", [](ProcessOptions& o) { o.iq_decimation = 20; }, 1e-4, 5e-5},
      {"doppler", [](ProcessOptions& o) { o.doppler = true; }, 1e-4, 5e-5},
      {"g free", [](ProcessOptions& o) { o.impact.gravity = ImpactFitOptions::Gravity::Free; }, 3e-4, 5e-5},
      {"taubin start", [](ProcessOptions& o) { o.iq.algebraic = AlgebraicFit::Taubin; }, 1e-4, 5e-5},
      {"accurate", [](ProcessOptions& o) { o.locate.mode = LocateOptions::Mode::Accurate; }, 1e-4, 5e-5},
      {"closed form", [](ProcessOptions& o) { o.locate.mode = LocateOptions::Mode::ClosedForm; }, 1e-4, 5e-5},
      {"batch", [](ProcessOptions& o) { o.batch = true; }, 5e-5, 2e-5},
      {"rts", [](ProcessOptions& o) { o.rts = true; }, 1e-4, 5e-5},
  };
  for (const auto& r : rungs) {
    ProcessOptions o;
    r.edit(o);
    const ProcessResult res = process_recording(d.file, o);
    INFO(r.name << ": " << res.impact.method);
    REQUIRE(res.impact.found);
    CHECK(std::abs(res.impact.speed_mps - d.truth.impact_speed_mps) < r.speed_tol_mps);
    CHECK(res.impact.speed_sigma_mps > 0);
    CHECK(test::z_rmse_m(res.trajectory, d.truth) < r.z_tol_m);
  }
}

TEST_CASE("Pipeline: the Doppler rung unwraps a long run in pieces joined in rest, in bounded memory") {
  // 1.5 s of rest before the drop: pieces of 2^18 samples (1.3 s), then the motion's segment,
  // each continuing the last; at 10 dB a bad join would show as a 2 pi step, 4.8 mm of path.
  SimOptions o = test::sample_scene(0.2, 304);
  o.release_time_s = 1.5, o.duration_s = 2.2, o.snr_db = 10;
  const Drop d(o);
  ProcessOptions po = ProcessOptions::preset(ProcessOptions::Mode::Batch);  // as docs/processing.md uses it
  po.doppler = true;
  const ProcessResult r = process_recording(d.file, po);
  const double z = test::z_rmse_m(r.trajectory, d.truth);
  INFO("z RMSE " << z << " m");
  // The bench's 10 dB batch rung: 28 um and 0.1 mm/s; a slipped join would move the rest's
  // reference and every height after it by millimetres.
  CHECK(z < 1e-4);
  CHECK(std::abs(r.impact.speed_mps - d.truth.impact_speed_mps) < 5e-4);
}

TEST_CASE("Pipeline: the phase rungs give the default's answer to far below the noise") {
  const Drop& d = nominal();
  const ProcessResult a = process_recording(d.file, ProcessOptions{});
  ProcessOptions inc;
  inc.phase.method = PhaseOptions::Method::Increments;
  const ProcessResult b = process_recording(d.file, inc);
  REQUIRE(a.trajectory.size() == b.trajectory.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.trajectory.size(); ++i)
    worst = std::max(worst, std::abs(a.trajectory.position_m[i].z() - b.trajectory.position_m[i].z()));
  // The increments are re-anchored every 4096 samples with at most 4096 * 2.3e-9 rad of
  // approximation error: 1e-5 rad, i.e. 5e-8 m of path, divided by |dd/dz| ~ 1.
  CHECK(worst < 1e-7);
}

TEST_CASE("Pipeline: two threads processing at once get exactly the one-thread result") {
  const Drop& d = nominal();
  const ProcessResult one = process_recording(d.file, ProcessOptions{});
  ProcessResult r[2];
  std::thread t0([&] { r[0] = process_recording(d.file, ProcessOptions{}); });
  std::thread t1([&] { r[1] = process_recording(d.file, ProcessOptions{}); });
  t0.join(), t1.join();
  for (const auto& x : r) {
    CHECK(x.impact.speed_mps == one.impact.speed_mps);  // bit for bit: no shared state but the FFTW planner lock
    REQUIRE(x.trajectory.size() == one.trajectory.size());
    bool same = true;
    for (std::size_t i = 0; i < x.trajectory.size(); ++i) same = same && x.trajectory.position_m[i] == one.trajectory.position_m[i];
    CHECK(same);
  }
}

TEST_CASE("Pipeline: the scene's declared motion model is the default, and an explicit one wins") {
  SimOptions o = test::sample_scene(0.1, 302);
  o.scene.motion_model = "free";
  const Drop d(o);
  CHECK(RecordingReader(d.file).info().scene.motion_model == "free");  // stored in /scene
  CHECK(process_recording(d.file, ProcessOptions{}).motion_model == "free");
  ProcessOptions vertical;
  vertical.motion_model = ProcessOptions::Motion::Vertical;
  CHECK(process_recording(d.file, vertical).motion_model == "vertical");
  o.scene.motion_model = "sideways";
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("scene.motion_model") && Catch::Contains("planar"));
  o.scene.motion_model = "planar", o.scene.plane_azimuth_deg = 200;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("scene.plane_azimuth_deg"));
}

TEST_CASE("Pipeline: a declared planar motion is solved in its plane, better than in 3-D") {
  // Drifting along y at 20 mm/s: across the antennas' line of sight, which the one-sided
  // geometry resolves worst; the plane (azimuth 90 deg) removes x, which z is tied to.
  SimOptions o = test::sample_scene(0.2, 303);
  o.lateral_velocity_mps = Vec3(0, 0.02, 0);
  o.scene.motion_model = "planar", o.scene.plane_azimuth_deg = 90;
  const Drop d(o);
  CHECK(RecordingReader(d.file).info().scene.plane_azimuth_deg == 90);  // stored in /scene
  const ProcessResult planar = process_recording(d.file, ProcessOptions{});
  ProcessOptions free_opt;
  free_opt.motion_model = ProcessOptions::Motion::Free;
  const ProcessResult free3d = process_recording(d.file, free_opt);
  CHECK(planar.motion_model == "planar");
  const double zp = test::z_rmse_m(planar.trajectory, d.truth), zf = test::z_rmse_m(free3d.trajectory, d.truth);
  INFO("z RMSE planar " << zp << " m, free " << zf << " m");
  // Measured 4-5 um against 36-47 um: the bound's ratio (crb) is ~8; hold it to 3.
  CHECK(zp < 15e-6);
  CHECK(zp * 3 < zf);
  CHECK(planar.crb_z_sigma_m < free3d.crb_z_sigma_m);
  CHECK(std::abs(planar.impact.speed_mps - d.truth.impact_speed_mps) < 1e-4);
  ProcessOptions batch = ProcessOptions::preset(ProcessOptions::Mode::Batch);
  CHECK_THROWS_WITH(process_recording(d.file, batch), Catch::Contains("planar") && Catch::Contains("--mode fast"));
}
