#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/dem/cavity.h"
#include "tests/libradar/dem/dem_support.h"
#include "tests/support.h"

using namespace radar;

namespace {

constexpr double kR = 1.5e-3, kCell = 2.85e-3;  // the study's beads, packing fraction 0.61
constexpr double kAlpha = 0.42, kTc = 0.05, kZc = 0.035;
const double kA = 12e-3 / std::pow(kTc, kAlpha);  // h = 12 mm at t = 0

// The void's radius: h(t) = A (t_c - t)^alpha on a straight neck of +-8 mm about z_c (more
// than the kernel's 4w, so that the neck's rows see a cylinder), widening by 0.4 mm per mm
// beyond, from 25 mm below z_c up through the free surface; shut at the neck after t_c.
double void_radius(double z, double t) {
  if (z < kZc - 25e-3) return 0;
  const double h = t < kTc ? kA * std::pow(kTc - t, kAlpha) : 0;
  return std::min(22e-3, h + 0.4 * std::max(0.0, std::abs(z - kZc) - 8e-3));
}

// Frames every 2.5 ms to just after t_c, each a fresh random packing with the void carved;
// `sudden`: the neck keeps its 12 mm and shuts at t_c at once.
std::vector<DumpFrame> collapse_frames(std::uint64_t seed, bool sudden = false) {
  std::vector<DumpFrame> frames;
  for (int n = 0; n <= 21; ++n) {
    const double t = 2.5e-3 * n;
    std::vector<test::Particle> bed;
    for (const auto& p : test::stratified_packing(11 * kCell, 22 * kCell, kCell, kR, 92, seed * 100 + n))
      if (std::hypot(p.x, p.y) >= void_radius(p.z, sudden && t < kTc ? 0.0 : t)) bed.push_back(p);
    frames.push_back(test::to_frame(bed, t));
  }
  return frames;
}

FieldsFile collapse_fields(std::uint64_t seed, bool sudden = false) {
  FieldsOptions o;
  o.axis_x_m = o.axis_y_m = 0;
  return test::fields_of(collapse_frames(seed, sudden), o);
}

}  // namespace

TEST_CASE("DEM cavity: a known collapse gives alpha with an honest sigma") {
  double pull2 = 0;
  const int seeds = 4;
  for (int seed = 1; seed <= seeds; ++seed) {
    const FieldsFile f = collapse_fields(seed);
    const CavityResult r = analyse_cavity(f, {});
    INFO("seed " << seed << ": alpha " << r.alpha << " +- " << r.alpha_sigma << ", t_c " << r.collapse_time_s << " +- "
                 << r.collapse_time_sigma_s << ", z_c " << r.collapse_z_m << ", " << r.fit_points << " points from "
                 << r.fit_start_s << " to " << r.fit_end_s << ", rms " << r.residual_rms_m);
    CHECK(r.closing_frame == 20);                         // the first frame at or after t_c
    CHECK(std::abs(r.collapse_z_m - kZc) <= 8e-3 + kR);   // on the straight neck
    CHECK(r.fit_start_s == 0);                            // the widest neck, the first frame
    CHECK(r.fit_points >= 15);
    CHECK(r.surface_z_m == Approx(22 * kCell).margin(kR));  // the packing's top (the kernel's half-height)
    CHECK(r.collapse_depth_m == Approx(r.surface_z_m - r.collapse_z_m));
    CHECK(r.alpha_sigma > 0);
    CHECK(std::abs(r.alpha - kAlpha) < 4 * r.alpha_sigma);  // 4 sigma: 1 in 16 000 by chance
    // The kernel shuts a neck narrower than about 1.6 w early, and reads the ones fitted down
    // to 2w a little narrow: t_c comes early by up to the time from 1.6 w to 0,
    // (1.6 w / A)^(1/alpha) = 1.1 ms, which its sigma does not hold.
    CHECK(std::abs(r.collapse_time_s - kTc) < 4 * r.collapse_time_sigma_s + 1.1e-3);
    pull2 += std::pow((r.alpha - kAlpha) / r.alpha_sigma, 2);
    REQUIRE(r.profile_m.size() == f.frames() * f.z_m.size());
  }
  // The pulls' RMS over the seeds: near 1 for an honest sigma; 4 seeds give it a spread of
  // about 1/sqrt(8), so (0.3, 2) rejects a sigma wrong by a factor of 2 or more. (Over 16
  // seeds: RMS 1.30, alpha 0.412 on average with sigma 0.026, the kernel's bias at the
  // narrowest necks fitted a third of a sigma; the linearised covariance's sigmas were 1.4 x
  // smaller. Starting from a neck of 5w instead of 8w: alpha 0.48 +- 0.12, RMS 0.85.)
  const double rms = std::sqrt(pull2 / seeds);
  INFO("pull RMS " << rms);
  CHECK(rms > 0.3);
  CHECK(rms < 2.0);
}

