#include "libradar/locate/bed_index.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "libradar/base/errors.h"

namespace radar {

void BedIndexOptions::validate() const {
  require(min_index >= 1 && min_index < 2, "bed_index.min_index", min_index, "in [1, 2)");
  require(max_index > min_index && max_index <= 2, "bed_index.max_index", max_index, "in (min_index, 2]");
  require(min_depth_m > 0 && min_depth_m <= 1, "bed_index.min_depth_m", min_depth_m, "in (0, 1] m");
  require(tolerance > 0 && tolerance <= 1e-2, "bed_index.tolerance", tolerance, "in (0, 1e-2]");
}

BedIndexResult estimate_bed_index(const Geometry& g, const Scene& scene, const LocateOptions& locate,
                                  const double* paths, const Vec3* positions, std::size_t n, double path_sigma_m,
                                  double independent, const BedIndexOptions& opt) {
  opt.validate();
  BedIndexResult r;
  const std::size_t R = g.rx.size();
  std::vector<std::size_t> deep;
  for (std::size_t i = 0; i < n; ++i)
    if (positions[i].z() < scene.bed_surface_z_m - opt.min_depth_m) deep.push_back(i);
  r.samples = deep.size();
  if (deep.size() < 10) {
    r.message = fmt::format("{} samples deeper than {} mm in the bed: too few to estimate its index", deep.size(),
                            1e3 * opt.min_depth_m);
    return r;
  }
  BedModel bed = BedModel::from_scene(scene);
  // Residual sum of squares over the deep samples with the bed at index n_bed.
  auto rss = [&](double index) {
    bed.excess_index = index / scene.refractive_index - 1.0;
    const Locator loc(g, bed, locate);
    double sum = 0;
    for (std::size_t i : deep) {
      Vec3 p = positions[i];
      double res2;
      int iterations;
      loc.solve(paths + i * R, p, res2, iterations);
      sum += res2;
    }
    return sum;
  };
  const double phi = (std::sqrt(5.0) - 1) / 2;
  double a = opt.min_index, b = opt.max_index, c = b - phi * (b - a), d = a + phi * (b - a);
  double fc = rss(c), fd = rss(d);
  while (b - a > opt.tolerance) {
    if (fc < fd)
      b = d, d = c, fd = fc, c = b - phi * (b - a), fc = rss(c);
    else
      a = c, c = d, fc = fd, d = a + phi * (b - a), fd = rss(d);
  }
  r.index = 0.5 * (a + b);
  // sigma from the curvature: RSS(n) = RSS_min + (n - n^)^2 sigma_d^2 / sigma_n^2 per
  // independent sample, so sigma_n^2 = 2 sigma_d^2 independent / RSS''.
  const double h = std::max(1e-4, 10 * opt.tolerance);
  const double curvature = (rss(r.index + h) - 2 * rss(r.index) + rss(r.index - h)) / (h * h);
  if (!(curvature > 0)) {
    r.message = "the paths do not determine the bed's index (the residuals do not change with it)";
    return r;
  }
  r.sigma = std::sqrt(2 * path_sigma_m * path_sigma_m * independent / curvature);
  // Residuals beyond the noise (what the IQ fit leaves) scale the sigma up: reduced chi-square
  // of the deep samples, R - 1 (vertical) or R - 3 degrees of freedom each.
  const double dof = double(deep.size()) * double(R - (locate.vertical ? 1 : 3));
  if (dof > 0) r.sigma *= std::sqrt(std::max(1.0, rss(r.index) / (dof * path_sigma_m * path_sigma_m)));
  if (r.index - opt.min_index < 2 * opt.tolerance || opt.max_index - r.index < 2 * opt.tolerance) {
    r.message = fmt::format("the bed index runs to the end of its search range ({:.4f})", r.index);
    return r;
  }
  r.ok = true;
  r.message = fmt::format("bed index estimated from {} samples in the bed: {:.5f} +- {:.2g}", deep.size(), r.index,
                          r.sigma);
  return r;
}

}  // namespace radar
