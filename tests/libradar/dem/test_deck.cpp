#include <catch2/catch.hpp>

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/dem/deck.h"
#include "libradar/dem/dem_scene.h"

using namespace radar;

namespace {

// validate() or the parser fails with a message holding `needle` (the field's name).
void expect_config_error(const DemScene& s, const std::string& needle) {
  try {
    s.validate();
    FAIL("no ConfigError, expected " << needle);
  } catch (const ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains(needle));
  }
}

void expect_parse_error(const std::string& text, const std::string& needle) {
  try {
    parse_dem_scene(text, "s.json");
    FAIL("no DataError for " << text);
  } catch (const DataError& e) {
    CHECK_THAT(e.what(), Catch::StartsWith("s.json") && Catch::Contains(needle));
  }
}

long long count_of(const std::string& deck, const std::string& command) {
  long long n = 0;
  for (std::size_t p = deck.find(command); p != std::string::npos; p = deck.find(command, p + 1)) ++n;
  return n;
}

DumpFrame frame_of(const std::vector<std::array<double, 5>>& beads) {  // x y z radius type
  DumpFrame f;
  for (const auto& b : beads) {
    f.id.push_back(static_cast<long long>(f.id.size() + 1));
    f.x.push_back(b[0]), f.y.push_back(b[1]), f.z.push_back(b[2]), f.radius.push_back(b[3]);
    f.type.push_back(int(b[4]));
  }
  return f;
}

}  // namespace

TEST_CASE("DEM deck: scene validation names the bad field") {
  DemScene ok;
  REQUIRE_NOTHROW(ok.validate());
  DemScene s = ok;
  s.fill_height_m = -1;
  expect_config_error(s, "scene.fill_height_m");
  s = ok, s.release_height_m = 0.1;  // with the default impact speed: both given
  expect_config_error(s, "scene.release_height_m");
  s = ok, s.impact_speed_mps = DemScene::kNaN;  // neither
  expect_config_error(s, "scene.impact_speed_mps");
  s = ok, s.sphere_radius_m = 0.018;  // with a 1.65 mm bead beside it, beyond the 20 mm wall
  expect_config_error(s, "scene.sphere_radius_m");
  s = ok, s.trajectory_interval_s = 2e-3;
  expect_config_error(s, "scene.trajectory_interval_s");
  s = ok, s.timestep_s = 1e-3;
  expect_config_error(s, "scene.timestep_s");
  s = ok, s.polydispersity = 0.5;
  expect_config_error(s, "scene.polydispersity");
  expect_parse_error("{\"fill_height\": 0.1}", "unknown key 'fill_height'");
  expect_parse_error("{\"seed\": 1.5}", "'seed' must be an integer");
  expect_parse_error("{\"restitution\": \"0.4\"}", "'restitution' must be a number");
  expect_parse_error("{\"restitution\": 0}", "scene.restitution");
  expect_parse_error("[1]", "must be a JSON object");
}

TEST_CASE("DEM deck: the scene file reads back what it wrote") {
  DemScene s;
  s.impact_speed_mps = DemScene::kNaN, s.release_height_m = 0.2, s.seed = 17, s.timestep_s = 3e-6;
  s.container_radius_m = 0.031, s.polydispersity = 0;
  const DemScene back = parse_dem_scene(to_json(s), "round");
  for (const auto& f : DemScene::fields()) {
    INFO(f.key);
    const double a = f.get(s), b = f.get(back);
    CHECK(((std::isnan(a) && std::isnan(b)) || a == b));
  }
  CHECK(parse_dem_scene("{}", "empty").bead_count() == DemScene{}.bead_count());
}

