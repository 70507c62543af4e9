#include "libradar/dem/deck.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar {
namespace {

bool is_prime(long long n) {
  if (n < 2) return false;
  for (long long d = 2; d * d <= n; ++d)
    if (n % d == 0) return false;
  return true;
}

// The beads' and the sphere's material, the contact law, gravity and the walls: what both
// decks declare (fixes are not stored in a restart).
std::string physics(const DemScene& s) {
  const double e = s.restitution, mu = s.friction;
  std::string d;
  // Below 5 MPa LIGGGHTS refuses a modulus unless told, above 1 GPa likewise.
  const double lo = std::min(s.bead_youngs_modulus_pa, s.sphere_youngs_modulus_pa);
  const double hi = std::max(s.bead_youngs_modulus_pa, s.sphere_youngs_modulus_pa);
  if (lo < 5e6) d += "soft_particles yes\n";
  if (hi > 1e9) d += "hard_particles yes\n";
  d += fmt::format(
      "neighbor {:.9g} bin\n"
      "neigh_modify delay 0\n"
      "fix m1 all property/global youngsModulus peratomtype {:.9g} {:.9g}\n"
      "fix m2 all property/global poissonsRatio peratomtype {:.9g} {:.9g}\n"
      "fix m3 all property/global coefficientRestitution peratomtypepair 2 {:.9g} {:.9g} {:.9g} {:.9g}\n"
      "fix m4 all property/global coefficientFriction peratomtypepair 2 {:.9g} {:.9g} {:.9g} {:.9g}\n"
      "pair_style gran model hertz tangential history\n"
      "pair_coeff * *\n"
      "timestep {:.9g}\n"
      "fix gravi all gravity {:.9g} vector 0.0 0.0 -1.0\n"
      "fix wz all wall/gran model hertz tangential history primitive type 1 zplane 0.0\n"
      "fix wc all wall/gran model hertz tangential history primitive type 1 zcylinder {:.9g} 0.0 0.0\n",
      s.bead_radius(2), s.bead_youngs_modulus_pa, s.sphere_youngs_modulus_pa, s.poisson_ratio, s.poisson_ratio, e, e, e,
      e, mu, mu, mu, mu, s.step_s(), s.gravity_mps2, s.container_radius_m);
  return d;
}

constexpr const char* kColumns = "id type x y z vx vy vz radius mass";
// The beads are poured from a loose column this dense (insert/pack places them without
// overlap; much denser and it cannot place them all).
constexpr double kPourFraction = 0.25;

double pour_top_m(const DemScene& s) { return s.fill_height_m * s.packing_fraction / kPourFraction; }

}  // namespace

long long steps_for(double duration_s, double step_s) { return std::max(1LL, std::llround(duration_s / step_s)); }

long long engine_seed(long long seed, int n) {
  long long p = 10000 + 1000 * seed;
  for (int k = 0; k <= n; ++k)
    for (++p; !is_prime(p); ++p) {
    }
  return p;
}

std::string settle_deck(const DemScene& s, const DeckFiles& files) {
  const double R = s.container_radius_m, rmax = s.bead_radius(2);
  // Room above the poured column, and for the sphere later: the box is not resized.
  const double top = std::max(pour_top_m(s), s.fill_height_m + 4 * s.sphere_radius_m) + 4 * rmax;
  std::string d = fmt::format(
      "# radar dem run: the beads poured into the cylinder and settled (docs/dem.md)\n"
      "atom_style granular\n"
      "atom_modify map array\n"
      "boundary f f f\n"
      "newton off\n"
      "communicate single vel yes\n"
      "units si\n"
      "region reg block {0:.9g} {1:.9g} {0:.9g} {1:.9g} 0.0 {2:.9g} units box\n"
      "create_box 2 reg\n",
      -R, R, top);
  d += physics(s);
  for (int k = 0; k < 3; ++k)
    d += fmt::format("fix pts{} all particletemplate/sphere {} atom_type {} density constant {:.9g} radius constant {:.9g}\n",
                     k + 1, engine_seed(s.seed, k), kBeadType, s.bead_density_kg_m3, s.bead_radius(k));
  d += fmt::format(
      "fix pdd1 all particledistribution/discrete {} 3 pts1 0.3333 pts2 0.3333 pts3 0.3334\n"
      "region insreg cylinder z 0.0 0.0 {:.9g} {:.9g} {:.9g} units box\n"
      "fix ins all insert/pack seed {} distributiontemplate pdd1 insert_every once overlapcheck yes all_in yes "
      "particles_in_region {} region insreg\n"
      "fix integr all nve/sphere\n"
      "thermo_style custom step atoms ke\n"
      "thermo {}\n"
      "run {}\n"
      "unfix ins\n"
      "write_restart {}\n"
      "dump dmp all custom 1 {} {}\n"
      "run 0\n",
      engine_seed(s.seed, 3), R - rmax * 1.1, rmax, pour_top_m(s), engine_seed(s.seed, 4), s.bead_count(),
      std::max(1LL, steps_for(s.settle_time_s, s.step_s()) / 100), steps_for(s.settle_time_s, s.step_s()), files.restart,
      files.settled_dump, kColumns);
  return d;
}

