// The bundle adjustment of calibrate.h: stage 1 on unwrapped paths, stage 2 on the raw I/Q.
#include "libradar/iq/fit_common.h"
#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "calibration/calibrate.h"
#include "calibration/observability.h"
#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/iq/ellipse_fit.h"

namespace radar::calib {
namespace {

constexpr int kAmp = fit::kMaxAmplitudeCoeffs;
constexpr int kLocal = 3 + kAmp;  // one run and receiver's own unknowns: I0, Q0, phi0, then the amplitude's coefficients

struct RunConst {
  Vec3 p0;                   // where the path change is counted from: the release point, the stage's first row
  double half_g, k, ts, te;  // k = 2 pi / lambda; [ts, te]: the amplitude polynomial's span
  const StagePath* stage;    // null: a drop
};

template <typename T>
T distance(const T* a, const T* b) {
  using std::sqrt;
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// The bistatic path's change since the release, and the amplitude's spreading relative to it.
// A drop: free fall from p0 released at t0. A stage run: the path at t - t0 (t0 the clock
// offset), linear between rows, so that the offset's derivative is the stage's velocity.
template <typename T>
void position(const RunConst& rc, double t, const T& t0, T* p) {
  const T tau = T(t) - t0;
  if (!rc.stage) {
    const T drop = tau > T(0.0) ? T(rc.half_g) * tau * tau : T(0.0);
    p[0] = T(rc.p0.x()), p[1] = T(rc.p0.y()), p[2] = T(rc.p0.z()) - drop;
    return;
  }
  const auto& ts = rc.stage->time_s;
  const auto& ps = rc.stage->position_m;
  const double tv = detail::to_double(tau);
  const std::size_t i = std::size_t(std::clamp<std::ptrdiff_t>(
      std::upper_bound(ts.begin(), ts.end(), tv) - ts.begin() - 1, 0, std::ptrdiff_t(ts.size()) - 2));
  T f = (tau - T(ts[i])) / T(ts[i + 1] - ts[i]);
  if (tv < ts.front()) f = T(0.0);
  if (tv > ts.back()) f = T(1.0);
  for (int j = 0; j < 3; ++j) p[j] = T(ps[i][j]) + f * T(ps[i + 1][j] - ps[i][j]);
}

template <typename T>
void path_change(const RunConst& rc, double t, const T& t0, const T* tx, const T* rx, T& change, T& spread) {
  T p[3];
  position(rc, t, t0, p);
  const T q[3] = {T(rc.p0.x()), T(rc.p0.y()), T(rc.p0.z())};
  const T lt = distance(p, tx), lr = distance(p, rx), lt0 = distance(q, tx), lr0 = distance(q, rx);
  change = (lt - lt0) + (lr - lr0);
  spread = (lt0 * lr0) / (lt * lr);
}

struct PathResidual {
  const RunConst* rc;
  double t, path_m, weight;
  template <typename T>
  bool operator()(const T* tx, const T* rx, const T* t0, T* r) const {
    T change, spread;
    path_change(*rc, t, t0[0], tx, rx, change, spread);
    r[0] = (T(path_m) - change) * T(weight);
    return true;
  }
};

struct IqResidual {
  const RunConst* rc;
  double t, i, q, weight;
  std::array<double, kAmp> basis;
  // hw = (gain, skew); c = (I0, Q0, phi0, amplitude coefficients) of this run and receiver.
  template <typename T>
  bool operator()(const T* tx, const T* rx, const T* hw, const T* t0, const T* c, T* r) const {
    using std::cos;
    using std::sin;
    const T* amp = c + 3;
    T change, spread;
    path_change(*rc, t, t0[0], tx, rx, change, spread);
    const T phi = T(rc->k) * change + c[2];
    T a = amp[0];
    for (int j = 1; j < kAmp; ++j) a += amp[j] * basis[j];
    a *= spread;
    r[0] = (T(i) - (a * cos(phi) + c[0])) * T(weight);
    r[1] = (T(q) - (hw[0] * a * sin(phi + hw[1]) + c[1])) * T(weight);
    return true;
  }
};

struct PriorResidual {
  Vec3 nominal;
  double weight;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int j = 0; j < 3; ++j) r[j] = (x[j] - T(nominal[j])) * T(weight);
    return true;
  }
};

// Every unknown, allocated once: Ceres keeps pointers into these arrays.
struct Unknowns {
  Unknowns(std::size_t runs, std::size_t R) : rx(R), hw(R), t0(runs), local(runs * R), R(R) {
    for (auto& a : local) a.fill(0.0);
  }
  std::array<double, 3> tx{};
  std::vector<std::array<double, 3>> rx;
  std::vector<std::array<double, 2>> hw;  // gain, skew
  std::vector<double> t0;
  // [run * R + k], one array: the Schur elimination visits them in address order, which is
  // then their index order whatever the heap does.
  std::vector<std::array<double, kLocal>> local;
  std::size_t R;
  double* of(std::size_t r, std::size_t k) { return local[r * R + k].data(); }
};

// The nominal geometry (the tape measure's) as a prior on every antenna coordinate.
std::vector<ceres::ResidualBlockId> add_prior(ceres::Problem& problem, Unknowns& u, const Geometry& nominal,
                                              double sigma_m) {
  std::vector<ceres::ResidualBlockId> ids;
  if (sigma_m <= 0) return ids;
  auto prior = [&](std::array<double, 3>& x, const Vec3& n) {
    ids.push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PriorResidual, 3, 3>(new PriorResidual{n, 1.0 / sigma_m}), nullptr, x.data()));
  };
  prior(u.tx, nominal.tx);
  for (std::size_t k = 0; k < u.rx.size(); ++k) prior(u.rx[k], nominal.rx[k]);
  return ids;
}

