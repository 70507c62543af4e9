#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "libradar/base/errors.h"
#include "libradar/dem/coarse_grain.h"
#include "tests/libradar/dem/dem_support.h"

using namespace radar;

namespace {

constexpr double kW = 1e-3;       // kernel width = particle radius [m]
constexpr double kCell = 1.9e-3;  // the packing's cell: phi = (4/3 pi r^3) / cell^3 = 0.6107
constexpr double kRhoP = 92;      // the study's bead density [kg/m^3]
const double kPhi = 4 * M_PI / 3 * kW * kW * kW / (kCell * kCell * kCell);

// The particles' fields, w = kW about the z axis, and the setup they were made on.
struct Grained {
  FieldsSetup setup;
  FieldFrame out;
};
Grained grain(const std::vector<test::Particle>& ps, FieldsOptions opt = {}) {
  opt.width_m = kW, opt.axis_x_m = 0, opt.axis_y_m = 0;
  const DumpFrame f = test::to_frame(ps);
  Grained g{setup_fields(opt, f), {}};
  CoarseGrainer cg(g.setup);
  cg.process(f, g.out);
  return g;
}

// The 1-D marginal's distribution function of the truncated kernel: the kernel's mass below
// x, 4 pi w^2 A [w sqrt(pi) (erf(x/2w) + erf(2)) - exp(-4) (x + 4w)] on [-4w, 4w].
double marginal_cdf(double x, double w) {
  x = std::clamp(x, -4 * w, 4 * w);
  return 4 * M_PI * w * w * cg_kernel_norm(w) *
         (w * std::sqrt(M_PI) * (std::erf(x / (2 * w)) + std::erf(2.0)) - std::exp(-4.0) * (x + 4 * w));
}

}  // namespace

TEST_CASE("DEM fields: every node equals the direct sum over its ring") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<test::Particle> ps(120);
  for (auto& p : ps) {
    const double r = 8e-3 * std::sqrt(0.5 * (u(rng) + 1)), th = M_PI * u(rng);
    p.x = r * std::cos(th), p.y = r * std::sin(th), p.z = 5e-3 * u(rng);
    p.vx = u(rng), p.vy = u(rng), p.vz = u(rng), p.radius = kW, p.mass = 1e-6 * (1.5 + u(rng));
  }
  FieldsOptions opt;
  opt.particle_density_kg_m3 = 1;
  opt.cell_rho_m = opt.cell_z_m = 1.3e-3;
  const auto [s, out] = grain(ps, opt);
  const std::size_t nr = s.grid.rho_m.size();
  const double a = cg_kernel_norm(kW);
  // The 3-D definitions sampled at n azimuths of the ring: mass, momentum (radial and z), and
  // sum m |v - V|^2 phi with V the sampled mean. The midpoint rule's only error is at each
  // arc's ends, where the kernel jumps by A exp(-4): per particle under A exp(-4) / n, 1e-6 A
  // at n = 20000, relative to fields of order A m: 1e-4 of the largest value is 10 x that.
  const int n = 20000;
  double worst[4] = {0, 0, 0, 0}, top[4] = {0, 0, 0, 0};
  for (std::size_t k = 0; k < s.grid.z_m.size(); k += 3)
    for (std::size_t j = 0; j < nr; j += 2) {
      const double rho = s.grid.rho_m[j], z = s.grid.z_m[k];
      double m = 0, pr = 0, pz = 0, px = 0, py = 0, kin = 0;
      std::vector<double> wsum(ps.size(), 0.0);
      for (int q = 0; q < n; ++q) {
        const double th = 2 * M_PI * (q + 0.5) / n, c = std::cos(th), sn = std::sin(th);
        for (std::size_t i = 0; i < ps.size(); ++i) {
          const auto& p = ps[i];
          const double dx = rho * c - p.x, dy = rho * sn - p.y, dz = z - p.z, r2 = dx * dx + dy * dy + dz * dz;
          if (r2 >= 16 * kW * kW) continue;
          const double phi = a * std::exp(-r2 / (4 * kW * kW)) / n;
          m += p.mass * phi, pz += p.mass * p.vz * phi, pr += p.mass * (p.vx * c + p.vy * sn) * phi;
          px += p.mass * (p.vx * c + p.vy * sn) * phi, py += p.mass * (p.vy * c - p.vx * sn) * phi;
          kin += p.mass * (p.vx * p.vx + p.vy * p.vy + p.vz * p.vz) * phi;
        }
      }
      const double want[4] = {m, m > 0 ? pz / m : 0, m > 0 ? pr / m : 0, m > 0 ? kin - (px * px + py * py + pz * pz) / m : 0};
      const std::size_t at = k * nr + j;
      const double got[4] = {out.packing_fraction[at], m > 0 ? out.velocity_z_mps[at] : 0,
                             m > 0 ? out.velocity_rho_mps[at] : 0, out.kinetic_pressure_pa[at]};
      for (int f = 0; f < 4; ++f) {
        // Velocities compared where the mass is not a far tail's (a tenth of one particle's
        // peak, A m): the ratio's error grows as the mass falls.
        if ((f == 1 || f == 2) && m < 0.1 * a * 1e-6) continue;
        worst[f] = std::max(worst[f], std::abs(got[f] - want[f]));
        top[f] = std::max(top[f], std::abs(want[f]));
      }
    }
  REQUIRE(top[0] > 0);
  // The velocities, P / rho where rho >= 0.1 A m: each arc end's 1e-6 A m |v| over that,
  // 1.7e-5 m/s per particle whose cut crosses the ring (a few): 2e-4 m/s.
  for (int f = 0; f < 4; ++f) {
    INFO("field " << f << ": worst " << worst[f] << " of " << top[f]);
    CHECK(worst[f] < (f == 1 || f == 2 ? 2e-4 : 1e-4 * top[f]));
  }
}

