#pragma once
// The bed's refractive index from the paths themselves: inside the bed each leg's optical
// path is n times the length it runs through the beads, and the legs to different receivers
// cross different lengths, so a wrong n leaves residuals the positions cannot absorb. The
// estimate minimises the locate residuals of the samples deep in the bed over n (golden
// section on the residual sum, smooth in n); its sigma comes from the sum's curvature.
#include <cstddef>
#include <string>

#include "libradar/locate/locate.h"

namespace radar {

struct BedIndexOptions {
  double min_index = 1.0;      // search range of n_bed / n_air, [1, 2)
  double max_index = 1.3;      // (min_index, 2]
  double min_depth_m = 0.01;   // samples whose centre is at least this far below the surface, (0, 1] m
  double tolerance = 1e-6;     // on the index, (0, 1e-2]
  void validate() const;       // ConfigError naming "bed_index.<field>"
};

struct BedIndexResult {
  bool ok = false;
  std::string message = "bed index estimation never ran";
  double index = 1.0;          // n_bed / n_air
  double sigma = 0.0;          // 1-sigma
  std::size_t samples = 0;     // samples deep enough to use
};

// paths [n * R] at the output samples with per-sample path sigma `path_sigma_m` (after
// smoothing) and `independent` samples between independent noise; `positions` [n] a first
// solution (any index) for the starts and the depth selection.
BedIndexResult estimate_bed_index(const Geometry& g, const Scene& scene, const LocateOptions& locate,
                                  const double* paths, const Vec3* positions, std::size_t n, double path_sigma_m,
                                  double independent, const BedIndexOptions& opt);

}  // namespace radar