std::vector<std::size_t> fit_points(const CalibrationRun& run, std::size_t max_points) {
  const std::size_t n = run.time_s.size(), step = std::max<std::size_t>(1, (n + max_points - 1) / max_points);
  std::vector<std::size_t> idx;
  for (std::size_t b = 0; b < n; b += step) idx.push_back(b);
  return idx;
}

ceres::LossFunction* robust(double huber) { return huber > 0 ? new ceres::HuberLoss(huber) : nullptr; }

// Stage 1: the paths each receiver's own IQ fit unwraps give the antennas and the release
// times without the I/Q model's cycle ambiguity.
void solve_paths(const std::vector<CalibrationRun>& runs, const std::vector<RunConst>& rc, Unknowns& u,
                 const CalibrationOptions& opt, std::vector<std::string>& diag) {
  const std::size_t R = u.rx.size();
  ceres::Problem problem;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const CalibrationRun& run = runs[r];
    for (std::size_t k = 0; k < R; ++k) {
      const IqCorrector corr(run.iq_start[k]);
      const std::size_t n = run.time_s.size();
      std::vector<double> path(n);
      double prev = 0, off = 0, rest = 0;
      std::size_t nrest = 0;
      for (std::size_t b = 0; b < n; ++b) {
        const double w = std::arg(corr(run.iq[(b * R + k) * 2], run.iq[(b * R + k) * 2 + 1]));
        if (b) off += std::round((prev - w) / (2 * M_PI)) * 2 * M_PI;
        prev = w;
        path[b] = (w + off) / rc[r].k;
        if (run.time_s[b] < run.motion_start_s() - 0.001) rest += path[b], ++nrest;
      }
      rest = nrest ? rest / double(nrest) : path[0];
      const double amp = std::max(run.iq_start[k].amplitude_v, 1e-12);
      const double weight = rc[r].k * amp / run.noise_sigma_v[k];  // 1 / sigma of the path
      for (std::size_t b : fit_points(run, opt.max_points_per_run))
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PathResidual, 1, 3, 3, 1>(
                                     new PathResidual{&rc[r], run.time_s[b], path[b] - rest, weight}),
                                 robust(opt.huber_sigma), u.tx.data(), u.rx[k].data(), &u.t0[r]);
    }
  }
  add_prior(problem, u, runs[0].nominal, opt.prior_sigma_m);
  ceres::Solver::Options so = fit::solver_options(ceres::DENSE_QR, opt.max_iterations);
  fit::order_as_added(problem, so);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) throw ProcessingError("calibration, stage 1 (paths): " + summary.message);
  diag.push_back(fmt::format("stage 1 (unwrapped paths): {} iterations, RMS {:.3g} path sigmas",
                             summary.iterations.size(),
                             std::sqrt(2 * summary.final_cost / std::max(1, summary.num_residuals))));
}