std::string impact_deck(const DemScene& s, const SphereStart& start, const DeckFiles& files) {
  const double rs = s.sphere_radius_m, half = start.jitter_m;
  const double dt = s.step_s();
  std::string d = fmt::format(
      "# radar dem run: the sphere put on the axis above the settled bed (docs/dem.md)\n"
      "atom_modify map array\n"
      "communicate single vel yes\n"
      "read_restart {}\n"
      "newton off\n",
      files.restart);
  d += physics(s);
  d += fmt::format(
      "fix pts4 all particletemplate/sphere {} atom_type {} density constant {:.9g} radius constant {:.9g}\n"
      "fix pdd2 all particledistribution/discrete {} 1 pts4 1.0\n"
      // The centre drawn in a tiny box (all_in no: the box holds the centre, not the sphere),
      // whose volume LIGGGHTS estimates by Monte Carlo and refuses below volume_limit. On the
      // axis it lies on the border of two MPI subdomains, where LIGGGHTS by default inserts
      // nothing; the start's gap already keeps it clear of the bed.
      "region sphreg block {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} units box volume_limit 1e-30\n"
      "fix ins2 all insert/pack seed {} distributiontemplate pdd2 vel constant 0.0 0.0 {:.9g} insert_every once "
      "overlapcheck yes all_in no check_dist_from_subdomain_border no particles_in_region 1 region sphreg\n"
      "fix integr all nve/sphere\n"
      "thermo_style custom step atoms ke\n"
      "thermo {}\n"
      "dump dmp all custom {} {} {}\n"
      "dump trj all custom {} {} {}\n"
      "dump_modify trj thresh type == {}\n"
      "reset_timestep 0\n"  // after a restart LIGGGHTS wants it right before the run
      "run {}\n",
      engine_seed(s.seed, 5), kSphereType, s.sphere_density_kg_m3, rs, engine_seed(s.seed, 6), -half, half, -half, half,
      start.z_m - half, start.z_m + half, engine_seed(s.seed, 7), -start.speed_mps,
      std::max(1LL, steps_for(s.impact_time_s, dt) / 100), steps_for(s.output_interval_s, dt), files.bed_dump, kColumns,
      steps_for(s.trajectory_interval_s, dt), files.sphere_dump, kColumns, kSphereType, steps_for(s.impact_time_s, dt));
  return d;
}

double contact_height(const DumpFrame& bed, double x, double y, double sphere_radius_m) {
  double best = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < bed.size(); ++i) {
    if (bed.type[i] != kBeadType) continue;
    const double reach = sphere_radius_m + bed.radius[i];
    const double d2 = (bed.x[i] - x) * (bed.x[i] - x) + (bed.y[i] - y) * (bed.y[i] - y);
    if (d2 >= reach * reach) continue;
    const double z = bed.z[i] + std::sqrt(reach * reach - d2);
    if (!(z <= best)) best = z;
  }
  return best;
}

SphereStart sphere_start(const DemScene& s, const DumpFrame& settled) {
  SphereStart st;
  st.contact_z_m = contact_height(settled, 0, 0, s.sphere_radius_m);
  if (std::isnan(st.contact_z_m)) throw ProcessingError(settled.source + ": no bead of the settled bed lies under the axis");
  // The engine draws the centre within +-jitter of the start (its region needs some volume):
  // 10 nm, which moves the contact speed by g jitter / v, 1e-7 m/s at 1 m/s. Starting 2
  // jitters higher keeps it clear of the bed wherever it is drawn.
  st.jitter_m = 1e-8;
  const double v = s.contact_speed_mps(), g = s.gravity_mps2;
  // And some trajectory samples before contact (the engine inserts it at the first step,
  // after the first sample): three intervals of flight at the contact speed.
  const double gap = 2 * st.jitter_m + 3 * s.trajectory_interval_s * v;
  st.z_m = st.contact_z_m + gap;
  // Falling the gap adds 2 g gap to v^2; a contact speed below that starts at rest.
  st.speed_mps = std::sqrt(std::max(0.0, v * v - 2 * g * gap));
  return st;
}

