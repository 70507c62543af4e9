// radar dem fields DUMP... -o FIELDS.h5   coarse-grained fields of a DEM run (docs/dem.md)
#include <fmt/format.h>

#include <memory>

#include "apps/commands.h"
#include "apps/progress.h"
#include "libradar/base/errors.h"
#include "libradar/dem/fields_file.h"

namespace radar::app {
namespace {

struct FieldsArgs {
  std::vector<std::string> dumps;
  std::string output;
  std::vector<double> cell, axis, z_range;
  FieldsOptions opt;
  DumpReaderOptions dump;
  bool force = false, quiet = false;
};

// A pair option ("--cell DR,DZ") into its two fields; nothing when not given.
void pair(const std::vector<double>& v, double& a, double& b) {
  if (v.size() == 2) a = v[0], b = v[1];
}

int run_fields(const FieldsArgs& a, const std::string& command_line) {
  FieldsOptions opt = a.opt;
  pair(a.cell, opt.cell_rho_m, opt.cell_z_m);
  pair(a.axis, opt.axis_x_m, opt.axis_y_m);
  pair(a.z_range, opt.z_min_m, opt.z_max_m);
  Progress bar("radar dem fields", !a.quiet);
  const FieldsSummary s = write_fields(a.dumps, a.output, opt, a.dump, Provenance::current(command_line), a.force,
                                       [&](std::size_t frames, double fraction, double t) {
                                         bar.update(fraction, fmt::format("frame {}, t = {:.4g} s", frames, t));
                                       });
  bar.done();
  const FieldsOptions& o = s.setup.options;
  if (!a.quiet)
    fmt::print("{} frames of {} files, {} bed particles; w {:.4g} mm, grid {} x {} (rho to {:.4g} mm, z {:.4g} to {:.4g} mm, "
               "cells {:.3g} x {:.3g} mm), rho_p {:.4g} kg/m^3; {:.3g} particles/s; wrote {}\n",
               s.frames, s.files, s.bed_particles, 1e3 * o.width_m, s.setup.grid.z_m.size(), s.setup.grid.rho_m.size(),
               1e3 * o.rho_max_m, 1e3 * o.z_min_m, 1e3 * o.z_max_m, 1e3 * o.cell_rho_m, 1e3 * o.cell_z_m,
               o.particle_density_kg_m3, double(s.frames * s.bed_particles) / s.seconds, a.output);
  return 0;
}

}  // namespace

Command add_dem_fields(CLI::App& dem, const std::string& command_line) {
  auto a = std::make_shared<FieldsArgs>();
  auto* app = dem.add_subcommand("fields", "Coarse-grain LIGGGHTS/LAMMPS dumps into fields on a (rho, z) grid (FIELDS.h5)");
  app->add_option("dumps", a->dumps, "`dump custom` text files (id type x y z vx vy vz radius [mass]), any order")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("-o,--output", a->output, "the fields file to write (HDF5, radar-dem-fields)")->required();
  app->add_option("--timestep", a->dump.timestep_s, "the engine's step [s]: a frame's time is TIMESTEP x DT "
                                                    "where the dump has no ITEM: TIME");
  app->add_option("--width", a->opt.width_m, "the kernel's w [m] (default: the mean particle radius)");
  app->add_option("--cell", a->cell, "the grid's steps DR,DZ [m] (default: w, w)")->delimiter(',')->expected(2);
  app->add_option("--axis", a->axis, "the container's axis X,Y [m] (default: the box's centre)")->delimiter(',')->expected(2);
  app->add_option("--rho-max", a->opt.rho_max_m, "the outermost ring [m] (default: the bed's farthest particle + 4w)");
  app->add_option("--z-range", a->z_range, "the grid's lowest and highest rows ZLO,ZHI [m] (default: the bed's -+ 4w)")
      ->delimiter(',')
      ->expected(2);
  app->add_option("--intruder-type", a->opt.intruder_type, "the intruder's particle type: left out of the fields, "
                                                           "its motion written to /intruder (default: none)");
  app->add_option("--particle-density", a->opt.particle_density_kg_m3,
                  "rho_p [kg/m^3] for the packing fraction (default: the dump's mass over volume)");
  app->add_flag("-f,--force", a->force, "replace FIELDS.h5 if it exists");
  app->add_flag("-q,--quiet", a->quiet, "no progress or summary");
  return {app, [a, command_line]() { return run_fields(*a, command_line); }};
}

}  // namespace radar::app
