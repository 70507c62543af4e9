// The drag law fitted to penetrations with known gamma and kappa: the law's own trajectory,
// and simulated runs through `radar process` (the lab's acceptance: gamma 5 %, kappa 10 %,
// z_max 1 mm).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/files/drag_io.h"
#include "libradar/files/result_file.h"
#include "libradar/fit/drag_fit.h"
#include "libradar/process/pipeline.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

// The simulator's motion sampled at 10 kHz, white noise of `noise_m` on the depth.
PenetrationData law_run(const SimOptions& o, double noise_m, std::uint64_t seed) {
  const MotionModel m(o);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  PenetrationData d;
  d.source = "law";
  for (double t = 0.0; t < o.duration_s; t += 1e-4) {
    d.time_s.push_back(t);
    d.depth_m.push_back(o.scene.contact_z_m() - m.at(t).position_m.z() + noise(rng));
  }
  d.impact_time_s = m.contact_time_s() + 2e-4;  // a free-fall fit's start values are close, not exact
  d.impact_speed_mps = m.impact_speed_mps() * 1.001;
  d.mass_kg = o.scene.mass_kg();
  d.gravity_mps2 = o.scene.gravity_mps2;
  d.drag_length_m = o.scene.drag_length_m;
  return d;
}

}  // namespace

TEST_CASE("DragFit: the law's own trajectory gives back gamma, kappa, z_max and the stop") {
  SimOptions o = test::sample_scene(0.2, 1);
  const MotionModel truth(o);
  const DragFitResult r = fit_drag(law_run(o, 5e-6, 7), DragFitOptions{});
  INFO(r.message);
  REQUIRE(r.ok);
  // 5 um of white noise on ~800 points: sigmas of a few 1e-5 of the values; 4 sigma allowed.
  CHECK(std::abs(r.gamma_kg_per_m - o.gamma_kg_per_m) < 4 * r.gamma_sigma);
  CHECK(std::abs(r.kappa_n_per_m - o.kappa_n_per_m) < 4 * r.kappa_sigma);
  CHECK(std::abs(r.z_max_m - truth.z_max_m()) < 4 * r.z_max_sigma_m + 1e-7);
  CHECK(std::abs(r.stop_time_s - truth.stop_time_s()) < 4 * r.stop_time_sigma_s + 1e-5);
  CHECK(std::abs(r.impact_speed_mps - truth.impact_speed_mps()) < 4 * r.impact_speed_sigma_mps);
  CHECK(r.gamma_sigma < 0.01 * r.gamma_kg_per_m);
  // 2 m/s into gamma 0.006 kg/m: drag 0.024 N at contact, below m g = 0.040 N: it speeds up first.
  CHECK(r.accelerating_phase == (o.scene.mass_kg() * o.scene.gravity_mps2 > o.gamma_kg_per_m * std::pow(truth.impact_speed_mps(), 2)));
  CHECK(r.accelerating_phase);
  o.gamma_kg_per_m = 0.05;  // 0.2 N at contact: it slows from the start
  CHECK_FALSE(fit_drag(law_run(o, 5e-6, 8), DragFitOptions{}).accelerating_phase);
}

