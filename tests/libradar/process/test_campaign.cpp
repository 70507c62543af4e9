// A campaign end to end on trajectories with known truth: per run the drag law, across runs
// the power law of z_max against h; results (a DEM run's, a radar run's) taken as runs.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/dem/deck.h"
#include "libradar/files/drag_io.h"
#include "libradar/files/result_file.h"
#include "libradar/files/scene_json.h"
#include "libradar/files/trajectory_csv.h"
#include "libradar/fit/power_law.h"
#include "libradar/process/campaign.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

namespace {

// kappa that makes the drop from h stop at z_target (z_max falls as kappa grows): bisection.
double kappa_for(SimOptions o, double z_target) {
  double lo = 0.1, hi = 100;
  for (int i = 0; i < 60; ++i) {
    o.kappa_n_per_m = std::sqrt(lo * hi);
    (MotionModel(o).z_max_m() > z_target ? lo : hi) = o.kappa_n_per_m;
  }
  return std::sqrt(lo * hi);
}

// The run as a DEM code would give it: depth below contact at 10 kHz with 5 um of noise.
std::string write_trajectory(const SimOptions& o, const std::string& path, std::uint64_t seed) {
  const MotionModel m(o);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 5e-6);
  std::ofstream out(path);
  out << "time [ms],depth [mm]\n";
  for (double t = m.contact_time_s() - 0.02; t < o.duration_s; t += 1e-4)
    out << 1e3 * t << "," << 1e3 * (o.scene.contact_z_m() - m.at(t).position_m.z() + noise(rng)) << "\n";
  return path;
}

}  // namespace

TEST_CASE("Campaign: a simulated campaign with a known power law gives back its exponent") {
  test::TempDir tmp("radar-test-campaign");
  std::vector<CampaignRow> rows;
  const std::vector<double> heights = {0.05, 0.1, 0.15, 0.2, 0.27};
  for (std::size_t j = 0; j < heights.size(); ++j) {
    SimOptions o = test::sample_scene(heights[j], 1);
    o.kappa_n_per_m = kappa_for(o, 0.08 * std::cbrt(heights[j] / 0.2));  // z_max = 0.08 (h / 0.2 m)^(1/3)
    const std::string csv = write_trajectory(o, tmp.file("run" + std::to_string(j) + ".csv"), 10 + j);
    TrajectoryCsvOptions to;
    rows.push_back(campaign_row(penetration_from_csv(read_trajectory_csv(csv, to), o.scene), "csv", tmp.dir.string(),
                                DragFitOptions{}));
    INFO(rows.back().status);
    REQUIRE(rows.back().ok());
    CHECK(rows.back().h_m == Approx(heights[j]).epsilon(0.01));  // from the impact speed, v^2 / 2g
    CHECK(std::abs(rows.back().kappa_n_per_m / o.kappa_n_per_m - 1) < 0.01);
  }
  std::vector<double> h, z, sz;
  for (const auto& r : rows) h.push_back(r.h_m), z.push_back(r.z_max_m), sz.push_back(r.z_max_sigma_m);
  const PowerLawFit f = fit_power_law(h, z, sz);
  // The implied heights carry the impact speed's error (1e-4 relative): the exponent within
  // 3 of its sigma, and the summary says the 1/3 law fits and the 1/2 law does not.
  CHECK(std::abs(f.b - 1.0 / 3) < 3 * f.sigma_b + 1e-3);
  const std::string s = campaign_summary(rows);
  INFO(s);
  CHECK(s.find("5 run(s), 5 ok (5 csv), 0 failed") != std::string::npos);
  const auto z_of = [&](const std::string& law) {
    const std::size_t at = s.find("the " + law + " law: z = ");
    REQUIRE(at != std::string::npos);
    return std::stod(s.substr(at + law.size() + 13));
  };
  CHECK(std::abs(z_of("1/3")) < 3);
  CHECK(std::abs(z_of("1/2")) > 5);
}

TEST_CASE("Campaign: the table round-trips, and a failed run stays in it") {
  test::TempDir tmp("radar-test-campaign-table");
  CampaignRow ok;
  ok.run = "a, \"quoted\" run.h5", ok.h_m = 0.2, ok.z_max_m = 0.09, ok.H_m = 0.29, ok.gamma_kg_per_m = 0.006;
  ok.trajectory_csv = "a-model.csv";
  CampaignRow bad;
  bad.run = "b.h5", bad.status = "failed: b.h5: no impact";
  write_campaign_table(tmp.file("t.csv"), {ok, bad}, false);
  const auto back = read_campaign_table(tmp.file("t.csv"));
  REQUIRE(back.size() == 2);
  CHECK(back[0].run == ok.run);
  CHECK(back[0].z_max_m == Approx(0.09));
  CHECK(back[0].trajectory_csv == "a-model.csv");
  CHECK_FALSE(back[1].ok());
  CHECK(back[1].status == bad.status);
  CHECK_THROWS_AS(write_campaign_table(tmp.file("t.csv"), {ok}, false), DataError);
  CHECK_THROWS_WITH(write_campaign_table(tmp.file("t.csv"), {ok}, false), Catch::Contains("t.csv"));
  std::ofstream(tmp.file("bad.csv")) << "run,x\n1,2\n";
  CHECK_THROWS_WITH(read_campaign_table(tmp.file("bad.csv")), Catch::Contains("bad.csv") && Catch::Contains("line 1"));
}