// Each run and receiver's offsets, phase and amplitude, linear once the geometry and the
// release time are given (I = s (a cos u + b sin u) + I0, u the phase of the path change).
void linear_start(const CalibrationRun& run, const RunConst& rc, std::size_t k, Unknowns& u, std::size_t r) {
  const std::size_t R = u.rx.size(), n = run.time_s.size();
  Eigen::MatrixXd A(n, 3);
  Eigen::MatrixXd y(n, 2);
  for (std::size_t b = 0; b < n; ++b) {
    double change, spread;
    path_change(rc, run.time_s[b], u.t0[r], u.tx.data(), u.rx[k].data(), change, spread);
    A.row(Eigen::Index(b)) << spread * std::cos(rc.k * change), spread * std::sin(rc.k * change), 1.0;
    y.row(Eigen::Index(b)) << run.iq[(b * R + k) * 2], run.iq[(b * R + k) * 2 + 1];
  }
  const Eigen::MatrixXd x = A.colPivHouseholderQr().solve(y);
  double* c = u.of(r, k);
  c[0] = x(2, 0), c[1] = x(2, 1), c[2] = std::atan2(-x(1, 0), x(0, 0));
  c[3] = std::hypot(x(0, 0), x(1, 0));
}

std::string coord(const std::string& name, int j) { return name + "." + "xyz"[j]; }

// One rig: every run has its receiver count and nominal geometry, and is whole.
void check_runs(const std::vector<CalibrationRun>& runs) {
  if (runs.empty()) throw ConfigError("calibrate: no runs given");
  const std::size_t R = runs[0].num_receivers();
  for (const auto& run : runs) {
    if (run.num_receivers() != R)
      throw DataError(run.name, fmt::format("{} receivers, {} has {}: one rig, one receiver count",
                                            run.num_receivers(), runs[0].name, R));
    bool same = (run.nominal.tx - runs[0].nominal.tx).norm() < 1e-6;
    for (std::size_t k = 0; same && k < R; ++k) same = (run.nominal.rx[k] - runs[0].nominal.rx[k]).norm() < 1e-6;
    if (!same)
      throw DataError(run.name, "its nominal geometry differs from " + runs[0].name + "'s: one rig, one nominal geometry");
    if (run.iq_start.size() != R || run.noise_sigma_v.size() != R || run.iq.size() != run.time_s.size() * R * 2)
      throw ConfigError(run.name + ": inconsistent run (receiver fits, noise or samples of the wrong size)");
  }
}

std::vector<RunConst> run_constants(const std::vector<CalibrationRun>& runs) {
  std::vector<RunConst> rc(runs.size());
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const CalibrationRun& run = runs[r];
    const StagePath* stage = run.stage ? &*run.stage : nullptr;
    rc[r] = {stage ? stage->position_m.front() : run.scene.initial_position_m, 0.5 * run.scene.gravity_mps2,
             2 * M_PI / run.wavelength_m, run.motion_start_s(), run.contact_time_s, stage};
  }
  return rc;
}

// The start before stage 1: the nominal geometry, the runs' release times, the receivers' constants.
void start_values(const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt, Unknowns& u) {
  const std::size_t R = u.rx.size(), nr = runs.size();
  const Geometry& nominal = runs[0].nominal;
  for (int j = 0; j < 3; ++j) u.tx[std::size_t(j)] = nominal.tx[j];
  for (std::size_t k = 0; k < R; ++k)
    for (int j = 0; j < 3; ++j) u.rx[k][std::size_t(j)] = nominal.rx[k][j];
  for (std::size_t r = 0; r < nr; ++r) u.t0[r] = runs[r].release_time_s;
  // The receivers' constants: the runs' own fits agree on them (one hardware), so their mean
  // starts the joint fit; declared ones are held when they are not estimated.
  for (std::size_t k = 0; k < R; ++k) {
    double g = 0, s = 0;
    for (const auto& run : runs) g += run.iq_start[k].gain / double(nr), s += run.iq_start[k].skew_rad / double(nr);
    const auto& declared = runs[0].scene.receiver_constants;
    if (!opt.estimate_receivers && declared.size() == R && declared[k]) g = declared[k]->gain, s = declared[k]->skew_rad;
    u.hw[k] = {g, s};
  }
}