TEST_CASE("DEM fields: a uniform random packing: phi within 1 % in the bulk") {
  const double half = 19 * kCell, height = 20 * kCell;
  const auto ps = test::stratified_packing(half, height, kCell, kW, kRhoP, 11);
  const auto [s, out] = grain(ps);
  // The bulk: rings whose cutoff lies inside the box (rho + 4w <= half; 4w from the floor and
  // the free surface), where the density is exactly uniform in expectation.
  double sum = 0, weight = 0, worst = 0;
  for (std::size_t k = 0; k < s.grid.z_m.size(); ++k)
    for (std::size_t j = 1; j < s.grid.rho_m.size(); ++j) {
      const double rho = s.grid.rho_m[j], z = s.grid.z_m[k];
      if (rho + 4 * kW > half || z < 4 * kW || z > height - 4 * kW) continue;
      const double phi = out.packing_fraction[k * s.grid.rho_m.size() + j];
      sum += rho * phi, weight += rho, worst = std::max(worst, std::abs(phi / kPhi - 1));
    }
  // One particle per cell: the bulk mean moves only with the particles of the cells its
  // rho-weighted window straddles at its edges (within 4w + a cell of them, about 26 000
  // cells against 19 000 inside), each by at most a cell's step of the window, a / 8w of its
  // weight 1/V (Popoviciu: a variance of at most (range)^2 / 4): sd <= sqrt(26e3) / 2 x
  // 0.24 / 19e3 = 0.1 %. 1 % is 10 sd; a kernel off by its cut's 4.6 % fails.
  CHECK(sum / weight == Approx(kPhi).epsilon(0.01));
  WARN("the worst bulk node is " << 100 * worst << " % off (one ring's own noise)");
}

TEST_CASE("DEM fields: the free surface and the floor fall off as the kernel predicts") {
  const double half = 19 * kCell, height = 20 * kCell;
  const auto ps = test::stratified_packing(half, height, kCell, kW, kRhoP, 12);
  const auto [s, out] = grain(ps);
  const std::size_t nr = s.grid.rho_m.size();
  for (std::size_t k = 0; k < s.grid.z_m.size(); ++k) {
    const double z = s.grid.z_m[k];
    if (std::abs(z - height) > 5 * kW && std::abs(z) > 5 * kW) continue;
    double sum = 0, weight = 0;
    for (std::size_t j = 1; j < nr; ++j)
      if (s.grid.rho_m[j] + 4 * kW <= half) sum += s.grid.rho_m[j] * out.packing_fraction[k * nr + j], weight += s.grid.rho_m[j];
    // A uniform slab below the surface: phi times the kernel's mass below it (and above the floor).
    const double want = kPhi * (marginal_cdf(height - z, kW) - marginal_cdf(-z, kW));
    // Noise: the row's rho-weighted mean is sum_i v_p f(z - z_i) / area over the particles
    // within 4w of it (f the kernel's marginal, area pi (half - 4w)^2 = 3240 mm^2). One
    // particle per cell: each moves it by at most v_p a max|f'| / area = 3.1e-4 about its
    // cell's value (max|f'| = 0.127 / w^2), a variance of at most a quarter of that squared
    // (Popoviciu), over the 3780 cells within 4w: sd <= 0.0096. 0.03 is 3 of those bounds;
    // the MercuryCG convention (standard deviation w, not sqrt(2) w) moves the profile by 0.05.
    INFO("z = " << z << " m: phi " << sum / weight << ", the kernel predicts " << want);
    CHECK(sum / weight == Approx(want).margin(0.03));
  }
}

