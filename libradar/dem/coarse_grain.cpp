#include "libradar/dem/coarse_grain.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar {
namespace {

constexpr double kMaxNodes = 5e7;  // 1.6 GB of accumulators and fields: a grid made by mistake

bool bed(const DumpFrame& f, std::size_t i, int intruder) { return intruder == 0 || f.type[i] != intruder; }

double particle_mass(const DumpFrame& f, std::size_t i, double rho_p) {
  const double r = f.radius[i];
  return f.has_mass ? f.mass[i] : rho_p * 4 * M_PI / 3 * r * r * r;
}

}  // namespace

const std::vector<Field<FieldsOptions>>& FieldsOptions::fields() {
  using O = FieldsOptions;
  static const std::vector<Field<O>> f = {
      number("width_m", &O::width_m, 0, 1, "m", "the kernel's w (NaN: the mean particle radius)", Bounds::OpenLow, true),
      number("cell_rho_m", &O::cell_rho_m, 0, 1, "m", "the grid's step in rho (NaN: w)", Bounds::OpenLow, true),
      number("cell_z_m", &O::cell_z_m, 0, 1, "m", "the grid's step in z (NaN: w)", Bounds::OpenLow, true),
      number("axis_x_m", &O::axis_x_m, -1e3, 1e3, "m", "the container's axis, x (NaN: the box's centre)", Bounds::Closed, true),
      number("axis_y_m", &O::axis_y_m, -1e3, 1e3, "m", "the container's axis, y (NaN: the box's centre)", Bounds::Closed, true),
      number("rho_max_m", &O::rho_max_m, 0, 1e3, "m", "the outermost ring (NaN: the bed's + 4w)", Bounds::OpenLow, true),
      number("z_min_m", &O::z_min_m, -1e3, 1e3, "m", "the grid's lowest row (NaN: the bed's - 4w)", Bounds::Closed, true),
      number("z_max_m", &O::z_max_m, -1e3, 1e3, "m", "the grid's highest row (NaN: the bed's + 4w)", Bounds::Closed, true),
      number("intruder_type", &O::intruder_type, 0, 1e6, "", "the intruder's particle type, 0: none"),
      number("particle_density_kg_m3", &O::particle_density_kg_m3, 0, 1e5, "kg/m^3",
             "rho_p for the packing fraction (NaN: mass over volume)", Bounds::OpenLow, true)};
  return f;
}

void FieldsOptions::validate() const {
  validate_fields(*this, fields(), "fields");
  if (z_min_m >= z_max_m)
    throw ConfigError(fmt::format("fields.z_max_m = {}: must be above z_min_m = {}", z_max_m, z_min_m));
}

FieldsSetup setup_fields(const FieldsOptions& given, const DumpFrame& f) {
  given.validate();
  FieldsOptions o = given;
  double radius = 0, rho_max = 0, zlo = INFINITY, zhi = -INFINITY, density = 0;
  std::size_t n = 0;
  if (std::isnan(o.axis_x_m)) o.axis_x_m = 0.5 * (f.box[0] + f.box[1]);
  if (std::isnan(o.axis_y_m)) o.axis_y_m = 0.5 * (f.box[2] + f.box[3]);
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!bed(f, i, o.intruder_type)) continue;
    const double r = f.radius[i];
    ++n, radius += r, zlo = std::min(zlo, f.z[i]), zhi = std::max(zhi, f.z[i]);
    rho_max = std::max(rho_max, std::hypot(f.x[i] - o.axis_x_m, f.y[i] - o.axis_y_m));
    if (f.has_mass) density += f.mass[i] / (4 * M_PI / 3 * r * r * r);
  }
  if (n == 0) throw DataError(f.source, "the frame holds no bed particle (all of the intruder's type?)");
  if (std::isnan(o.particle_density_kg_m3)) {
    if (!f.has_mass)
      throw ConfigError("fields.particle_density_kg_m3: the dump has no mass column: give the particles' density");
    o.particle_density_kg_m3 = density / double(n);
  }
  if (std::isnan(o.width_m)) o.width_m = radius / double(n);
  if (std::isnan(o.cell_rho_m)) o.cell_rho_m = o.width_m;
  if (std::isnan(o.cell_z_m)) o.cell_z_m = o.width_m;
  const double cut = 4 * o.width_m;
  if (std::isnan(o.rho_max_m)) o.rho_max_m = rho_max + cut;
  if (std::isnan(o.z_min_m)) o.z_min_m = std::isnan(o.z_max_m) ? zlo - cut : std::min(zlo - cut, o.z_max_m - o.cell_z_m);
  if (std::isnan(o.z_max_m)) o.z_max_m = std::max(zhi + cut, o.z_min_m + o.cell_z_m);
  o.validate();
  const double nr = std::ceil(o.rho_max_m / o.cell_rho_m - 1e-9) + 1;
  const double nz = std::ceil((o.z_max_m - o.z_min_m) / o.cell_z_m - 1e-9) + 1;
  if (nr * nz > kMaxNodes)
    throw ConfigError(fmt::format("fields: a grid of {} x {} nodes (over {:g}): give a coarser --cell", nz, nr, kMaxNodes));
  FieldsSetup s{o, {}};
  for (std::size_t j = 0; j < std::size_t(nr); ++j) s.grid.rho_m.push_back(double(j) * o.cell_rho_m);
  for (std::size_t k = 0; k < std::size_t(nz); ++k) s.grid.z_m.push_back(o.z_min_m + double(k) * o.cell_z_m);
  return s;
}