// Stage 2: the raw I/Q of every run and receiver at once.
struct IqProblem {
  ceres::Problem problem;
  std::vector<ceres::ResidualBlockId> data_blocks, prior_blocks;
  std::vector<std::vector<double>> point_time;  // [run] the times fitted
};

void build_iq_problem(IqProblem& p, const std::vector<CalibrationRun>& runs, const std::vector<RunConst>& rc, Unknowns& u,
                      const CalibrationOptions& opt) {
  const std::size_t R = u.rx.size(), nr = runs.size();
  const int nbasis = opt.amplitude_degree + 1;
  p.point_time.resize(nr);
  for (std::size_t r = 0; r < nr; ++r) {
    const CalibrationRun& run = runs[r];
    for (std::size_t b : fit_points(run, opt.max_points_per_run)) {
      const double t = run.time_s[b];
      p.point_time[r].push_back(t);
      std::array<double, kAmp> basis{};
      fit::chebyshev(std::clamp(2 * (t - rc[r].ts) / (rc[r].te - rc[r].ts) - 1, -1.0, 1.0), nbasis, basis.data());
      for (std::size_t k = 0; k < R; ++k) {
        auto* f = new ceres::AutoDiffCostFunction<IqResidual, 2, 3, 3, 2, 1, kLocal>(new IqResidual{
            &rc[r], t, run.iq[(b * R + k) * 2], run.iq[(b * R + k) * 2 + 1], 1.0 / run.noise_sigma_v[k], basis});
        const auto id = p.problem.AddResidualBlock(f, robust(opt.huber_sigma), u.tx.data(), u.rx[k].data(),
                                                   u.hw[k].data(), &u.t0[r], u.of(r, k));
        p.data_blocks.push_back(id);
      }
    }
  }
  for (std::size_t k = 0; k < R; ++k) {
    fit::bound_gain_skew(p.problem, u.hw[k].data(), 0, 1);
    if (!opt.estimate_receivers) p.problem.SetParameterBlockConstant(u.hw[k].data());
  }
  std::vector<int> unused;
  for (int j = 3 + nbasis; j < kLocal; ++j) unused.push_back(j);
  if (!unused.empty())
    for (auto& a : u.local) p.problem.SetManifold(a.data(), new ceres::SubsetManifold(kLocal, unused));
  p.prior_blocks = add_prior(p.problem, u, runs[0].nominal, opt.prior_sigma_m);
}

void solve_iq(ceres::Problem& problem, Unknowns& u, const CalibrationOptions& opt, CalibrationResult& res) {
  const std::size_t R = u.rx.size();
  // Each run and receiver's own unknowns are eliminated block by block (Schur): the reduced
  // system is the shared unknowns' alone, 3 + 5R + runs, whatever the number of samples.
  ceres::Solver::Options so = fit::solver_options(ceres::DENSE_SCHUR, opt.max_iterations);
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (auto& a : u.local) ordering->AddElementToGroup(a.data(), 0);
  std::vector<double*> shared = {u.tx.data()};
  for (std::size_t k = 0; k < R; ++k) shared.push_back(u.rx[k].data());
  for (std::size_t k = 0; k < R; ++k) shared.push_back(u.hw[k].data());
  for (double& t : u.t0) shared.push_back(&t);
  for (std::size_t i = 0; i < shared.size(); ++i) ordering->AddElementToGroup(shared[i], int(1 + i));
  so.linear_solver_ordering = ordering;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  res.iterations = int(summary.iterations.size());
  if (!summary.IsSolutionUsable()) throw ProcessingError("calibration, stage 2 (raw I/Q): " + summary.message);
  res.diagnostics.push_back(fmt::format("stage 2 (raw I/Q): {} iterations, {}", res.iterations,
                                        summary.termination_type == ceres::CONVERGENCE ? "converged" : summary.message));
}

