// Batch track (batch_track.h): the starts, the passes and the outputs; one pass's Ceres problem
// is built in batch_track_pass.cpp. ceres/ceres.h stays in these two, so that it stays out of
// every translation unit that uses the batch track (batch_track.h is free of it).
#include "libradar/locate/batch_track.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/locate/batch_track_model.h"
#include "libradar/locate/batch_track_pass.h"
#include "libradar/locate/locate.h"

namespace radar {

void BatchTrackOptions::validate() const {
  require(knot_spacing >= 2 && knot_spacing <= 100000, "batch.knot_spacing", knot_spacing, "in [2, 100000] samples");
  require(smoothing_order == 2 || smoothing_order == 3, "batch.smoothing_order", smoothing_order, "2 or 3");
  require(smoothing_psd > 0 && smoothing_psd <= 1e20, "batch.smoothing_psd", smoothing_psd, "in (0, 1e20]");
  require(min_flight_samples >= 2 && min_flight_samples <= 1e9, "batch.min_flight_samples", min_flight_samples,
          "in [2, 1e9] samples");
  require(max_iterations >= 1 && max_iterations <= 1000, "batch.max_iterations", max_iterations, "in [1, 1000]");
  require(max_window_s >= 0 && max_window_s <= 100, "batch.max_window_s", max_window_s, "in [0, 100] s");
  require(max_reduced_chi2 >= 1 && max_reduced_chi2 <= 1e12, "batch.max_reduced_chi2", max_reduced_chi2,
          "in [1, 1e12]");
}

std::string BatchTrackResult::brief() const {
  return fmt::format(
      "batch track: {} ({}); impact {:.5f} +- {:.5f} m/s at {:.6f} s; chi2/dof {:.3f} (flight {:.3f}); "
      "{} passes, {} iterations, {} knots, {} parameters; {:.3f} s",
      ok ? "ok" : "FAILED", message, impact_speed_mps, impact_speed_sigma_mps, contact_time_s, reduced_chi2,
      flight_reduced_chi2, passes, iterations, knots, parameters, total_time_s);
}

std::size_t first_contact_index(const Vec3* positions, std::size_t n, std::size_t from, const Scene& scene) {
  const double zc = scene.contact_z_m();
  for (std::size_t i = from; i < n; ++i)
    if (positions[i].z() <= zc) return i;
  return n;
}

namespace {

using namespace batch;

// Starting positions: the per-sample trajectory given, or the K-sample means of the paths
// located here.
struct Coarse {
  const Vec3* per_sample = nullptr;
  std::vector<Vec3> blocks;
  std::size_t K = 1, N = 0;
  Vec3 at(std::size_t n) const {
    n = std::min(n, N - 1);
    if (per_sample) {  // a K-sample mean around n: starting knots with less noise
      const std::size_t a = n >= K / 2 ? n - K / 2 : 0, b = std::min(N, a + K);
      Vec3 s = Vec3::Zero();
      for (std::size_t i = a; i < b; ++i) s += per_sample[i];
      return s / double(b - a);
    }
    return blocks[n / K];
  }
};

Coarse coarse_trajectory(const Setup& s) {
  Coarse c;
  c.K = std::size_t(s.opt.knot_spacing);
  c.N = s.N;
  if (s.in->positions_m) {
    c.per_sample = s.in->positions_m;
    return c;
  }
  LocateOptions lo;
  lo.vertical = s.opt.vertical;
  const Locator loc(*s.g, s.bed, lo);
  std::vector<double> mean(s.R);
  Vec3 p = s.scene->initial_position_m;
  for (std::size_t a = 0; a < s.N; a += c.K) {
    const std::size_t b = std::min(s.N, a + c.K);
    for (std::size_t k = 0; k < s.R; ++k) {
      double sum = 0;
      for (std::size_t n = a; n < b; ++n) sum += s.in->paths_m[n * s.R + k];
      mean[k] = sum / double(b - a);
    }
    double r2;
    int it;
    loc.solve(mean.data(), p, r2, it);
    c.blocks.push_back(p);
  }
  return c;
}

std::size_t coarse_contact(const Coarse& c, std::size_t from, const Scene& sc) {
  if (c.per_sample) return first_contact_index(c.per_sample, c.N, from, sc);
  for (std::size_t b = from / c.K; b < c.blocks.size(); ++b)
    if (c.blocks[b].z() <= sc.contact_z_m()) return std::max(from, b * c.K);
  return c.N;
}

template <int D>
void fitted_coords(const Vec3& p, double* out) {
  if constexpr (D == 3) {
    out[0] = p.x(), out[1] = p.y(), out[2] = p.z();
  } else {
    out[0] = p.z();
  }
}

template <int D>
void start_knots(Model<D>& m, const std::function<Vec3(std::size_t)>& at) {
  for (std::size_t j = 1; j <= m.M; ++j) fitted_coords<D>(at(std::min(m.nc + j * m.K, m.N - 1)), &m.q[j * D]);
  m.sync_contact_knot();
}

// Too short to fit: a fall from rest at the release point.
template <int D>
void hold_at_rest(Model<D>& m) {
  m.f.fill(0.0);
  fitted_coords<D>(m.p0, m.f.data());
}

// The flight's start: a linear least-squares parabola (g known) through the coarse positions,
// by QR, with tau scaled to [0, 1]; at rest at the release point when too short to fit.
template <int D>
bool start_flight(const Setup& s, Model<D>& m, const Coarse& c) {
  hold_at_rest(m);
  if (m.nc - m.nr < std::size_t(s.opt.min_flight_samples)) return false;
  const std::size_t step = std::max<std::size_t>(1, (m.nc - m.nr) / 2000);
  const Eigen::Index rows = Eigen::Index((m.nc - m.nr + step - 1) / step);
  const double T = m.tau(double(m.nc));
  Eigen::MatrixXd A(rows, 2);
  Eigen::Matrix<double, Eigen::Dynamic, D> y(rows, D);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const std::size_t n = m.nr + std::size_t(i) * step;
    const double t = m.tau(double(n));
    A(i, 0) = 1.0;
    A(i, 1) = t / T;
    double q[D];
    fitted_coords<D>(c.at(n), q);
    for (int j = 0; j < D; ++j) y(i, j) = q[j];
    y(i, D - 1) += 0.5 * m.g * t * t;
  }
  const Eigen::Matrix<double, 2, D> x = A.colPivHouseholderQr().solve(y);
  if (!x.allFinite()) return true;  // keep the rest start
  for (int j = 0; j < D; ++j) m.f[std::size_t(j)] = x(0, j), m.f[std::size_t(D + j)] = x(1, j) / T;
  return true;
}

// Release (vertex) and contact (crossing of the contact height) of the model's parabola.
template <int D>
void indices_from_parabola(const Model<D>& m, bool fitted, double zc, std::size_t* nr, std::size_t* nc) {
  const double zr = m.f[D - 1], vz = m.f[2 * D - 1], g = m.g;
  const double disc = vz * vz + 2 * g * (zr - zc);
  *nr = m.nr, *nc = m.nc;
  if (!(g > 0)) return;  // a g-free fit gone astray: judged at the end
  if (disc >= 0) {
    const double tc = (vz + std::sqrt(disc)) / g;
    *nc = std::size_t(std::clamp(std::ceil(double(m.nr) + tc * m.fs - 1e-9), double(m.nr), double(m.N)));
  }
  if (fitted) {
    const double tv = double(m.nr) + vz / g * m.fs;
    if (tv >= 0 && tv < double(*nc)) *nr = std::size_t(std::ceil(tv - 1e-9));
  }
}

// The model re-expressed on new indices: the parabola at the new release, the knots sampled
// from knots_from (null: left for start_knots).
template <int D>
Model<D> rebased(const Model<D>& old, std::size_t nr, std::size_t nc, const std::function<Vec3(std::size_t)>& knots_from) {
  Model<D> m = old;
  m.resize(old.N, nr, nc, old.K);
  const double dt = old.tau(double(nr));
  old.parabola_at(dt, m.f.data());
  for (int i = 0; i < D; ++i) m.f[std::size_t(D + i)] = old.f[std::size_t(D + i)];
  m.f[2 * D - 1] -= old.g * dt;
  if (knots_from) start_knots<D>(m, knots_from);
  return m;
}

// The passes' counts and times into res.
template <int D>
void account(BatchTrackResult& res, const PassOutcome<D>& p) {
  ++res.passes;
  res.iterations += int(p.summary.iterations.size()) - 1;
  res.solve_time_s += p.solve_s;
  res.covariance_time_s += p.cov_s;
}

// The release and the contact from the model's parabola; the model rebased on them if either
// moved (knots from knots_from, or left for start_knots). false when neither did.
template <int D>
bool refine_indices(Model<D>& m, bool fitted, double zc, const std::function<Vec3(std::size_t)>& knots_from) {
  std::size_t nr2, nc2;
  indices_from_parabola(m, fitted, zc, &nr2, &nc2);
  // Two samples of mismatch cost less than g (2 / fs)^2 / 2 ~ 1e-9 m at 200 kHz: not worth a pass.
  auto moved = [](std::size_t x, std::size_t y) { return (x > y ? x - y : y - x) > 2; };
  if (!moved(nc2, m.nc) && !moved(nr2, m.nr)) return false;
  m = rebased(m, nr2, nc2, knots_from);
  return true;
}

// The passes; returns the last. The indices first, on the flight alone (a few thousand
// blocks, 2 or 6 unknowns): the contact where the parabola meets the contact height, the
// release at its vertex (a release from rest, as the rest model assumes). The data hardly see
// the contact themselves: the deceleration starts at gamma v^2 / m (~0.6 g in the bundled
// scene), a few samples of mismatch cost well under a micrometre, so a search over the contact
// sample minimising the cost would follow the noise, while the crossing is known to a
// fraction of a sample. fit_flight: whether the flight is long enough to fit, kept up to date.
template <int D>
PassOutcome<D> fit_passes(const Setup& s, Model<D>& m, const Coarse& coarse, bool& fit_flight, BatchTrackResult& res) {
  const double zc = s.scene->contact_z_m();
  if (s.opt.refine_indices)
    for (int i = 0; i < 6 && fit_flight; ++i) {
      const PassOutcome<D> p = solve_pass<D>(s, m, true, false);
      account(res, p);
      if (!p.summary.IsSolutionUsable() || !refine_indices(m, true, zc, nullptr)) break;
      fit_flight = m.nc - m.nr >= std::size_t(s.opt.min_flight_samples);
    }
  if (!fit_flight) hold_at_rest(m);
  start_knots<D>(m, [&](std::size_t n) { return coarse.at(n); });
  PassOutcome<D> pass = solve_pass<D>(s, m, fit_flight, true);
  account(res, pass);
  // Once more if the whole model moves the indices (the knots now know the contact better).
  if (s.opt.refine_indices && pass.summary.IsSolutionUsable()) {
    const Model<D> old = m;
    if (refine_indices(m, fit_flight, zc, [&old](std::size_t n) { return old.position(n); })) {
      fit_flight = m.nc - m.nr >= std::size_t(s.opt.min_flight_samples);
      if (!fit_flight) hold_at_rest(m);
      pass = solve_pass<D>(s, m, fit_flight, true);
      account(res, pass);
    }
  }
  return pass;
}

// Outputs and the per-sample chi-square (also checks the averaging against every sample).
// false when a position is not finite.
template <int D>
bool sample_outputs(const Setup& s, const Model<D>& m, bool fit_flight, Vec3* position, Vec3* velocity,
                    BatchTrackResult& res) {
  double chi2 = 0, chi2_flight = 0;
  bool finite = true;
  std::vector<double> model(s.R);
  const std::size_t nw = m.first_observed();  // before it, the flight is extrapolated: not judged
  for (std::size_t n = 0; n < s.N; ++n) {
    const Vec3 p = m.position(n);
    finite = finite && p.allFinite();
    if (position) position[n] = p;
    if (velocity) velocity[n] = m.velocity(n);
    model_paths(*s.g, s.bed, p, model.data());
    double c = 0;
    for (std::size_t k = 0; k < s.R; ++k) c += std::pow((s.in->paths_m[n * s.R + k] - model[k]) / s.in->path_sigma_m[k], 2);
    if (n >= m.nr && n < nw) continue;
    chi2 += c;
    if (n >= nw && n < m.nc) chi2_flight += c;
  }
  // The knots, held by the prior, use far fewer degrees of freedom than their number: only the
  // flight's are taken off (chi2/dof then sits below 1 by the knots' effective share, ~1e-3).
  const double k = fit_flight ? 2.0 * D + (s.opt.free_gravity ? 1 : 0) : 0.0;
  const double dof = std::max(1.0, double((s.N - (nw - m.nr)) * s.R) - k);
  res.reduced_chi2 = chi2 / dof;
  res.flight_reduced_chi2 = m.nc > nw ? chi2_flight / std::max(1.0, double((m.nc - nw) * s.R) - k) : 0.0;
  return finite;
}

// Flight parameters and the impact.
template <int D>
void flight_and_impact(const Setup& s, const Model<D>& m, const PassOutcome<D>& pass, BatchTrackResult& res) {
  const double g = m.g, zc = s.scene->contact_z_m();
  std::array<int, 2 * D> axes;  // of each fitted parameter in (p_r, v_r)
  for (int i = 0; i < D; ++i) axes[std::size_t(i)] = 3 - D + i, axes[std::size_t(D + i)] = 6 - D + i;
  Eigen::Matrix<double, 6, 1> f6 = Eigen::Matrix<double, 6, 1>::Zero();
  f6.head<3>() = m.p0;
  for (int i = 0; i < 2 * D; ++i) f6[axes[std::size_t(i)]] = m.f[std::size_t(i)];
  Eigen::Matrix<double, 7, 7> cov7 = Eigen::Matrix<double, 7, 7>::Zero();  // (p_r, v_r, g)
  if (pass.cov_ok)
    for (int i = 0; i <= 2 * D; ++i)
      for (int j = 0; j <= 2 * D; ++j)
        cov7(i < 2 * D ? axes[std::size_t(i)] : 6, j < 2 * D ? axes[std::size_t(j)] : 6) = pass.cov(i, j);
  res.flight_cov = cov7.topLeftCorner<6, 6>();
  res.window_start_index = m.first_observed();
  res.gravity_mps2 = g;
  const double inflation = std::max(1.0, res.flight_reduced_chi2);
  res.gravity_sigma_mps2 = s.opt.free_gravity ? std::sqrt(std::max(cov7(6, 6) * inflation, 0.0)) : 0.0;
  res.release_position_m = f6.head<3>();
  res.release_velocity_mps = f6.tail<3>();
  const double zr = f6[2], vz = f6[5];
  const double disc = vz * vz + 2 * g * (zr - zc);
  const double t_contact = double(m.nr) / s.fs + (disc >= 0 ? (vz + std::sqrt(std::max(disc, 0.0))) / g : 0.0);
  res.impact_found = disc >= 0 && m.nc < s.N && t_contact <= double(s.N) / s.fs;
  if (!res.impact_found) return;
  const double vzc = std::sqrt(disc);  // downward z speed at contact
  const double lat2 = D == 3 ? f6[3] * f6[3] + f6[4] * f6[4] : 0.0;
  res.contact_time_s = t_contact;
  res.impact_velocity_mps = Vec3(D == 3 ? f6[3] : 0.0, D == 3 ? f6[4] : 0.0, -vzc);
  res.impact_speed_mps = std::sqrt(lat2 + disc);
  if (res.impact_speed_mps > 0 && pass.cov_ok) {
    Eigen::Matrix<double, 7, 1> J = Eigen::Matrix<double, 7, 1>::Zero();  // d speed / d(p_r, v_r, g)
    J[2] = g / res.impact_speed_mps;
    J[3] = f6[3] / res.impact_speed_mps;
    J[4] = f6[4] / res.impact_speed_mps;
    J[5] = vz / res.impact_speed_mps;
    J[6] = (zr - zc) / res.impact_speed_mps;  // speed^2 = |v_r|^2 + 2 g (z_r - zc)
    const double var = J.dot(cov7 * J) * inflation;
    res.impact_speed_sigma_mps = std::sqrt(std::max(var, 0.0));
  }
}

// Status: ok, or why not.
void judge(const Setup& s, const ceres::Solver::Summary& su, bool fit_flight, bool cov_ok, bool finite,
           BatchTrackResult& res) {
  res.ok = true;
  res.message = fit_flight ? "free fall fitted" : "fall too short to fit: from rest at the release point";
  if (su.termination_type != ceres::CONVERGENCE && su.termination_type != ceres::USER_SUCCESS) {
    res.ok = false;
    res.message = fmt::format("did not converge in {} iterations ({}): {}", su.iterations.size() - 1,
                              ceres::TerminationTypeToString(su.termination_type), su.message);
  } else if (!finite || !std::isfinite(res.reduced_chi2) || !std::isfinite(res.impact_speed_mps)) {
    res.ok = false;
    res.message = "the solution is not finite";
  } else if (!(res.gravity_mps2 > 0)) {
    res.ok = false;
    res.message = fmt::format("the g-free flight fit gave g = {:.3g} m/s^2: no free fall", res.gravity_mps2);
  } else if (res.reduced_chi2 > s.opt.max_reduced_chi2) {
    res.ok = false;
    res.message = fmt::format("the model does not fit the paths: chi2/dof = {:.3g} > batch.max_reduced_chi2 = {:.3g}",
                              res.reduced_chi2, s.opt.max_reduced_chi2);
  } else if (fit_flight && s.opt.covariance && !cov_ok) {
    res.ok = false;
    res.message = "the flight parameters are rank deficient (no covariance): the geometry cannot resolve them";
  }
}

// Never NaN: finite placeholders where the solution is not usable.
void placeholders(const Setup& s, bool finite, Vec3* position, Vec3* velocity, BatchTrackResult& res) {
  if (res.ok && finite) return;
  if (!finite) {
    if (position) std::fill(position, position + s.N, s.scene->initial_position_m);
    if (velocity) std::fill(velocity, velocity + s.N, Vec3::Zero());
    res.release_position_m = s.scene->initial_position_m;
    res.release_velocity_mps.setZero();
    res.flight_cov.setZero();
  }
  if (!std::isfinite(res.reduced_chi2)) res.reduced_chi2 = res.flight_reduced_chi2 = 0;
  if (!std::isfinite(res.impact_speed_mps) || !std::isfinite(res.impact_speed_sigma_mps))
    res.impact_speed_mps = res.impact_speed_sigma_mps = 0, res.impact_found = false;
}

template <int D>
BatchTrackResult run(const Setup& s, Vec3* position, Vec3* velocity) {
  BatchTrackResult res;
  const auto t_start = Clock::now();
  const Scene& sc = *s.scene;
  const std::size_t K = std::size_t(s.opt.knot_spacing);
  const Coarse coarse = coarse_trajectory(s);

  Model<D> m;
  m.fs = s.fs, m.g = sc.gravity_mps2, m.p0 = sc.initial_position_m;
  m.window = std::size_t(std::llround(s.opt.max_window_s * s.fs));
  const std::size_t nr = s.in->release_index;
  m.resize(s.N, nr, coarse_contact(coarse, nr, sc), K);
  bool fit_flight = start_flight<D>(s, m, coarse);
  const PassOutcome<D> pass = fit_passes(s, m, coarse, fit_flight, res);
  res.release_index = m.nr;
  res.contact_index = m.nc;
  res.flight_fitted = fit_flight;
  res.knots = m.M;
  res.parameters = pass.parameters;
  res.residual_blocks = pass.blocks;
  res.jacobian_nonzeros = pass.nonzeros;
  const bool finite = sample_outputs(s, m, fit_flight, position, velocity, res);
  flight_and_impact(s, m, pass, res);
  judge(s, pass.summary, fit_flight, pass.cov_ok, finite, res);
  placeholders(s, finite, position, velocity, res);
  res.total_time_s = seconds_since(t_start);
  return res;
}

}  // namespace

