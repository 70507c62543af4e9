#include "bench/dem.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <random>

#include "libradar/dem/coarse_grain.h"

namespace radar {
namespace {

// A bed of the study's beads (radius 1.5 mm, 92 kg/m^3) at packing fraction 0.6, placed at
// random in a cylinder of radius 4 cm: n particles, with random velocities.
DumpFrame random_bed(std::size_t n) {
  const double r = 1.5e-3, radius = 0.04, volume = n * 4 * M_PI / 3 * r * r * r / 0.6;
  const double height = volume / (M_PI * radius * radius);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 0.1);
  DumpFrame f;
  f.box = {-radius, radius, -radius, radius, 0, height};
  f.has_mass = true, f.source = "bench";
  for (std::size_t i = 0; i < n; ++i) {
    const double rho = radius * std::sqrt(u(rng)), th = 2 * M_PI * u(rng);
    f.id.push_back(static_cast<long long>(i) + 1), f.type.push_back(1), f.radius.push_back(r), f.mass.push_back(92 * 4 * M_PI / 3 * r * r * r);
    f.x.push_back(rho * std::cos(th)), f.y.push_back(rho * std::sin(th)), f.z.push_back(height * u(rng));
    f.vx.push_back(g(rng)), f.vy.push_back(g(rng)), f.vz.push_back(g(rng));
  }
  return f;
}

}  // namespace

std::string dem_bench_markdown(bool quick) {
  const std::size_t n = quick ? 20000 : 100000;
  const DumpFrame f = random_bed(n);
  std::string md = fmt::format(
      "## DEM coarse-graining\n\n`radar dem fields`' kernel on one core: {} beads of radius 1.5 mm at random in a "
      "cylinder of radius 4 cm, w = 1.5 mm (the study's kernel, cut at 4w, exact azimuthal means), the dump's "
      "reading not included.\n\n| grid step | nodes | nodes per particle | particles/s per core |\n|---|---|---|---|\n",
      n);
  for (double cell : {1.0, 0.5}) {
    FieldsOptions o;
    o.width_m = 1.5e-3, o.cell_rho_m = o.cell_z_m = cell * 1.5e-3;
    CoarseGrainer cg(setup_fields(o, f));
    FieldFrame out;
    cg.process(f, out);  // the first frame sizes the outputs
    const auto t0 = std::chrono::steady_clock::now();
    const int reps = quick ? 1 : 3;
    for (int i = 0; i < reps; ++i) cg.process(f, out);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
    // Nodes within the cutoff of a particle away from the grid's edges: pi (4w)^2 / (dr dz).
    md += fmt::format("| {:g} w | {} | {:.0f} | {:.3g} |\n", cell, cg.setup().grid.nodes(), 16 * M_PI / (cell * cell),
                      double(n) / s);
  }
  return md;
}

}  // namespace radar