// The unknowns in column order, with their names and physical scales (observability.h).
struct Columns {
  std::vector<double*> blocks;
  std::vector<std::string> names;
  std::vector<double> scale;
  void add(double* p, const std::vector<std::string>& n, const std::vector<double>& s) {
    blocks.push_back(p);
    names.insert(names.end(), n.begin(), n.end());
    scale.insert(scale.end(), s.begin(), s.end());
  }
  void add(double* p, const std::vector<std::string>& n, double s) { add(p, n, std::vector<double>(n.size(), s)); }
  Eigen::VectorXd scales() const { return Eigen::Map<const Eigen::VectorXd>(scale.data(), Eigen::Index(scale.size())); }
};

// The scales: an antenna coordinate its distance from the field (a sigma beyond it leaves the
// antenna anywhere in the room), a gain 1 and a skew 1 rad, a release time (clock offset) the
// run's fall, a receiver's offsets and amplitude coefficients its amplitude, a phase 1 rad.
Columns columns(Unknowns& u, const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt) {
  const std::size_t R = u.rx.size(), nr = runs.size();
  const int nbasis = opt.amplitude_degree + 1;
  Vec3 field = Vec3::Zero();
  for (const auto& run : runs) field += (run.stage ? run.stage->position_m.front() : run.scene.initial_position_m) / double(nr);
  Columns c;
  const Geometry& g = runs[0].nominal;
  c.add(u.tx.data(), {coord("tx", 0), coord("tx", 1), coord("tx", 2)}, (g.tx - field).norm());
  for (std::size_t k = 0; k < R; ++k) {
    const std::string a = fmt::format("rx[{}]", k);
    c.add(u.rx[k].data(), {coord(a, 0), coord(a, 1), coord(a, 2)}, (g.rx[k] - field).norm());
  }
  if (opt.estimate_receivers)
    for (std::size_t k = 0; k < R; ++k) c.add(u.hw[k].data(), {fmt::format("gain[{}]", k), fmt::format("skew[{}]", k)}, 1.0);
  for (std::size_t r = 0; r < nr; ++r) {
    const CalibrationRun& run = runs[r];
    c.add(&u.t0[r], {fmt::format(run.stage ? "run {} clock offset" : "run {} release time", r + 1)},
          std::max(run.contact_time_s - run.motion_start_s(), 1e-3));
    for (std::size_t k = 0; k < R; ++k) {
      const double amp = std::max(run.iq_start[k].amplitude_v, 1e-12);
      std::vector<std::string> n = {fmt::format("run {} rx[{}] I0", r + 1, k), fmt::format("run {} rx[{}] Q0", r + 1, k),
                                    fmt::format("run {} rx[{}] phase", r + 1, k)};
      std::vector<double> sc = {amp, amp, 1.0};
      for (int j = 0; j < nbasis; ++j) n.push_back(fmt::format("run {} rx[{}] amplitude {}", r + 1, k, j)), sc.push_back(amp);
      c.add(u.of(r, k), n, sc);
    }
  }
  return c;
}

SparseRows jacobian(ceres::Problem& problem, const Columns& c, const std::vector<ceres::ResidualBlockId>& rows,
                    std::vector<double>* resid) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = c.blocks;
  eo.residual_blocks = rows;
  ceres::CRSMatrix crs;
  problem.Evaluate(eo, nullptr, resid, nullptr, &crs);
  return SparseRows{crs.num_rows, crs.num_cols, std::move(crs.rows), std::move(crs.cols), std::move(crs.values)};
}

struct Uncertainty {
  Observability data;   // of the data alone
  double s2 = 1;        // the covariance's scale
  Eigen::MatrixXd cov;  // with the prior, scaled by s2
};

