#include "libradar/dem/pressure_profile.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/dem/cavity.h"
#include "libradar/fit/power_law.h"

namespace radar {
namespace {

// p_k over the rings rho <= D/2 of frame t, each weighing its annulus' area (the axis' node a
// disc of radius dr/2), per row.
std::vector<double> sector_mean(const FieldsFile& f, std::size_t t, double width) {
  const std::size_t nr = f.rho_m.size(), nz = f.z_m.size();
  const double dr = f.rho_m[1] - f.rho_m[0];
  std::vector<double> out(nz, 0.0);
  double total = 0;
  for (std::size_t j = 0; j < nr && f.rho_m[j] <= width / 2 + 1e-9 * dr; ++j) {
    const double w = j == 0 ? M_PI * dr * dr / 4 : 2 * M_PI * f.rho_m[j] * dr;
    total += w;
    for (std::size_t k = 0; k < nz; ++k) out[k] += w * f.kinetic_pressure_pa[f.at(t, k, j)];
  }
  for (double& v : out) v /= total;
  return out;
}

// The profile at height z, linear between rows; NaN off the grid.
double at_height(const std::vector<double>& p, const std::vector<double>& z, double h) {
  const double dz = z[1] - z[0], u = (h - z[0]) / dz;
  if (u < 0 || u > double(z.size() - 1)) return NAN;
  const std::size_t k = std::min(std::size_t(u), z.size() - 2);
  return p[k] + (u - double(k)) * (p[k + 1] - p[k]);
}

// The window [to, from] (z', from > to) from the frames' mean scaled profile.
std::pair<double, double> window(const PressureProfile& p, std::size_t frames, double w, double floor) {
  const std::size_t m = p.z_prime_m.size();
  std::vector<double> mean(m, NAN);
  for (std::size_t i = 0; i < m; ++i) {
    double s = 0;
    int n = 0;
    for (std::size_t t = 0; t < frames; ++t)
      if (!std::isnan(p.scaled[t * m + i])) s += p.scaled[t * m + i], ++n;
    if (n) mean[i] = s / n;
  }
  std::size_t peak = m;
  for (std::size_t i = 0; i < m && p.z_prime_m[i] <= 0; ++i)
    if (!std::isnan(mean[i]) && (peak == m || mean[i] > mean[peak])) peak = i;
  if (peak == m) throw ProcessingError("no kinetic pressure ahead of the intruder in any frame");
  const double from = p.z_prime_m[peak] - 2 * w;
  double to = from;
  for (std::size_t i = peak + 1; i-- > 0;) {
    if (p.z_prime_m[i] > from + 1e-12) continue;
    if (!(mean[i] >= floor)) break;
    to = p.z_prime_m[i];
  }
  return {from, to};
}

}  // namespace

const std::vector<Field<PressureOptions>>& PressureOptions::fields() {
  using O = PressureOptions;
  static const std::vector<Field<O>> f = {
      number("sector_width_m", &O::sector_width_m, 0, 10, "m", "the sector's width D (NaN: the intruder's diameter)",
             Bounds::OpenLow, true),
      number("floor", &O::floor, 0, 1, "", "the window ends where the mean scaled profile falls below this", Bounds::Open)};
  return f;
}

void PressureOptions::validate() const { validate_fields(*this, fields(), "pressure"); }

// One loop over the frames (the co-moving profiles), one over the window's frames (the fits):
// kept together so that the frames used by both are the same by construction.
PressureProfile analyse_pressure(const FieldsFile& f, const PressureOptions& opt) {
  opt.validate();
  if (f.intruder_position_m.empty())
    throw ProcessingError("the fields file has no intruder (make it with --intruder-type)");
  PressureProfile p;
  p.sector_width_m = std::isnan(opt.sector_width_m) ? 2 * f.intruder_radius_m : opt.sector_width_m;
  if (!(p.sector_width_m > 0)) throw ConfigError("pressure.sector_width_m: the intruder's radius is unknown: give the width");
  const std::size_t frames = f.frames(), nz = f.z_m.size();
  if (nz < 2 || f.rho_m.size() < 2) throw ProcessingError("the fields' grid has fewer than 2 rows or rings");
  const double surface = free_surface_z(f), dz = f.z_m[1] - f.z_m[0];
  std::vector<bool> used(frames, false);
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t t = 0; t < frames; ++t) {
    const double zi = f.intruder_position_m[3 * t + 2], vz = f.intruder_velocity_mps[3 * t + 2];
    used[t] = std::isfinite(zi) && !(zi > surface) && vz < 0;  // in the bed, going down: "ahead" is below
    if (used[t]) lo = std::min(lo, zi), hi = std::max(hi, zi);
  }
  if (!(lo <= hi)) throw ProcessingError("the intruder is never below the free surface and going down");
  const long m0 = long(std::floor((f.z_m.front() - hi) / dz)), m1 = long(std::ceil((f.z_m.back() - lo) / dz));
  for (long m = m0; m <= m1; ++m) p.z_prime_m.push_back(double(m) * dz);
  const std::size_t nm = p.z_prime_m.size();
  p.scaled.assign(frames * nm, NAN);
  for (std::size_t t = 0; t < frames; ++t) {
    if (!used[t]) continue;
    const std::vector<double> sector = sector_mean(f, t, p.sector_width_m);
    double top = 0;
    for (std::size_t i = 0; i < nm; ++i) {
      const double v = at_height(sector, f.z_m, f.intruder_position_m[3 * t + 2] + p.z_prime_m[i]);
      p.scaled[t * nm + i] = v, top = std::max(top, std::isnan(v) ? 0.0 : v);
    }
    for (std::size_t i = 0; i < nm; ++i) p.scaled[t * nm + i] = top > 0 ? p.scaled[t * nm + i] / top : NAN;
  }
  std::tie(p.fit_from_m, p.fit_to_m) = window(p, frames, f.width_m, opt.floor);
  double sum = 0, sum2 = 0;
  for (std::size_t t = 0; t < frames; ++t) {
    if (!used[t]) continue;
    std::vector<double> x, y;
    for (std::size_t i = 0; i < nm; ++i) {
      const double v = p.scaled[t * nm + i];
      if (p.z_prime_m[i] <= p.fit_from_m + 1e-12 && p.z_prime_m[i] >= p.fit_to_m - 1e-12 && v > 0)
        x.push_back(p.z_prime_m[i]), y.push_back(std::log(v));
    }
    double xi = NAN;
    if (x.size() >= 3) {
      const LineFit line = fit_line(x, y, std::vector<double>(x.size(), 1.0));
      if (line.slope > 0) xi = 1 / line.slope;
    }
    p.frame_decay_length_m.push_back(xi);
    if (std::isnan(xi)) continue;
    sum += xi, sum2 += xi * xi, ++p.frames_fitted;
  }
  if (p.frames_fitted < 3)
    throw ProcessingError(fmt::format("{} frames with a decay to fit ahead of the intruder (3 needed), window z' {:.3g} to "
                                      "{:.3g} mm",
                                      p.frames_fitted, 1e3 * p.fit_from_m, 1e3 * p.fit_to_m));
  const double n = double(p.frames_fitted);
  p.decay_length_m = sum / n;
  p.decay_length_sigma_m = std::sqrt(std::max(0.0, (sum2 - n * p.decay_length_m * p.decay_length_m) / (n - 1)) / n);
  return p;
}

void write_pressure_group(const std::string& path, const PressureProfile& p, const std::string& options_json,
                          bool overwrite) {
  const hsize_t nm = p.z_prime_m.size(), frames = nm ? p.scaled.size() / nm : 0;
  add_fields_group(path, "pressure_profile", overwrite, [&](const h5::Node& g) {
    h5::write_doubles(g, "z_prime_m", p.z_prime_m.data(), {nm});
    h5::write_doubles(g, "scaled", p.scaled.data(), {frames, nm});
    h5::write_double_attr(g, "decay_length_m", p.decay_length_m);
    h5::write_double_attr(g, "decay_length_sigma_m", p.decay_length_sigma_m);
    const double range[2] = {p.fit_from_m, p.fit_to_m};
    h5::write_doubles_attr(g, "fit_range_m", range, 2);
    h5::write_double_attr(g, "sector_width_m", p.sector_width_m);
    h5::write_int_attr(g, "frames_fitted", static_cast<long long>(p.frames_fitted));
    h5::write_string_attr(g, "options", options_json);
  });
}

}  // namespace radar
