#include "libradar/sim/sim_rig.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>
#include <vector>

#include "libradar/base/errors.h"

namespace radar {
namespace {

constexpr double kMaxNominalSigma_m = 0.1;  // beyond any tape measurement: a wrong rig, not an error

std::string point_string(const Vec3& p) { return fmt::format("{},{},{}", p.x(), p.y(), p.z()); }

[[noreturn]] void bad_release(const Vec3& p, const std::string& why) {
  throw ConfigError(fmt::format("--release-point = {}: {}", point_string(p), why));
}

}  // namespace

void SimRigOptions::validate(const SimOptions& opt) const {
  if (release_point_m) {
    const Vec3& p = *release_point_m;
    const Scene& sc = opt.scene;
    if (!p.allFinite()) bad_release(p, "must be three finite numbers [m]");
    if (std::hypot(p.x(), p.y()) >= sc.bed_radius_m)
      bad_release(p, fmt::format("must lie inside the bed (radius {} m around the lab z axis)", sc.bed_radius_m));
    const double height = p.z() - sc.contact_z_m();
    if (height <= 0)
      bad_release(p, fmt::format("must be above first contact (z > bed surface + projectile radius = {} m)",
                                 sc.contact_z_m()));
    // The scene's duration is kept (one length for the whole set); a fall that has not
    // reached the bed by the last sample gives no free fall to its end and no impact.
    const double contact_s = opt.release_time_s + std::sqrt(2 * height / sc.gravity_mps2);
    const double last_sample_s = (std::llround(opt.duration_s * opt.sample_rate_hz) - 1) / opt.sample_rate_hz;
    if (!(contact_s < last_sample_s))
      bad_release(p, fmt::format("the sphere would reach the bed at t = {:.4f} s, after the recording ends "
                                 "(duration_s = {} s in the scene): lower the point or lengthen duration_s",
                                 contact_s, opt.duration_s));
  }
  if (nominal_offset_sigma_m) {
    const double s = *nominal_offset_sigma_m;
    require(std::isfinite(s) && s >= 0 && s <= kMaxNominalSigma_m, "--nominal-offset", s, "in [0, 0.1] m");
    if (opt.nominal_geometry)
      throw ConfigError("--nominal-offset: the scene has a nominal_geometry already; use one or the other");
  }
}

void apply_sim_rig(const SimRigOptions& rig, SimOptions& opt) {
  opt.validate();  // the release check divides by gravity and reads the duration
  rig.validate(opt);
  if (rig.release_point_m) opt.scene.initial_position_m = *rig.release_point_m;
  if (rig.nominal_offset_sigma_m) {
    opt.nominal_geometry = perturb_geometry(opt.geometry, *rig.nominal_offset_sigma_m, rig.nominal_seed);
    opt.description += fmt::format("{}nominal geometry: the true one + N(0, ({} m)^2) per coordinate, seed {}",
                                   opt.description.empty() ? "" : "; ", *rig.nominal_offset_sigma_m, rig.nominal_seed);
  }
  opt.validate();  // a large offset may bring two antennas together
}

Geometry perturb_geometry(const Geometry& g, double sigma_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  constexpr double k53 = 1.0 / 9007199254740992.0;  // 2^-53: the top 53 bits as a double in [0, 1)
  std::vector<double> normals;
  while (normals.size() < 3 * (g.rx.size() + 1)) {
    const double u1 = ((rng() >> 11) + 1) * k53, u2 = (rng() >> 11) * k53;  // u1 in (0, 1]: log finite
    const double r = std::sqrt(-2 * std::log(u1));
    normals.push_back(r * std::cos(2 * M_PI * u2));
    normals.push_back(r * std::sin(2 * M_PI * u2));
  }
  Geometry out = g;
  std::size_t i = 0;
  for (int c = 0; c < 3; ++c) out.tx[c] += sigma_m * normals[i++];
  for (Vec3& rx : out.rx)
    for (int c = 0; c < 3; ++c) rx[c] += sigma_m * normals[i++];
  return out;
}

Vec3 parse_point(const std::string& text, const std::string& field) {
  std::vector<double> values;
  std::stringstream parts(text);
  std::string part;
  bool ok = true;
  while (ok && std::getline(parts, part, ',')) {
    char* end = nullptr;
    const double v = std::strtod(part.c_str(), &end);
    ok = !part.empty() && end == part.c_str() + part.size() && std::isfinite(v);
    values.push_back(v);
  }
  // getline drops a trailing empty part: "1,2,3," must not pass as three numbers.
  if (!ok || values.size() != 3 || text.empty() || text.back() == ',')
    throw ConfigError(fmt::format("{} = \"{}\": must be X,Y,Z in metres (three finite numbers)", field, text));
  return Vec3(values[0], values[1], values[2]);
}

}  // namespace radar
