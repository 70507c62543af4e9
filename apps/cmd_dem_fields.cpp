// radar dem fields DUMP... -o FIELDS.h5   coarse-grained fields of a DEM run
// radar dem cavity FIELDS.h5               the cavity's collapse, into /cavity
// radar dem pressure FIELDS.h5             the kinetic-pressure length, into /pressure_profile
// (docs/dem.md)
#include <fmt/format.h>

#include <memory>

#include "apps/commands.h"
#include "apps/progress.h"
#include "libradar/base/errors.h"
#include "libradar/dem/cavity.h"
#include "libradar/dem/fields_file.h"
#include "libradar/dem/pressure_profile.h"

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

Command add_dem_cavity(CLI::App& dem, const std::string& /*command_line*/) {
  struct Args {
    std::string fields;
    CavityOptions opt;
    bool force = false, quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto* app = dem.add_subcommand("cavity", "The cavity's profile and its collapse h = A (t_c - t)^alpha; writes /cavity");
  app->add_option("fields", a->fields, "FIELDS.h5 of radar dem fields, updated in place (atomically)")->required();
  app->add_option("--threshold", a->opt.threshold, "phi_RCP: the void's edge is where phi reaches half of it");
  app->add_option("--min-radius", a->opt.min_radius_w, "the fit's smallest neck radius, in kernel widths w");
  app->add_flag("-f,--force", a->force, "replace an existing /cavity");
  app->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  return {app, [a]() {
            const CavityResult r = analyse_cavity(read_fields_file(a->fields), a->opt);
            write_cavity_group(a->fields, r, options_json(a->opt).dump(), a->force);
            if (!a->quiet)
              fmt::print("alpha {:.3f} +- {:.3f}, t_c {:.5f} +- {:.2g} s, neck at z {:.2f} mm ({:.2f} mm below the surface); "
                         "fit over {} frames, t {:.5f} to {:.5f} s, residual RMS {:.3g} mm\n",
                         r.alpha, r.alpha_sigma, r.collapse_time_s, r.collapse_time_sigma_s, 1e3 * r.collapse_z_m,
                         1e3 * r.collapse_depth_m, r.fit_points, r.fit_start_s, r.fit_end_s, 1e3 * r.residual_rms_m);
            return 0;
          }};
}

Command add_dem_pressure(CLI::App& dem, const std::string& /*command_line*/) {
  struct Args {
    std::string fields;
    PressureOptions opt;
    bool force = false, quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto* app = dem.add_subcommand("pressure", "The kinetic pressure ahead of the intruder and its decay length xi; "
                                             "writes /pressure_profile");
  app->add_option("fields", a->fields, "FIELDS.h5 of radar dem fields --intruder-type, updated in place (atomically)")
      ->required();
  app->add_option("--sector-width", a->opt.sector_width_m, "the sector's width D [m] (default: the intruder's diameter)");
  app->add_option("--floor", a->opt.floor, "the fit ends where the mean scaled profile falls below this");
  app->add_flag("-f,--force", a->force, "replace an existing /pressure_profile");
  app->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  return {app, [a]() {
            const PressureProfile p = analyse_pressure(read_fields_file(a->fields), a->opt);
            write_pressure_group(a->fields, p, options_json(a->opt).dump(), a->force);
            if (!a->quiet)
              fmt::print("xi {:.3f} +- {:.2g} mm ({:.3f} D, D = {:.3g} mm) over {} frames, z' {:.2f} to {:.2f} mm\n",
                         1e3 * p.decay_length_m, 1e3 * p.decay_length_sigma_m, p.decay_length_m / p.sector_width_m,
                         1e3 * p.sector_width_m, p.frames_fitted, 1e3 * p.fit_from_m, 1e3 * p.fit_to_m);
            return 0;
          }};
}

}  // namespace radar::app