TEST_CASE("DEM fields: rigid motions: V exact, no kinetic pressure for a translation") {
  const double half = 8 * kCell, height = 8 * kCell, vz = -1.7, omega = 30;
  auto ps = test::stratified_packing(half, height, kCell, kW, kRhoP, 13);
  SECTION("a translation") {
    // Along the axis: a horizontal one is no axisymmetric flow (its V_rho = v cos(theta)
    // averages to 0 over the ring, and its |v|^2 counts as kinetic pressure).
    for (auto& p : ps) p.vz = vz;
    const FieldFrame out = grain(ps).out;
    for (std::size_t i = 0; i < out.packing_fraction.size(); ++i) {
      if (out.packing_fraction[i] == 0) continue;
      CHECK(out.velocity_z_mps[i] == Approx(vz).epsilon(1e-12));  // P / rho of one velocity: rounding
      // sum m |v|^2 w0 - |P|^2 / rho cancels to rounding of the whole, rho v^2 <= 92 x 2.9.
      CHECK(out.kinetic_pressure_pa[i] < 1e-12 * kRhoP * vz * vz);
    }
  }
  SECTION("a rotation about the axis") {
    for (auto& p : ps) p.vx = -omega * p.y, p.vy = omega * p.x, p.vz = vz;
    const FieldFrame out = grain(ps).out;
    for (std::size_t i = 0; i < out.packing_fraction.size(); ++i) {
      if (out.packing_fraction[i] == 0) continue;
      CHECK(out.velocity_z_mps[i] == Approx(vz).epsilon(1e-12));
      CHECK(std::abs(out.velocity_rho_mps[i]) < 1e-12 * omega * half);  // v_rho = 0 to rounding
    }
  }
}

TEST_CASE("DEM fields: Maxwellian fluctuations give p_k = 3 rho T") {
  const double half = 19 * kCell, height = 20 * kCell, temperature = 0.04;  // T = <v_x^2> [m^2/s^2]
  auto ps = test::stratified_packing(half, height, kCell, kW, kRhoP, 14);
  std::mt19937_64 rng(15);
  std::normal_distribution<double> g(0, std::sqrt(temperature));
  for (auto& p : ps) p.vx = g(rng), p.vy = g(rng), p.vz = g(rng);
  FieldsOptions opt;
  opt.width_m = kW, opt.axis_x_m = opt.axis_y_m = 0;
  const DumpFrame f = test::to_frame(ps);
  const FieldsSetup s = setup_fields(opt, f);
  CoarseGrainer cg(s);
  FieldFrame out;
  cg.process(f, out);
  const CgKernel kernel(kW);
  // Nodes 8w apart in rho and z: their kernels' supports are disjoint, so their noise is
  // independent. At each, given the positions: E p_k = 3 T rho - T (S0 + 2 S1) / rho (the
  // mean velocity's own noise, S_n = sum m^2 w_n^2), sd ~ T sqrt(6 S0) (|v|^2 of 3 Gaussian
  // components has variance 6 T^2; the mean velocity's share is O(1 / N_eff) of it).
  const std::size_t nr = s.grid.rho_m.size();
  double zsum = 0;
  int nodes = 0;
  for (std::size_t k = 0; k < s.grid.z_m.size(); k += 8)
    for (std::size_t j = 8; j < nr; j += 8) {
      const double rho = s.grid.rho_m[j], z = s.grid.z_m[k];
      if (rho + 4 * kW > half || z < 4 * kW || z > height - 4 * kW) continue;
      double m = 0, s0 = 0, s1 = 0;
      for (const auto& p : ps) {
        const auto w = kernel.ring_means(rho, std::hypot(p.x, p.y), z - p.z);
        m += p.mass * w[0], s0 += p.mass * p.mass * w[0] * w[0], s1 += p.mass * p.mass * w[1] * w[1];
      }
      const double want = 3 * temperature * m - temperature * (s0 + 2 * s1) / m, sd = temperature * std::sqrt(6 * s0);
      const double zscore = (out.kinetic_pressure_pa[k * nr + j] - want) / sd;
      INFO("rho " << rho << " z " << z << ": p_k / 3 rho T = " << out.kinetic_pressure_pa[k * nr + j] / (3 * temperature * m));
      CHECK(std::abs(zscore) < 4.5);  // 4.5 sd: one node in 1e5 beyond by chance
      zsum += zscore, ++nodes;
    }
  REQUIRE(nodes >= 9);
  CHECK(std::abs(zsum) / std::sqrt(nodes) < 4);  // the mean over independent nodes: a bias shows here
}

