#pragma once
// Coarse-grained fields of a DEM frame (DESIGN.md §6; docs/dem.md, "Coarse-grained fields"):
// the bed's mass density, packing fraction, velocity and kinetic pressure on a (rho, z) grid,
// averaged over the azimuth about the container's axis, with the study's truncated Gaussian
// (cg_kernel.h). Each particle visits only the nodes within 4w of it in (rho, z): the cost
// is particles x nodes-within-cutoff, never particles x nodes.
//
//   rho(r)   = sum_i m_i phi(r - r_i)                 phi = rho / rho_p
//   P(r)     = sum_i m_i v_i phi(r - r_i)             V = P / rho
//   p_k(r)   = tr sum_i m_i v'_i v'_i phi(r - r_i),   v'_i = v_i - V(r) (the mean at the field point)
//            = sum_i m_i |v_i|^2 phi - rho |V|^2      (one pass: the identity, since P = rho V)
//
// The azimuthal means treat V's cylindrical components (rho, theta, z) as the axisymmetric
// mean flow; |V|^2 includes V_theta, so a swirl is no kinetic pressure.
#include <array>
#include <cstddef>
#include <limits>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/dem/cg_kernel.h"
#include "libradar/dem/dump_reader.h"

namespace radar {

struct FieldsOptions {
  static constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
  double width_m = kUnset;       // the kernel's w, (0, 1] m; NaN: the bed's mean particle radius (first frame)
  double cell_rho_m = kUnset;    // the grid's step in rho, (0, 1] m; NaN: w
  double cell_z_m = kUnset;      // the grid's step in z, (0, 1] m; NaN: w
  double axis_x_m = kUnset;      // the container's axis, [-1e3, 1e3] m; NaN: the box's centre
  double axis_y_m = kUnset;
  double rho_max_m = kUnset;     // the outermost ring, (0, 1e3] m; NaN: the bed's farthest particle (first frame) + 4w
  double z_min_m = kUnset;       // the grid's lowest and highest rows, [-1e3, 1e3] m; NaN: the bed's
  double z_max_m = kUnset;       //   extent in the first frame -+ 4w
  int intruder_type = 0;         // the intruder's particle type, [0, 1e6]; 0: none (types start at 1)
  double particle_density_kg_m3 = kUnset;  // rho_p, (0, 1e5] kg/m^3; NaN: the dump's mass over the volume
  static const std::vector<Field<FieldsOptions>>& fields();
  void validate() const;  // ConfigError naming the field; also z_min < z_max
};

// The (rho, z) grid: rho_m[j] = j * cell_rho_m from the axis, z_m[k] = z_min + k * cell_z_m;
// a field is [Nz, Nr], row-major (index k * Nr + j).
struct FieldGrid {
  std::vector<double> rho_m, z_m;
  std::size_t nodes() const { return rho_m.size() * z_m.size(); }
};

// The options with every NaN resolved from the first frame, and the grid. DataError (naming
// the frame) for a frame without bed particles; ConfigError for a dump without masses and no
// particle density, or a grid beyond 5e7 nodes.
struct FieldsSetup {
  FieldsOptions options;  // resolved: no NaN
  FieldGrid grid;
};
FieldsSetup setup_fields(const FieldsOptions& opt, const DumpFrame& first);

// One frame's fields, arrays [Nz, Nr]. Where no particle reaches a node: packing fraction 0,
// kinetic pressure 0 and the velocities NaN (no mass to move).
struct FieldFrame {
  double time_s = 0;
  std::vector<double> packing_fraction, velocity_z_mps, velocity_rho_mps, kinetic_pressure_pa;
  // The intruder (FieldsOptions::intruder_type): NaN when that type is absent from the frame.
  std::array<double, 3> intruder_position_m{}, intruder_velocity_mps{};
  double intruder_radius_m = 0;
  std::size_t bed_particles = 0;  // particles coarse-grained (all but the intruder)
};

// Construct once, then process frame after frame: no allocation after the first frame.
class CoarseGrainer {
 public:
  explicit CoarseGrainer(const FieldsSetup& setup);
  // DataError naming the frame if it holds more than one particle of the intruder's type.
  void process(const DumpFrame& frame, FieldFrame& out);
  const FieldsSetup& setup() const { return setup_; }

 private:
  void deposit(double rho_i, double z_i, double m, const std::array<double, 4>& v);  // v: rho, theta, z, |v|^2
  FieldsSetup setup_;
  CgKernel kernel_;
  // Per node: mass, momentum (rho, theta, z), sum of m |v|^2.
  std::vector<double> mass_, p_rho_, p_theta_, p_z_, kinetic_;
};

}  // namespace radar