BatchTrackResult batch_track(const Geometry& g, const Scene& scene, const BatchTrackInput& in,
                             const BatchTrackOptions& opt, Vec3* position, Vec3* velocity) {
  opt.validate();
  g.validate();
  const std::size_t R = g.rx.size(), N = in.samples;
  if (!in.paths_m) throw ConfigError("batch: no paths given");
  require(N >= 2, "batch.samples", double(N), ">= 2");
  require(in.sample_rate_hz > 0 && std::isfinite(in.sample_rate_hz), "batch.sample_rate_hz", in.sample_rate_hz, "> 0 Hz");
  require(double(in.release_index) < double(N), "batch.release_index", double(in.release_index), "< samples");
  const std::size_t min_rx = opt.vertical && in.positions_m ? 1 : 3;
  require(R >= min_rx && R <= 16, "batch.receivers", double(R),
          min_rx == 1 ? "in [1, 16]" : "in [3, 16] (positions_m not given, or free mode)");
  require(in.path_sigma_m.size() == R, "batch.path_sigma_m.size", double(in.path_sigma_m.size()),
          "the number of receivers");
  for (std::size_t k = 0; k < R; ++k)
    require(in.path_sigma_m[k] > 0 && std::isfinite(in.path_sigma_m[k]), "batch.path_sigma_m[" + std::to_string(k) + "]",
            in.path_sigma_m[k], "> 0 m");
  for (std::size_t i = 0; i < N * R; ++i)
    if (!std::isfinite(in.paths_m[i])) {
      BatchTrackResult r;
      r.message = fmt::format("the path of receiver {} at sample {} is not finite", i % R, i / R);
      if (position) std::fill(position, position + N, scene.initial_position_m);
      if (velocity) std::fill(velocity, velocity + N, Vec3::Zero());
      return r;
    }
  const Setup s{&g, BedModel::from_scene(scene), &scene, &in, opt, R, N, in.sample_rate_hz};
  return opt.vertical ? run<1>(s, position, velocity) : run<3>(s, position, velocity);
}

}  // namespace radar