// What the data determine, alone and with the prior; fills the result's rank, undetermined
// directions and reduced chi-square.
Uncertainty assess_fit(IqProblem& p, const Columns& c, const CalibrationOptions& opt, bool solve, CalibrationResult& res) {
  Uncertainty un;
  std::vector<double> resid;
  const SparseRows J = jacobian(p.problem, c, p.data_blocks, &resid);
  const Eigen::VectorXd scale = c.scales();
  // The data alone: a direction they fix to no better than one physical scale is undetermined.
  un.data = assess(scaled_triangle(J, scale, {}), scale, opt.rank_tolerance, 1.0);
  const Observability& data = un.data;
  res.parameters = data.parameters;
  res.rank = data.rank;
  for (const auto& d : data.null_directions) res.undetermined.push_back(describe_null(d, c.names));
  Observability with_prior = data;
  if (!p.prior_blocks.empty()) {
    const SparseRows P = jacobian(p.problem, c, p.prior_blocks, nullptr);
    with_prior = assess(scaled_triangle(P, scale, scaled_triangle(J, scale, {})), scale, opt.rank_tolerance);
  }
  double chi2 = 0;
  for (double x : resid) chi2 += x * x;
  const double dof = std::max(1.0, double(resid.size()) - double(data.rank));
  res.reduced_chi2 = solve ? chi2 / dof : 1.0;
  // The noise estimate is the detector's; the residuals' own scale is the honest one.
  un.s2 = solve ? std::max(res.reduced_chi2, 1e-12) : 1.0;
  un.cov = with_prior.covariance * un.s2;
  return un;
}

double sigma(const Eigen::MatrixXd& cov, std::size_t i) { return std::sqrt(cov(Eigen::Index(i), Eigen::Index(i))); }

// The calibrated geometry with its covariance and receivers, and each antenna's precision in words.
void report_geometry(CalibrationResult& res, const Unknowns& u, const Uncertainty& un,
                     const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt) {
  const std::size_t R = u.rx.size(), nr = runs.size();
  const Eigen::MatrixXd& cov = un.cov;
  CalibratedGeometry& out = res.geometry;
  const std::size_t ng = 3 + 3 * R;
  out.geometry.tx = Vec3(u.tx[0], u.tx[1], u.tx[2]);
  for (std::size_t k = 0; k < R; ++k) out.geometry.rx.emplace_back(u.rx[k][0], u.rx[k][1], u.rx[k][2]);
  out.covariance_m2 = cov.topLeftCorner(Eigen::Index(ng), Eigen::Index(ng));
  out.tx_sigma_m = Vec3(sigma(cov, 0), sigma(cov, 1), sigma(cov, 2));
  for (std::size_t k = 0; k < R; ++k)
    out.rx_sigma_m.emplace_back(sigma(cov, 3 + 3 * k), sigma(cov, 4 + 3 * k), sigma(cov, 5 + 3 * k));
  if (opt.estimate_receivers)
    for (std::size_t k = 0; k < R; ++k)
      out.receivers.push_back({u.hw[k][0], sigma(cov, ng + 2 * k), u.hw[k][1], sigma(cov, ng + 2 * k + 1)});
  Vec3 field = Vec3::Zero();
  for (const auto& run : runs) field += run.scene.initial_position_m / double(nr);
  for (std::size_t a = 0; a <= R; ++a) {
    const std::string name = a == 0 ? "tx" : fmt::format("rx[{}]", a - 1);
    const Vec3 pos = a == 0 ? out.geometry.tx : out.geometry.rx[a - 1];
    const Eigen::Matrix3d c = cov.block<3, 3>(Eigen::Index(3 * a), Eigen::Index(3 * a));
    const AntennaWords w = describe_antenna(name, c, pos, field);
    const Eigen::Matrix3d cd = un.data.covariance.block<3, 3>(Eigen::Index(3 * a), Eigen::Index(3 * a)) * un.s2;
    res.precision.push_back({name, w.along_m, w.across_min_m, w.across_max_m, w.worst, w.text,
                             describe_antenna(name, cd, pos, field).text});
  }
}