TEST_CASE("DEM cavity: no void, or no pinch-off, is a processing error") {
  std::vector<DumpFrame> frames;
  for (int n = 0; n < 6; ++n)
    frames.push_back(test::to_frame(test::stratified_packing(6 * kCell, 8 * kCell, kCell, kR, 92, 70 + n), 1e-3 * n));
  FieldsOptions o;
  o.axis_x_m = o.axis_y_m = 0;
  const FieldsFile bed = test::fields_of(frames, o);
  CHECK_THROWS_WITH(analyse_cavity(bed, {}), Catch::Contains("no void on the axis"));
  // A void that only widens: open in every frame, never cut in two.
  for (int n = 0; n < 6; ++n) {
    std::vector<test::Particle> ps;
    for (const auto& p : test::stratified_packing(6 * kCell, 8 * kCell, kCell, kR, 92, 80 + n))
      if (std::hypot(p.x, p.y) > 4e-3 + 1e-3 * n) ps.push_back(p);
    frames[n] = test::to_frame(ps, 1e-3 * n);
  }
  CHECK_THROWS_WITH(analyse_cavity(test::fields_of(frames, o), {}), Catch::Contains("never pinches off"));
  // A neck that keeps its width and shuts at once: no collapse to fit.
  CHECK_THROWS_WITH(analyse_cavity(collapse_fields(5, true), {}), Catch::Contains("the neck does not collapse"));
  CavityOptions bad;
  bad.threshold = 0;
  CHECK_THROWS_WITH(analyse_cavity(bed, bad), Catch::Contains("cavity.threshold = 0"));
}

TEST_CASE("DEM cavity: /cavity written into the fields file, replaced only with force") {
  test::TempDir d;
  const std::string path = d.file("f.h5");
  {  // a one-frame fields file as radar dem fields writes it
    const DumpFrame frame = test::to_frame(test::stratified_packing(3 * kCell, 3 * kCell, kCell, kR, 92, 90));
    FieldsOptions o;
    FieldsWriter w(path, setup_fields(o, frame), Provenance::current("test"), false);
    FieldFrame out;
    CoarseGrainer cg(setup_fields(o, frame));
    cg.process(frame, out);
    w.append(out);
    w.commit();
  }
  CavityResult r;
  r.profile_m = {1e-3, NAN}, r.neck_radius_m = {1e-3}, r.alpha = 0.4, r.alpha_sigma = 0.03, r.fit_points = 7;
  write_cavity_group(path, r, "{}", false);
  CHECK_THROWS_WITH(write_cavity_group(path, r, "{}", false), Catch::Contains("/cavity exists"));
  r.alpha = 0.5;
  write_cavity_group(path, r, "{}", true);
  const h5::Node f = h5::open_file(path);
  const h5::Node g = h5::open_group(f, "cavity");
  CHECK(h5::read_double_attr(g, "alpha") == 0.5);
  CHECK(h5::read_int_attr(g, "fit_points") == 7);
  CHECK(h5::read_doubles(g, "profile_m", {1, 2})[0] == 1e-3);
  CHECK(read_fields_file(path).frames() == 1);  // the fields untouched
}