CoarseGrainer::CoarseGrainer(const FieldsSetup& setup) : setup_(setup), kernel_(setup.options.width_m) {
  const std::size_t n = setup_.grid.nodes();
  for (auto* a : {&mass_, &p_rho_, &p_theta_, &p_z_, &kinetic_}) a->assign(n, 0.0);
}

void CoarseGrainer::deposit(double rho_i, double z_i, double m, const std::array<double, 4>& v) {
  const FieldsOptions& o = setup_.options;
  const std::size_t nr = setup_.grid.rho_m.size(), nz = setup_.grid.z_m.size();
  const double cut = kernel_.cutoff();
  // The nodes of the (rho, z) box of +-4w about the particle; ring_means drops the corners.
  const auto range = [](double lo, double hi, double step, std::size_t n) {
    const double a = std::max(0.0, std::ceil(lo / step)), b = std::min(double(n) - 1, std::floor(hi / step));
    return std::pair<std::size_t, std::size_t>(std::size_t(a), b >= a ? std::size_t(b) + 1 : std::size_t(a));
  };
  const auto [j0, j1] = range(rho_i - cut, rho_i + cut, o.cell_rho_m, nr);
  const auto [k0, k1] = range(z_i - cut - o.z_min_m, z_i + cut - o.z_min_m, o.cell_z_m, nz);
  for (std::size_t k = k0; k < k1; ++k) {
    const double dz = setup_.grid.z_m[k] - z_i;
    for (std::size_t j = j0; j < j1; ++j) {
      const auto [w0, w1] = kernel_.ring_means(setup_.grid.rho_m[j], rho_i, dz);
      if (w0 == 0) continue;
      const std::size_t at = k * nr + j;
      const double mw0 = m * w0, mw1 = m * w1;
      mass_[at] += mw0, p_z_[at] += mw0 * v[2], kinetic_[at] += mw0 * v[3];
      p_rho_[at] += mw1 * v[0], p_theta_[at] += mw1 * v[1];
    }
  }
}

void CoarseGrainer::process(const DumpFrame& f, FieldFrame& out) {
  const FieldsOptions& o = setup_.options;
  for (auto* a : {&mass_, &p_rho_, &p_theta_, &p_z_, &kinetic_}) std::fill(a->begin(), a->end(), 0.0);
  out.time_s = f.time_s;
  out.intruder_position_m.fill(NAN), out.intruder_velocity_mps.fill(NAN), out.intruder_radius_m = NAN;
  out.bed_particles = 0;
  bool intruder = false;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!bed(f, i, o.intruder_type)) {
      if (intruder) throw DataError(f.source, fmt::format("more than one particle of the intruder's type {}", o.intruder_type));
      intruder = true;
      out.intruder_position_m = {f.x[i], f.y[i], f.z[i]}, out.intruder_velocity_mps = {f.vx[i], f.vy[i], f.vz[i]};
      out.intruder_radius_m = f.radius[i];
      continue;
    }
    const double dx = f.x[i] - o.axis_x_m, dy = f.y[i] - o.axis_y_m, rho_i = std::hypot(dx, dy);
    // On the axis any direction is radial: the radial and azimuthal parts then weigh w1 = 0.
    const double ex = rho_i > 0 ? dx / rho_i : 1, ey = rho_i > 0 ? dy / rho_i : 0;
    const double vx = f.vx[i], vy = f.vy[i], vz = f.vz[i];
    deposit(rho_i, f.z[i], particle_mass(f, i, o.particle_density_kg_m3),
            {ex * vx + ey * vy, ex * vy - ey * vx, vz, vx * vx + vy * vy + vz * vz});
    ++out.bed_particles;
  }
  const std::size_t n = mass_.size();
  for (auto* a : {&out.packing_fraction, &out.velocity_z_mps, &out.velocity_rho_mps, &out.kinetic_pressure_pa})
    a->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double m = mass_[i];
    out.packing_fraction[i] = m / o.particle_density_kg_m3;
    if (m <= 0) {
      out.velocity_z_mps[i] = out.velocity_rho_mps[i] = NAN, out.kinetic_pressure_pa[i] = 0;
      continue;
    }
    const double pr = p_rho_[i], pt = p_theta_[i], pz = p_z_[i];
    out.velocity_z_mps[i] = pz / m, out.velocity_rho_mps[i] = pr / m;
    // >= 0 by Cauchy-Schwarz (0 <= |w1| <= w0); the max only drops rounding's sign.
    out.kinetic_pressure_pa[i] = std::max(0.0, kinetic_[i] - (pr * pr + pt * pt + pz * pz) / m);
  }
}

}  // namespace radar