// Residuals per run and receiver, unweighted by the loss, for the statistics and plots.
void residual_stats(CalibrationResult& res, IqProblem& p, const Unknowns& u, const Eigen::MatrixXd& cov,
                    const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt) {
  const std::size_t R = u.rx.size(), nr = runs.size();
  const int nbasis = opt.amplitude_degree + 1;
  std::vector<double> plain;
  {
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = p.data_blocks;
    eo.apply_loss_function = false;
    p.problem.Evaluate(eo, nullptr, &plain, nullptr, nullptr);
  }
  res.receiver_rms_sigma.assign(R, 0.0);
  res.residuals.assign(nr, std::vector<std::vector<std::array<double, 3>>>(R));
  std::size_t row = 0, total = 0;
  for (std::size_t r = 0; r < nr; ++r) {
    const std::vector<double>& point_time = p.point_time[r];
    RunStats st;
    st.name = runs[r].name;
    st.release_time_s = u.t0[r];
    const std::size_t t0col = 3 + 3 * R + (opt.estimate_receivers ? 2 * R : 0) + r * (1 + R * (3 + nbasis));
    st.release_time_sigma_s = sigma(cov, t0col);
    st.points = point_time.size();
    st.residual_rms_sigma.assign(R, 0.0);
    for (std::size_t j = 0; j < point_time.size(); ++j)
      for (std::size_t k = 0; k < R; ++k, row += 2) {
        const double ri = plain[row], rq = plain[row + 1], e2 = ri * ri + rq * rq;
        st.residual_rms_sigma[k] += e2;
        res.receiver_rms_sigma[k] += e2;
        if (opt.huber_sigma > 0 && e2 > opt.huber_sigma * opt.huber_sigma) ++st.outliers;
        res.residuals[r][k].push_back({point_time[j], ri, rq});
      }
    for (double& v : st.residual_rms_sigma) v = std::sqrt(v / (2.0 * double(st.points)));
    total += st.points;
    res.runs.push_back(std::move(st));
  }
  for (double& v : res.receiver_rms_sigma) v = std::sqrt(v / (2.0 * double(total)));
}

// solve = false: the plan, the Jacobian at the start (which is the truth) and the noise given.
CalibrationResult run_calibration(const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt, bool solve) {
  opt.validate();
  const auto start = std::chrono::steady_clock::now();
  check_runs(runs);
  const std::size_t R = runs[0].num_receivers(), nr = runs.size();
  CalibrationResult res;
  res.nominal = runs[0].nominal;
  Unknowns u(nr, R);
  const std::vector<RunConst> rc = run_constants(runs);
  start_values(runs, opt, u);
  if (solve) solve_paths(runs, rc, u, opt, res.diagnostics);
  for (std::size_t r = 0; r < nr; ++r)
    for (std::size_t k = 0; k < R; ++k) linear_start(runs[r], rc[r], k, u, r);

  IqProblem iq;
  build_iq_problem(iq, runs, rc, u, opt);
  if (solve) solve_iq(iq.problem, u, opt, res);
  const Columns cols = columns(u, runs, opt);
  const Uncertainty un = assess_fit(iq, cols, opt, solve, res);
  report_geometry(res, u, un, runs, opt);
  const Eigen::Index ng = Eigen::Index(3 + 3 * R);
  res.poorly_determined_m = opt.poorly_determined_m;
  res.poorly_determined = poorly_determined(un.cov.topLeftCorner(ng, ng), un.data.covariance.topLeftCorner(ng, ng) * un.s2,
                                            cols.names, opt.poorly_determined_m);
  residual_stats(res, iq, u, un.cov, runs, opt);
  if (res.rank < res.parameters)
    res.diagnostics.push_back(fmt::format("these runs do not determine {} direction(s) of the {} unknowns",
                                          res.parameters - res.rank, res.parameters));
  res.ok = true;
  res.predicted = !solve;
  res.message = solve ? fmt::format("calibrated from {} run(s): reduced chi-square {:.3g}", nr, res.reduced_chi2)
                      : fmt::format("predicted for {} release point(s)", nr);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

}  // namespace

CalibrationResult calibrate(const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt) {
  return run_calibration(runs, opt, true);
}

CalibrationResult predict(const std::vector<CalibrationRun>& runs, const CalibrationOptions& opt) {
  return run_calibration(runs, opt, false);
}

}  // namespace radar::calib