TEST_CASE("DragFit: simulated runs through radar process meet the lab's 5 %, 10 % and 1 mm") {
  struct Case {
    double height_m, bed_index;
  };
  // Fall heights 0 to 0.27 m at 30 dB, one into a bed of index 1.02 declared in the scene. In
  // accurate mode (the joint IQ fit): a release at the surface barely moves the gamma term
  // (v < 0.4 m/s), and fast mode's trajectory leaves gamma's sigma at 4 %, accurate's at 1.4 %.
  for (const Case c : {Case{0.0, 1.0}, Case{0.07, 1.0}, Case{0.15, 1.02}, Case{0.27, 1.0}}) {
    test::TempDir tmp("radar-test-drag");
    SimOptions o = test::sample_scene(c.height_m, 40 + std::uint64_t(100 * c.height_m));
    o.snr_db = 30;
    o.scene.bed_refractive_index = c.bed_index;
    simulate_to_file(o, tmp.file("run.h5"), Provenance::current("test"), false);
    const ProcessResult pr = process_recording(tmp.file("run.h5"), ProcessOptions::preset(ProcessOptions::Mode::Accurate));
    write_result(tmp.file("result.h5"), pr, Provenance::current("test"), tmp.file("run.h5"), false);
    const DragFitResult r = fit_drag(penetration_from_result(tmp.file("result.h5")), DragFitOptions{});
    const MotionModel truth(o);
    INFO("height " << c.height_m << " m, bed index " << c.bed_index << ": " << r.message);
    CHECK(std::abs(r.gamma_kg_per_m / o.gamma_kg_per_m - 1) < 0.05);
    CHECK(std::abs(r.kappa_n_per_m / o.kappa_n_per_m - 1) < 0.10);
    CHECK(std::abs(r.z_max_m - truth.z_max_m()) < 1e-3);
    // And honest: within 4 of its own sigmas.
    CHECK(std::abs(r.gamma_kg_per_m - o.gamma_kg_per_m) < 4 * r.gamma_sigma);
    CHECK(std::abs(r.kappa_n_per_m - o.kappa_n_per_m) < 4 * r.kappa_sigma);
  }
}

TEST_CASE("DragFit: a depth scale known to 2 % only widens the sigmas instead of biasing them") {
  SimOptions o = test::sample_scene(0.1, 5);
  PenetrationData d = law_run(o, 5e-6, 11);
  const double h = o.scene.initial_position_m.z() - o.scene.contact_z_m();
  for (double& z : d.depth_m) z = (z + h) * 1.02 - h;  // every height scaled about the release: 2 %
  const DragFitResult blind = fit_drag(d, DragFitOptions{});
  d.depth_scale_sigma = 0.02;
  const DragFitResult told = fit_drag(d, DragFitOptions{});
  INFO(blind.message << "\n" << told.message);
  // Unaware, the scale error looks like physics, far outside the sigmas; told, within 2 of them.
  CHECK(std::abs(blind.kappa_n_per_m - o.kappa_n_per_m) > 10 * blind.kappa_sigma);
  CHECK(std::abs(told.kappa_n_per_m - o.kappa_n_per_m) < 2 * told.kappa_sigma);
  CHECK(std::abs(told.gamma_kg_per_m - o.gamma_kg_per_m) < 2 * told.gamma_sigma);
  CHECK(told.gamma_kg_per_m == Approx(blind.gamma_kg_per_m));  // the estimate is the same; its sigma is honest
}

TEST_CASE("DragFit: the trajectory's own sigmas carry an error common to every height into z_max's") {
  // What the default mode's result gives (no joint fit, so no depth scale): each height's
  // sigma, /trajectory/position_sigma_m. An error the whole run shares (a rest phase off by
  // 30 um of height) is as invisible to the residuals as a scale error.
  SimOptions o = test::sample_scene(0.1, 5);
  const MotionModel truth(o);
  PenetrationData d = law_run(o, 5e-6, 13);
  constexpr double kShift_m = 30e-6;
  for (double& z : d.depth_m) z += kShift_m;
  const DragFitResult blind = fit_drag(d, DragFitOptions{});
  d.depth_sigma_m.assign(d.time_s.size(), kShift_m);
  const DragFitResult told = fit_drag(d, DragFitOptions{});
  INFO(blind.message << "\n" << told.message);
  // 5 um of white noise over ~800 points leaves z_max a sigma well under 1 um: the 30 um
  // shift misses it by far more than 10 sigma; told, z_max's sigma holds the shift (within 2).
  CHECK(std::abs(blind.z_max_m - truth.z_max_m()) > 10 * blind.z_max_sigma_m);
  CHECK(std::abs(told.z_max_m - truth.z_max_m()) < 2 * told.z_max_sigma_m);
  CHECK(told.z_max_sigma_m < 2 * kShift_m);  // and no wider than the error it carries allows
  CHECK(told.z_max_m == Approx(blind.z_max_m));
}