TEST_CASE("DEM fields: mass conservation: the integral of rho is the particles' mass") {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  for (double cell : {kW, kW / 2}) {
    std::vector<test::Particle> ps(2000);
    double total = 0, worst = 0;
    for (auto& p : ps) {
      const double r = 12e-3 * std::sqrt(u(rng)), th = 2 * M_PI * u(rng);
      p.x = r * std::cos(th), p.y = r * std::sin(th), p.z = 6e-3 * u(rng), p.radius = kW, p.mass = 1e-6;
      total += p.mass;
    }
    FieldsOptions opt;
    opt.cell_rho_m = opt.cell_z_m = cell;
    opt.particle_density_kg_m3 = 1;  // the packing fraction is then the mass density
    const auto integral = [&](const std::vector<test::Particle>& some) {
      FieldsOptions o = opt;
      o.width_m = kW, o.axis_x_m = o.axis_y_m = 0, o.rho_max_m = 20e-3, o.z_min_m = -6e-3, o.z_max_m = 12e-3;
      const DumpFrame f = test::to_frame(some);
      CoarseGrainer cg(setup_fields(o, f));
      FieldFrame out;
      cg.process(f, out);
      const auto& g = cg.setup().grid;
      double sum = 0;  // the grid reaches 4w beyond every particle: the end terms vanish
      for (std::size_t k = 0; k < g.z_m.size(); ++k)
        for (std::size_t j = 0; j < g.rho_m.size(); ++j)
          sum += out.packing_fraction[k * g.rho_m.size() + j] * 2 * M_PI * g.rho_m[j] * cell * cell;
      return sum;
    };
    // One particle: the field is smooth but at its support's edge (|R| = 4w, where the kernel
    // jumps by A exp(-4)): the grid's sum errs by at most the kernel's mass in a shell one
    // cell thick there, A exp(-4) 4 pi (4w)^2 h = 0.043 h / w.
    for (int i = 0; i < 20; ++i) worst = std::max(worst, std::abs(integral({ps[i]}) / ps[i].mass - 1));
    INFO("cell " << cell << ": a single particle's worst error " << worst);
    CHECK(worst < 0.043 * cell / kW);
    // Many at random offsets to the grid: the errors average out (a grid sum averaged over a
    // uniform offset is the exact integral), sd <= 0.043 h/w / sqrt(2000) = 0.1 % at h = w.
    CHECK(integral(ps) == Approx(total).epsilon(4 * 0.043 * cell / kW / std::sqrt(2000.0)));
  }
}

TEST_CASE("DEM fields: the intruder is no part of the bed, and its motion is recorded") {
  auto ps = test::stratified_packing(4 * kCell, 4 * kCell, kCell, kW, kRhoP, 31);
  FieldsOptions opt;
  opt.intruder_type = 2, opt.rho_max_m = 15e-3, opt.z_min_m = -5e-3, opt.z_max_m = 15e-3;
  const FieldFrame bed = grain(ps, opt).out;
  test::Particle sphere;
  sphere.type = 2, sphere.x = 1e-3, sphere.y = -2e-3, sphere.z = 4e-3, sphere.vz = -2.3, sphere.radius = 5e-3, sphere.mass = 4e-3;
  ps.push_back(sphere);
  const FieldFrame with = grain(ps, opt).out;
  CHECK(with.packing_fraction == bed.packing_fraction);
  CHECK(with.bed_particles == bed.bed_particles);
  CHECK(with.intruder_position_m == std::array<double, 3>{1e-3, -2e-3, 4e-3});
  CHECK(with.intruder_velocity_mps == std::array<double, 3>{0, 0, -2.3});
  CHECK(std::isnan(bed.intruder_position_m[0]));
  ps.push_back(sphere);
  CHECK_THROWS_WITH(grain(ps, opt), Catch::Contains("more than one particle of the intruder's type 2"));
}

TEST_CASE("DEM fields: bad options and frames name the field") {
  auto ps = test::stratified_packing(2 * kCell, 2 * kCell, kCell, kW, kRhoP, 41);
  DumpFrame f = test::to_frame(ps);
  FieldsOptions o;
  o.width_m = -1;
  CHECK_THROWS_WITH(setup_fields(o, f), Catch::Contains("fields.width_m = -1"));
  o = {};
  o.z_min_m = 1, o.z_max_m = 0;
  CHECK_THROWS_WITH(setup_fields(o, f), Catch::Contains("fields.z_max_m"));
  o = {};
  f.has_mass = false, f.mass.clear();
  CHECK_THROWS_WITH(setup_fields(o, f), Catch::Contains("particle_density_kg_m3"));
  o.cell_rho_m = o.cell_z_m = 1e-6;
  o.particle_density_kg_m3 = 92;
  CHECK_THROWS_WITH(setup_fields(o, f), Catch::Contains("coarser --cell"));
}