TEST_CASE("DEM deck: the step and the bead count follow from the scene") {
  DemScene s;
  s.polydispersity = 0, s.bead_radius_m = 1.5e-3, s.container_radius_m = 0.02, s.fill_height_m = 0.04;
  s.packing_fraction = 0.6;
  // phi pi R^2 H / (4/3 pi r^3) = 0.6 * 3 * 4e-4 * 0.04 / (4 * 3.375e-9) = 2133.3
  CHECK(s.bead_count() == 2133);
  // Rayleigh time, by hand: G = 8e5 / 2.6 = 307 692 Pa; pi 1.5e-3 sqrt(92 / G) = 8.1487e-5 s;
  // / (0.1631 * 0.3 + 0.8766 = 0.92553) = 8.8044e-5 s. The step is a tenth of it.
  CHECK(rayleigh_time_s(1.5e-3, 92, 8e5, 0.3) == Approx(8.8044e-5).epsilon(1e-4));
  CHECK(s.step_s() == Approx(8.8044e-6).epsilon(1e-4));
  s.polydispersity = 0.1;  // the smallest bead (1.35 mm) sets it
  CHECK(s.step_s() == Approx(0.9 * 8.8044e-6).epsilon(1e-4));
  s.timestep_s = 2e-6;
  CHECK(s.step_s() == 2e-6);
  s.impact_speed_mps = DemScene::kNaN, s.release_height_m = 0.05;
  CHECK(s.contact_speed_mps() == Approx(std::sqrt(2 * 9.81 * 0.05)));
}

TEST_CASE("DEM deck: the decks declare what LIGGGHTS needs") {
  DemScene s;  // the study's 800 kPa beads
  const std::string settle = settle_deck(s);
  SphereStart st;
  st.contact_z_m = 0.04, st.z_m = 0.0404, st.speed_mps = 1.2, st.jitter_m = 1e-8;
  const std::string impact = impact_deck(s, st);
  for (const std::string* d : {&settle, &impact}) {
    CHECK(d->find('\'') == std::string::npos);  // an apostrophe aborts LIGGGHTS silently
    CHECK(count_of(*d, "soft_particles yes\n") == 1);
    CHECK(count_of(*d, "hard_particles") == 0);
    CHECK(count_of(*d, "zcylinder 0.02 0.0 0.0") == 1);
    CHECK(count_of(*d, "newton off") == 1);  // shear history needs it, also after read_restart
  }
  CHECK(count_of(settle, fmt::format("particles_in_region {} ", s.bead_count())) == 1);
  CHECK(count_of(settle, fmt::format("run {}\n", steps_for(s.settle_time_s, s.step_s()))) == 1);
  CHECK(count_of(impact, "vel constant 0.0 0.0 -1.2 ") == 1);
  CHECK(count_of(impact, "dump_modify trj thresh type == 2") == 1);
  CHECK(count_of(impact, fmt::format("dump trj all custom {} ", steps_for(1e-4, s.step_s()))) == 1);
  // The sphere's centre drawn within the jitter of the start.
  CHECK(count_of(impact, "block -1e-08 1e-08 -1e-08 1e-08 0.04039999 0.04040001 units box") == 1);
  // Every seed a distinct prime above 10000 that an int holds.
  std::set<long long> seeds;
  const std::regex seed_re("(?:seed|sphere|discrete) (\\d+)");
  for (const std::string* d : {&settle, &impact})
    for (std::sregex_iterator m(d->begin(), d->end(), seed_re), end; m != end; ++m) seeds.insert(std::stoll((*m)[1]));
  CHECK(seeds.size() == 8);
  for (long long p : seeds) {
    CHECK(p > 10000);
    CHECK(p < (1LL << 31));
    for (long long q = 2; q * q <= p; ++q) CHECK(p % q != 0);
  }
  s.bead_youngs_modulus_pa = 5e6, s.sphere_youngs_modulus_pa = 2e11;  // the steel's own modulus
  CHECK(count_of(settle_deck(s), "soft_particles") == 0);
  CHECK(count_of(settle_deck(s), "hard_particles yes\n") == 1);
}

