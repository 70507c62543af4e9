#pragma once
// Synthetic DEM frames for the dem tests: particles, their `dump custom` text, a uniform
// random packing (one particle at a uniform random place in each cell of a cubic lattice: a
// uniform density in expectation, with far smaller count fluctuations than a Poisson gas),
// and frames coarse-grained into a fields file in memory.
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "libradar/dem/dump_reader.h"
#include "libradar/dem/fields_file.h"

namespace radar::test {

struct Particle {
  long long id = 0;
  int type = 1;
  double x = 0, y = 0, z = 0, vx = 0, vy = 0, vz = 0, radius = 1e-3, mass = 1e-6;
};

struct DumpText {
  bool time = false;   // write ITEM: TIME
  bool mass = true;    // write the mass column
  std::string columns = "id type x y z vx vy vz radius mass";  // their order (mass dropped when !mass)
};

// One frame's text, LIGGGHTS' layout (box bounds "ff ff ff").
inline std::string dump_frame(long long step, double time_s, const std::vector<Particle>& ps, const DumpText& o = {},
                              double box = 0.1) {
  std::string cols = o.columns;
  if (!o.mass) cols = cols.substr(0, cols.find(" mass")) + cols.substr(cols.find(" mass") + 5);
  std::string s;
  char buf[64];
  if (o.time) snprintf(buf, sizeof buf, "%.17g", time_s), s += "ITEM: TIME\n" + std::string(buf) + "\n";
  s += "ITEM: TIMESTEP\n" + std::to_string(step) + "\nITEM: NUMBER OF ATOMS\n" + std::to_string(ps.size()) + "\n";
  snprintf(buf, sizeof buf, "%.17g %.17g\n", -box, box);
  s += "ITEM: BOX BOUNDS ff ff ff\n" + std::string(buf) + buf + buf;
  s += "ITEM: ATOMS " + cols + "\n";
  std::vector<std::string> names;
  for (std::size_t i = 0, j; i < cols.size(); i = j + 1) {
    j = cols.find(' ', i);
    if (j == std::string::npos) j = cols.size();
    names.push_back(cols.substr(i, j - i));
  }
  for (const Particle& p : ps) {
    std::string line;
    for (const std::string& n : names) {
      if (n == "id") line += std::to_string(p.id);
      else if (n == "type") line += std::to_string(p.type);
      else {
        const double v = n == "x" ? p.x : n == "y" ? p.y : n == "z" ? p.z : n == "vx" ? p.vx : n == "vy" ? p.vy
                       : n == "vz" ? p.vz : n == "radius" ? p.radius : n == "mass" ? p.mass : 0.0;
        snprintf(buf, sizeof buf, "%.17g", v);
        line += buf;
      }
      line += ' ';
    }
    line.back() = '\n';
    s += line;
  }
  return s;
}

inline void write_text(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// The particles as a frame, as a reader would deliver it.
inline DumpFrame to_frame(const std::vector<Particle>& ps, double time_s = 0, double box = 0.1) {
  DumpFrame f;
  f.time_s = time_s;
  f.box = {-box, box, -box, box, -box, box};
  f.has_mass = true;
  f.source = "synthetic";
  for (const Particle& p : ps) {
    f.id.push_back(p.id), f.type.push_back(p.type), f.x.push_back(p.x), f.y.push_back(p.y), f.z.push_back(p.z);
    f.vx.push_back(p.vx), f.vy.push_back(p.vy), f.vz.push_back(p.vz), f.radius.push_back(p.radius), f.mass.push_back(p.mass);
  }
  return f;
}

// The box [-half, half]^2 x [0, height] tiled by cubic cells of side `cell`, one particle of
// radius r and density rho_p at a uniform random place in each: packing fraction
// (4/3 pi r^3) / cell^3 in expectation, exactly uniform.
inline std::vector<Particle> stratified_packing(double half, double height, double cell, double r, double rho_p,
                                                std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Particle> ps;
  const int nx = int(std::lround(2 * half / cell)), nz = int(std::lround(height / cell));
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nx; ++j)
      for (int k = 0; k < nz; ++k) {
        Particle p;
        p.id = static_cast<long long>(ps.size()) + 1;
        p.x = -half + (i + u(rng)) * cell, p.y = -half + (j + u(rng)) * cell, p.z = (k + u(rng)) * cell;
        p.radius = r, p.mass = rho_p * 4 * M_PI / 3 * r * r * r;
        ps.push_back(p);
      }
  return ps;
}


// Frames coarse-grained in memory into what read_fields_file would give (no file).
inline FieldsFile fields_of(const std::vector<DumpFrame>& frames, FieldsOptions opt) {
  const FieldsSetup s = setup_fields(opt, frames.front());
  CoarseGrainer cg(s);
  FieldsFile f;
  f.width_m = s.options.width_m, f.particle_density_kg_m3 = s.options.particle_density_kg_m3;
  f.rho_m = s.grid.rho_m, f.z_m = s.grid.z_m;
  FieldFrame out;
  for (const DumpFrame& frame : frames) {
    cg.process(frame, out);
    f.time_s.push_back(frame.time_s);
    f.packing_fraction.insert(f.packing_fraction.end(), out.packing_fraction.begin(), out.packing_fraction.end());
    f.velocity_z_mps.insert(f.velocity_z_mps.end(), out.velocity_z_mps.begin(), out.velocity_z_mps.end());
    f.velocity_rho_mps.insert(f.velocity_rho_mps.end(), out.velocity_rho_mps.begin(), out.velocity_rho_mps.end());
    f.kinetic_pressure_pa.insert(f.kinetic_pressure_pa.end(), out.kinetic_pressure_pa.begin(), out.kinetic_pressure_pa.end());
    if (opt.intruder_type > 0) {
      f.intruder_position_m.insert(f.intruder_position_m.end(), out.intruder_position_m.begin(), out.intruder_position_m.end());
      f.intruder_velocity_mps.insert(f.intruder_velocity_mps.end(), out.intruder_velocity_mps.begin(), out.intruder_velocity_mps.end());
      if (std::isnan(f.intruder_radius_m)) f.intruder_radius_m = out.intruder_radius_m;
    }
  }
  return f;
}

}  // namespace radar::test
