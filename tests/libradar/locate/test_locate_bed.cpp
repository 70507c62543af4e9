// The per-sample locate through a refractive bed, swept over rigs, indices and solvers: a drop
// falls through the bed's surface and stops in it, seen by antennas 0.2 to 1 m high, 1.3 to
// 1.8 m from the bed's axis (where the legs graze the surface and the bed's term in the
// Jacobian outweighs the geometric one); every solve must converge, and its error stay within
// what the noise and the Cramer-Rao bound allow.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "libradar/locate/cramer_rao.h"
#include "libradar/locate/locate.h"
#include "tests/support.h"

using namespace radar;

namespace {

constexpr double kSigma_m = 20e-6;  // path noise per sample (a smoothed path at the bench's SNR)
constexpr double kLambda_m = 0.03;
constexpr double kFs_hz = 10e3;

// Deterministic rigs (fixed seed) as on a lab bench: the transmitter and 3 to 6 receivers on
// one side of the bed, within +-17 degrees of one azimuth, 1.3 to 1.8 m from its axis, 0.2 to
// 1 m high; and the bundled rig (tests/support.h).
std::vector<Geometry> rigs() {
  std::mt19937_64 rng(1903);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Geometry> out;
  for (int i = 0; i < 8; ++i) {
    const double az0 = 2 * M_PI * u(rng);
    const auto antenna = [&] {
      const double az = az0 + 0.6 * (u(rng) - 0.5), r = 1.3 + 0.5 * u(rng), h = 0.2 + 0.8 * u(rng);
      return Vec3(r * std::cos(az), r * std::sin(az), h);
    };
    Geometry g;
    g.tx = antenna();
    for (int k = 0; k < 3 + i % 4; ++k) g.rx.push_back(antenna());
    out.push_back(g);
  }
  out.push_back(test::bundled_geometry());
  return out;
}

// The drop: released 0.2 m above contact (centre 5 mm above the surface at z = 0), free fall,
// then a constant deceleration that stops it 6 cm below the surface, then rest; at kFs_hz.
std::vector<Vec3> trajectory() {
  const double g = 9.81, z0 = 0.205, zc = 0.005, zstop = -0.06;
  const double vc = std::sqrt(2 * g * (z0 - zc)), tc = vc / g, decel = vc * vc / (2 * (zc - zstop));
  const double ts = tc + vc / decel;
  std::vector<Vec3> out;
  for (double t = 0; t < ts + 0.01; t += 1 / kFs_hz) {
    const double z = t < tc ? z0 - 0.5 * g * t * t
                   : t < ts ? zc - vc * (t - tc) + 0.5 * decel * (t - tc) * (t - tc)
                            : zstop;
    out.emplace_back(0, 0, z);
  }
  return out;
}

// c with P(|N(0, 1)| > c) = q, by bisection (as slip_detect's threshold).
double two_sided_quantile(double q) {
  double lo = 0, hi = 40;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

enum class Solver { Fast, Accurate, Vertical, Planar };
const char* name(Solver s) {
  static const char* n[] = {"fast (free 3-D Gauss-Newton)", "accurate (Ceres)", "vertical", "planar"};
  return n[int(s)];
}

// The per-axis Cramer-Rao sigmas of the solver's unknowns at p (0 where not solved).
Vec3 crb_sigma(const Geometry& g, const BedModel& bed, const Vec3& p, Solver s, double azimuth) {
  const double snr = std::pow(kLambda_m / (2 * M_PI * kSigma_m), 2) / 2;  // sigma_d = kSigma_m
  const CramerRaoBound b = cramer_rao(g, p, std::vector<double>(g.rx.size(), snr), kLambda_m, azimuth, bed);
  if (s == Solver::Vertical) return Vec3(0, 0, b.z_sigma_vertical_m);
  if (s == Solver::Planar) return Vec3(0, 0, b.z_sigma_planar_m);
  return b.position_cov.diagonal().cwiseSqrt();
}

struct Outcome {
  std::size_t samples = 0, unconverged = 0, ceres_unconverged = 0, beyond = 0;
  double worst_pull = 0;
  std::string worst;
};

}  // namespace

TEST_CASE("Locate: through the bed on every rig, index and solver, each sample converges within its bound") {
  const std::vector<Geometry> all = rigs();
  const std::vector<Vec3> truth = trajectory();
  const Solver solvers[] = {Solver::Fast, Solver::Accurate, Solver::Vertical, Solver::Planar};
  const double indices[] = {1.0, 1.03, 1.05};
  // Per-axis errors within c sigma_CRB, c from a family-wise false alarm of 1e-3 over every
  // axis checked (Bonferroni): the estimate is efficient to first order at this noise, its
  // error Gaussian with the bound's covariance. sigma_CRB is the larger of the bounds at the
  // truth and at the estimate, which differ where a kink lies between them (a leg's chord
  // changes boundary: the point crossed the surface, a leg the rim).
  const double checks = double(all.size() * std::size(indices) * truth.size()) * (3 + 3 + 1 + 1);
  const double c = two_sided_quantile(1e-3 / checks);
  std::mt19937_64 rng(77);
  std::normal_distribution<double> noise(0, kSigma_m);
  for (std::size_t ri = 0; ri < all.size(); ++ri) {
    const Geometry& g = all[ri];
    const std::size_t R = g.rx.size();
    const double azimuth = std::atan2(g.tx.y(), g.tx.x()) + M_PI / 2;  // a plane across the line of sight
    for (double n : indices) {
      Scene scene;
      scene.bed_refractive_index = n;
      const BedModel bed = BedModel::from_scene(scene);
      std::vector<double> paths(truth.size() * R);
      for (std::size_t i = 0; i < truth.size(); ++i) {
        model_paths(g, bed, truth[i], &paths[i * R]);
        for (std::size_t k = 0; k < R; ++k) paths[i * R + k] += noise(rng);
      }
      for (Solver s : solvers) {
        LocateOptions opt;
        opt.vertical = s == Solver::Vertical;
        if (s == Solver::Planar) opt.plane_azimuth_rad = std::remainder(azimuth, 2 * M_PI);
        const Locator loc(g, bed, opt);
        Outcome o;
        Vec3 p = truth[0];
        for (std::size_t i = 0; i < truth.size(); ++i) {
          double res2;
          int iterations;
          loc.solve(&paths[i * R], p, res2, iterations);
          ++o.samples;
          o.unconverged += iterations >= opt.max_iterations;
          if (s == Solver::Accurate) o.ceres_unconverged += !refine_position_ceres(g, bed, &paths[i * R], p, false);
          const Vec3 sigma = crb_sigma(g, bed, truth[i], s, opt.plane_azimuth_rad)
                                 .cwiseMax(crb_sigma(g, bed, p, s, opt.plane_azimuth_rad));
          for (int a = 0; a < 3; ++a) {
            if (!(sigma[a] > 0)) continue;
            const double pull = std::abs(p[a] - truth[i][a]) / sigma[a];
            o.beyond += pull > c;
            if (pull > o.worst_pull)
              o.worst_pull = pull, o.worst = "sample " + std::to_string(i) + " z " + std::to_string(truth[i].z()) +
                                             " axis " + std::to_string(a);
          }
        }
        INFO("rig " << ri << " (" << R << " receivers), n = " << n << ", " << name(s) << ": worst pull "
                    << o.worst_pull << " at " << o.worst << " (bound " << c << ")");
        CHECK(o.unconverged == 0);
        CHECK(o.ceres_unconverged == 0);
        CHECK(o.beyond == 0);
      }
    }
  }
}