TEST_CASE("DEM deck: a sphere falling on beads meets the highest one it reaches") {
  const double r = 5e-3, rb = 1.5e-3;
  // Straight below: contact at z_b + r_b + r. One 6 mm off the axis, higher: reached at
  // z_b + sqrt(6.5^2 - 6^2) mm = z_b + 2.5 mm. One 7 mm off: out of reach. The sphere itself (type 2) is no bead.
  DumpFrame f = frame_of({{0, 0, 0.010, rb, 1}, {0.006, 0, 0.014, rb, 1}, {0.007, 0, 0.030, rb, 1}, {0, 0, 0.05, r, 2}});
  CHECK(contact_height(f, 0, 0, r) == Approx(0.014 + 0.0025).epsilon(1e-12));
  f.z[1] = 0.012;  // now below the direct one's contact (0.0165): that one wins
  CHECK(contact_height(f, 0, 0, r) == Approx(0.010 + rb + r).epsilon(1e-12));
  CHECK(std::isnan(contact_height(f, 0.1, 0, r)));

  DemScene s;
  s.impact_speed_mps = 1.5;
  const SphereStart st = sphere_start(s, f);
  CHECK(st.contact_z_m == Approx(0.0165).epsilon(1e-12));
  CHECK(st.z_m - st.contact_z_m >= st.jitter_m);  // clear of the bed wherever it is placed
  // Falling free from the start, it meets the bed at the contact speed: v0^2 + 2 g gap = v^2.
  CHECK(st.speed_mps * st.speed_mps + 2 * s.gravity_mps2 * (st.z_m - st.contact_z_m) == Approx(1.5 * 1.5).epsilon(1e-12));
  s.impact_speed_mps = 0;  // released at the top: starts at rest
  CHECK(sphere_start(s, f).speed_mps == 0);
  CHECK_THROWS_AS(sphere_start(s, frame_of({{0.1, 0, 0.01, rb, 1}})), ProcessingError);
  CHECK_THROWS_WITH(sphere_start(s, frame_of({{0.1, 0, 0.01, rb, 1}})), Catch::Contains("no bead of the settled bed lies under the axis"));
}

TEST_CASE("DEM deck: first contact found between the sphere's samples") {
  // Free fall z = z0 - v0 t - g t^2 / 2 sampled every 0.1 ms, then (below contact) braked
  // hard: the crossing comes from the last free sample, exact to rounding (1e-12), whatever
  // the braked samples say. Interpolating linearly to them would read the speed low.
  const double z0 = 0.05, v0 = 1.0, g = 9.81, dt = 1e-4, zc = 0.04;
  const double tc = (-v0 + std::sqrt(v0 * v0 + 2 * g * (z0 - zc))) / g;
  std::vector<double> t, z, vz;
  for (int i = 0; i < 200; ++i) {
    const double ti = i * dt, ts = std::min(ti, tc);
    t.push_back(ti), z.push_back(z0 - v0 * ts - 0.5 * g * ts * ts - (ti - ts) * 0.1), vz.push_back(ti < tc ? -v0 - g * ti : -0.1);
  }
  const ContactCrossing c = first_contact(t, z, vz, zc, g);
  REQUIRE(c.found);
  CHECK(c.time_s == Approx(tc).epsilon(1e-12));
  CHECK(c.speed_mps == Approx(v0 + g * tc).epsilon(1e-12));
  CHECK(t[c.index] >= tc);
  CHECK(t[c.index - 1] < tc);
  CHECK_FALSE(first_contact(t, z, vz, -1.0, g).found);
  CHECK(first_contact(t, z, vz, 1.0, g).index == 0);  // below from the start: the first sample
}

TEST_CASE("DEM deck: the run's radar scene is the container's, the sphere's and the bed's") {
  // The bundled scene's cylinder (20 mm), not the seed paper's 0.15 m: lam of the drag law is
  // the container's radius, and analyze drag reads it from this scene. Exact: copied values.
  DemScene s;
  s.container_radius_m = 0.02, s.sphere_radius_m = 5e-3, s.sphere_density_kg_m3 = 2500;
  const double contact_z = 0.0656;
  const Setup setup = run_setup(s, contact_z);
  const Scene& sc = setup.scene;
  CHECK(sc.drag_length_m == s.container_radius_m);
  CHECK(sc.bed_radius_m == s.container_radius_m);
  CHECK(sc.contact_z_m() == Approx(contact_z).epsilon(1e-15));  // surface + radius, to rounding
  CHECK(sc.mass_kg() == Approx(2500 * 4.0 / 3.0 * M_PI * 1.25e-7).epsilon(1e-15));
  s.container_radius_m = 0.07;  // another container: its own radius
  CHECK(run_setup(s, contact_z).scene.drag_length_m == 0.07);
}