namespace {

// A file's bytes, to show a run given as a result is never rewritten.
std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST_CASE("Campaign: a DEM run's result and a radar result side by side, each its own source and neither rewritten") {
  test::TempDir tmp("radar-test-campaign-results");
  // One drop from 0.1 m (the bundled law: gamma 0.006 kg/m, kappa 3 N/m), noise-free, sampled
  // as radar dem run samples its sphere (1e-4 s), written as the run writes its result.
  const SimOptions o = test::sample_scene(0.1, 1);
  const MotionModel m(o);
  // Lifted 0.15 m: a DEM bed's floor is at z = 0, the bundled scene's surface.
  const Vec3 lift(0, 0, 0.15);
  Trajectory t;
  for (double s = m.contact_time_s() - 0.005; s < o.duration_s; s += 1e-4) {
    const MotionState st = m.at(s);
    t.time_s.push_back(s), t.position_m.push_back(st.position_m + lift), t.velocity_mps.push_back(st.velocity_mps);
  }
  DemScene dem;
  dem.sphere_radius_m = o.scene.projectile_radius_m;
  dem.sphere_density_kg_m3 = o.scene.mass_kg() / (4.0 / 3.0 * M_PI * std::pow(dem.sphere_radius_m, 3));
  const double contact_z = o.scene.contact_z_m() + lift.z();
  Setup setup = run_setup(dem, contact_z);
  setup.scene.drag_length_m = o.scene.drag_length_m;
  std::ofstream(tmp.file("drag_scene.json")) << to_setup_json(setup);
  const ProcessResult r = run_result(dem, t, contact_z);
  REQUIRE(r.impact.found);
  write_result(tmp.file("result.h5"), r, Provenance::current("test"), tmp.file("drag_scene.json"), true);
  // The same trajectory as a radar result: its speed fitted, its scene released 0.1 m above contact.
  ProcessResult radar = r;
  radar.impact.speed_source = "fit", radar.geometry_source = "recording";
  setup.scene.initial_position_m.z() = contact_z + 0.1;
  std::ofstream(tmp.file("radar.json")) << to_setup_json(setup);
  write_result(tmp.file("radar.h5"), radar, Provenance::current("test"), tmp.file("radar.json"), true);
  const std::string dem_bytes = bytes_of(tmp.file("result.h5")), radar_bytes = bytes_of(tmp.file("radar.h5"));

  std::filesystem::create_directory(tmp.file("out"));  // the caller makes it (campaign_job)
  const CampaignRow d = campaign_result_run(tmp.file("result.h5"), tmp.file("out"), DragFitOptions{});
  const CampaignRow a = campaign_result_run(tmp.file("radar.h5"), tmp.file("out"), DragFitOptions{});
  INFO(d.status << " / " << a.status);
  REQUIRE((d.ok() && a.ok()));
  CHECK(d.source == "dem");
  CHECK(a.source == "radar");
  // Noise-free data of the law itself: kappa within the 1 % the CSV runs above are held to,
  // the DEM run's impact held at the engine's (its speed exactly result.h5's, no sigma), the
  // radar run's refined.
  CHECK(std::abs(d.kappa_n_per_m / 3.0 - 1) < 0.01);
  CHECK(std::abs(a.kappa_n_per_m / 3.0 - 1) < 0.01);
  CHECK(d.impact_speed_mps == r.impact.speed_mps);
  CHECK(d.impact_speed_sigma_mps == 0);
  CHECK(a.impact_speed_sigma_mps > 0);
  // The DEM run's height from its contact speed, v^2 / 2g (its sphere starts just above the
  // bed); the radar run's its scene's: both 0.1 m, the former to the contact speed's error
  // (the free-flight crossing between samples: below 1e-4 relative) doubled.
  CHECK(d.h_m == Approx(r.impact.speed_mps * r.impact.speed_mps / (2 * o.scene.gravity_mps2)).epsilon(1e-12));
  CHECK(d.h_m == Approx(0.1).epsilon(2e-4));
  CHECK(a.h_m == Approx(0.1).epsilon(1e-12));
  CHECK(d.H_m == Approx(d.h_m + d.z_max_m).epsilon(1e-12));
  CHECK(std::filesystem::exists(tmp.file("out/result-model.csv")));
  CHECK(std::filesystem::exists(tmp.file("out/radar-model.csv")));
  CHECK(bytes_of(tmp.file("result.h5")) == dem_bytes);
  CHECK(bytes_of(tmp.file("radar.h5")) == radar_bytes);
  CHECK_FALSE(has_drag_group(tmp.file("result.h5")));

  CampaignRow failed;
  failed.run = "gone.h5", failed.status = "failed: gone";
  const std::string s = campaign_summary({d, a, failed});
  INFO(s);
  CHECK(s.find("3 run(s), 2 ok (1 radar, 1 dem), 1 failed") != std::string::npos);
  CHECK(s.find("z_max against h (1 radar, 1 dem): not fitted") != std::string::npos);  // 2 points: too few

  // The run's folder moved: its scene found beside its result.h5, not where it was made.
  std::filesystem::create_directory(tmp.file("moved"));
  for (const char* f : {"result.h5", "drag_scene.json"}) std::filesystem::rename(tmp.file(f), tmp.file(std::string("moved/") + f));
  const CampaignRow moved = campaign_result_run(tmp.file("moved/result.h5"), tmp.file("out"), DragFitOptions{});
  INFO(moved.status);
  CHECK(moved.ok());
  CHECK(moved.kappa_n_per_m == d.kappa_n_per_m);
  // A result whose scene is gone: the run fails, named, and keeps its source.
  std::filesystem::remove(tmp.file("moved/drag_scene.json"));
  const CampaignRow gone = campaign_result_run(tmp.file("moved/result.h5"), tmp.file("out"), DragFitOptions{});
  CHECK_FALSE(gone.ok());
  CHECK(gone.source == "dem");
  CHECK(gone.status.find("drag_scene.json") != std::string::npos);
}