ContactCrossing first_contact(const std::vector<double>& t, const std::vector<double>& z, const std::vector<double>& vz,
                              double contact_z, double g) {
  ContactCrossing c;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (z[i] > contact_z) continue;
    c.found = true, c.index = i;
    if (i == 0) {
      c.time_s = t[0], c.speed_mps = -vz[0];
      return c;
    }
    // Free flight from the last sample above: the contact's deceleration, which the next
    // sample already holds, must not enter (interpolating linearly to it reads the speed low).
    const double v = -vz[i - 1], h = z[i - 1] - contact_z;
    c.speed_mps = std::sqrt(v * v + 2 * g * h);
    c.time_s = t[i - 1] + (g > 0 ? (c.speed_mps - v) / g : h / v);
    return c;
  }
  return c;
}

Trajectory read_sphere_dump(const std::string& path, double step_s) {
  DumpReaderOptions o;
  o.timestep_s = step_s;
  DumpReader r(path, o);
  DumpFrame f;
  Trajectory t;
  while (r.next(f)) {
    if (f.size() == 0) continue;
    if (f.size() > 1) throw ProcessingError(f.source + ": more than one sphere in the frame");
    t.time_s.push_back(f.time_s);
    t.position_m.emplace_back(f.x[0], f.y[0], f.z[0]);
    t.velocity_mps.emplace_back(f.vx[0], f.vy[0], f.vz[0]);
  }
  if (t.size() < 2) throw ProcessingError(path + ": fewer than 2 samples of the sphere");
  return t;
}

ProcessResult run_result(const DemScene& s, Trajectory t, double contact_z) {
  ProcessResult r;
  r.num_receivers = 0;
  r.sample_rate_hz = 1.0 / (double(steps_for(s.trajectory_interval_s, s.step_s())) * s.step_s());
  std::vector<double> z, vz;
  for (std::size_t i = 0; i < t.size(); ++i) z.push_back(t.position_m[i].z()), vz.push_back(t.velocity_mps[i].z());
  const ContactCrossing c = first_contact(t.time_s, z, vz, contact_z, s.gravity_mps2);
  r.impact.found = c.found;
  if (c.found) {
    const Vec3& p = t.position_m[c.index];
    r.impact.speed_mps = c.speed_mps, r.impact.time_s = c.time_s, r.impact.position_m = Vec3(p.x(), p.y(), contact_z);
    r.impact.method = "DEM: the sphere's first contact with the settled bed";
    r.impact.speed_source = "dem";
  }
  r.motion.found = true, r.motion.start_time_s = t.time_s.front(), r.motion.stop_time_s = t.time_s.back();
  r.motion_model = "free";
  r.geometry_source = "dem";
  r.trajectory = std::move(t);
  return r;
}

Setup run_setup(const DemScene& s, double contact_z) {
  Setup setup;
  setup.description = "radar dem run: a DEM run, no radar (the geometry is nominal)";
  setup.geometry.tx = Vec3(0, 0, 1);
  setup.geometry.rx = {Vec3(0.1, 0, 1)};
  Scene& sc = setup.scene;
  sc.projectile_radius_m = s.sphere_radius_m;
  sc.projectile_mass_kg = s.sphere_density_kg_m3 * 4.0 / 3.0 * M_PI * std::pow(s.sphere_radius_m, 3);
  sc.gravity_mps2 = s.gravity_mps2;
  sc.bed_surface_z_m = contact_z - s.sphere_radius_m;
  sc.bed_radius_m = s.container_radius_m;
  // The drag law's lam is the container's radius (docs/scene.md): the seed paper's 0.15 m is
  // the scene's default, not this run's cylinder.
  sc.drag_length_m = s.container_radius_m;
  sc.bed_depth_m = sc.bed_surface_z_m;  // the floor is at z = 0
  sc.initial_position_m = Vec3(0, 0, contact_z);
  setup.validate();
  return setup;
}

std::string trajectory_csv(const Trajectory& t, double contact_z) {
  std::string s = "# radar dem run: the sphere, depth below first contact\ntime_s,depth_m,x_m,y_m,vz_mps\n";
  for (std::size_t i = 0; i < t.size(); ++i) {
    const Vec3& p = t.position_m[i];
    s += fmt::format("{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", t.time_s[i], contact_z - p.z(), p.x(), p.y(),
                     t.velocity_mps[i].z());
  }
  return s;
}

}  // namespace radar