TEST_CASE("DragFit: the depths' noise is taken out of their sigmas before they count as common") {
  // Depths with white noise only, each given a sigma of that noise: nothing is common to the
  // run, so z_max's sigma is the residuals' (20 um over ~800 points, correlated by nothing:
  // about 1 um). The noise's estimate at rest (~900 points after the stop) is off by
  // sqrt(2 / 900) = 5 % of its variance at 1 sigma, which leaves at most sqrt(2 x 0.05) = 0.3
  // of the sigma as "common" at 2 sigma: 6 um. Counted whole, the sigma is the noise's: 20 um.
  constexpr double kNoise_m = 20e-6;
  SimOptions o = test::sample_scene(0.1, 5);
  const MotionModel truth(o);
  PenetrationData d = law_run(o, kNoise_m, 17);
  d.depth_sigma_m.assign(d.time_s.size(), kNoise_m);
  const DragFitResult common = fit_drag(d, DragFitOptions{});
  DragFitOptions whole_opt;
  whole_opt.min_rest_points = 1000000;  // more than the rest has: the sigmas counted whole
  const DragFitResult whole = fit_drag(d, whole_opt);
  INFO(common.message << "\n" << whole.message);
  CHECK(whole.z_max_sigma_m > 0.8 * kNoise_m);
  CHECK(common.z_max_sigma_m < 0.3 * kNoise_m);
  CHECK(std::abs(common.z_max_m - truth.z_max_m()) < 3 * common.z_max_sigma_m);
  CHECK(common.z_max_m == Approx(whole.z_max_m));  // the estimate is the same; only its sigma
}

TEST_CASE("DragFit: the free-fall fit's impact speed, given with its sigma, holds the refined one") {
  SimOptions o = test::sample_scene(0.2, 1);
  const MotionModel truth(o);
  PenetrationData d = law_run(o, 20e-6, 21);
  const DragFitResult alone = fit_drag(d, DragFitOptions{});
  // The whole fall's fit knows the speed to 5e-6 m/s (docs/reliability.md): given so, the
  // refined speed's sigma can be no wider than that (information adds), and its value stays
  // within 3 of it of the truth, wherever the window alone put it.
  constexpr double kPriorSigma_mps = 5e-6;
  d.impact_speed_mps = truth.impact_speed_mps();
  d.impact_speed_sigma_mps = kPriorSigma_mps;
  const DragFitResult held = fit_drag(d, DragFitOptions{});
  INFO(alone.message << ", speed " << alone.impact_speed_mps << " +- " << alone.impact_speed_sigma_mps << "\n"
                     << held.message << ", speed " << held.impact_speed_mps << " +- " << held.impact_speed_sigma_mps);
  CHECK(alone.impact_speed_sigma_mps > 4 * kPriorSigma_mps);  // the window alone: 20 um of noise, 10 ms of fall
  CHECK(held.impact_speed_sigma_mps <= kPriorSigma_mps);
  CHECK(std::abs(held.impact_speed_mps - truth.impact_speed_mps()) < 3 * kPriorSigma_mps);
  CHECK(std::abs(held.gamma_kg_per_m - o.gamma_kg_per_m) < 4 * held.gamma_sigma);
  CHECK(std::abs(held.kappa_n_per_m - o.kappa_n_per_m) < 4 * held.kappa_sigma);
}

TEST_CASE("DragFit: no penetration or too short a one is refused naming the source") {
  SimOptions o = test::sample_scene(0.2, 3);
  PenetrationData d = law_run(o, 5e-6, 9);
  PenetrationData above = d;
  for (double& z : above.depth_m) z = std::min(z, 1e-3);
  CHECK_THROWS_WITH(fit_drag(above, DragFitOptions{}), Catch::Contains("law") && Catch::Contains("no penetration"));
  PenetrationData short_run = d;
  while (short_run.time_s.back() > d.impact_time_s + 1e-3) short_run.time_s.pop_back(), short_run.depth_m.pop_back();
  CHECK_THROWS_WITH(fit_drag(short_run, DragFitOptions{}), Catch::Contains("too short"));
  DragFitOptions bad;
  bad.max_step_s = 0;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("drag.max_step_s"));
  DragFitOptions few;
  few.min_rest_points = 1;
  CHECK_THROWS_WITH(few.validate(), Catch::Contains("drag.min_rest_points"));
}
