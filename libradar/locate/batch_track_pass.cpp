// One pass of the batch track (batch_track_pass.h): the problem built block by block, solved,
// and the flight's covariance from the part of it the flight sees.
//
// Averaging error. A block of m consecutive samples is fitted by its mean path against the
// path at the block's mean model position. The mean position is exact for the model (the
// parabola's mean uses mean(tau^2) = mean(tau)^2 + var(t), the knots are linear in time), so
// what is left is the curvature of the path in space: d(p) is a sum of two distances whose
// Hessians (I - u u^T) / |p - a| have eigenvalues <= 1 / |p - a|, hence
//   |mean_n d(p_n) - d(mean_n p_n)| <= (1/|p - tx| + 1/|p - rx_k|) |v|^2 var(t) / 2,
//   var(t) = (m^2 - 1) / (12 fs^2),
// plus the bed term's kink in the one block where a leg crosses the surface. At |v| = 3 m/s,
// antennas >= 1 m away, K = 40 at 200 kHz: 2 * 9 * 3.3e-9 / 2 = 3e-8 m, against a block
// noise sigma_d / sqrt(40) ~ 1.6e-5 m for sigma_d ~ 1e-4 m.
#include "libradar/locate/batch_track_pass.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "libradar/iq/fit_common.h"

namespace radar::batch {
namespace {

struct Block {
  std::size_t a, b;  // samples [a, b)
  long interval;     // 0: flight; j >= 1: between knots j - 1 and j
};

// Knots whose residuals the flight covariance needs: the flight touches knots 1..S only, and
// the knots' influence on those decays along the chain as exp(-t / tau) with tau = (r / q)^(1 /
// (2S)) the prior's smoothing time (r = sigma_p^2 / fs the position noise density). 40 tau with
// sigma_p = 10 sigma_d (a GDOP of 10) leaves exp(-40) of the far knots' effect.
template <int D>
std::size_t near_knots(const Setup& s, const Model<D>& m) {
  const double sp = 10 * *std::max_element(s.in->path_sigma_m.begin(), s.in->path_sigma_m.end());
  const double tau = std::pow(sp * sp / s.fs / s.opt.smoothing_psd, 1.0 / (2 * s.opt.smoothing_order));
  const double w = std::ceil(40 * tau / m.h()) + s.opt.smoothing_order + 1;
  return std::size_t(std::min(double(m.M), std::max(w, double(s.opt.smoothing_order + 2))));
}

// The observations' sample ranges: the flight's, then (full) each knot interval's, at most
// one knot spacing each when averaged, else single samples.
template <int D>
std::vector<Block> observation_blocks(const Setup& s, const Model<D>& m, bool full) {
  const std::size_t B = s.opt.average_observations ? m.K : 1;
  const std::size_t M = full ? m.M : 0;
  std::vector<Block> blocks;
  blocks.reserve((m.nc - m.nr) / B + 1 + M * ((m.K + B - 1) / B));
  for (std::size_t a = m.first_observed(); a < m.nc; a += B) blocks.push_back({a, std::min(a + B, m.nc), 0});
  for (std::size_t j = 1; j <= M; ++j) {
    const std::size_t end = std::min(m.nc + j * m.K, m.N);
    for (std::size_t a = m.nc + (j - 1) * m.K; a < end; a += B) blocks.push_back({a, std::min(a + B, end), long(j)});
  }
  return blocks;
}

// Each block's mean path per receiver (obs) and its weight sqrt(samples) / sigma (w), [blocks * R].
void block_means(const Setup& s, const std::vector<Block>& blocks, std::vector<double>& obs, std::vector<double>& w) {
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const Block& bl = blocks[i];
    const double cnt = double(bl.b - bl.a);
    for (std::size_t k = 0; k < s.R; ++k) {
      double sum = 0;
      for (std::size_t n = bl.a; n < bl.b; ++n) sum += s.in->paths_m[n * s.R + k];
      obs[i * s.R + k] = sum / cnt;
      w[i * s.R + k] = std::sqrt(cnt) / s.in->path_sigma_m[k];
    }
  }
}

ceres::Problem::Options problem_options() {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // the interior prior is shared
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.disable_all_safety_checks = true;  // every block is built here, consistently: saves ~1 us per block
  return po;
}

// The pass's problem, and near: the flight and the knots it sees (up to knot W; -1: none), for
// the covariance. The terms are owned here, the problems share them.
template <int D>
struct PassProblem {
  PassProblem(const Setup& s, const Model<D>& m, long near_knot, std::size_t terms)
      : ctx{s.g, &s.bed, m.p0, int(s.R)}, problem(problem_options()), near(problem_options()), W(near_knot) {
    costs.reserve(terms + 8);
  }
  const Ctx ctx;
  ceres::Problem problem, near;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  std::unique_ptr<ceres::CostFunction> interior;  // the prior's term between free knots, shared
  long W;
  const double* fixed_g = nullptr;  // g when it is not fitted: no column of the Jacobian
  std::size_t blocks = 0, nonzeros = 0;

  void add(ceres::CostFunction* c, const std::vector<double*>& params, bool own, long last_knot) {
    if (own) costs.emplace_back(c);
    problem.AddResidualBlock(c, nullptr, params);
    if (last_knot <= W) near.AddResidualBlock(c, nullptr, params);
    std::size_t cols = 0;
    for (std::size_t i = 0; i < params.size(); ++i)
      if (params[i] != fixed_g) cols += std::size_t(c->parameter_block_sizes()[i]);
    nonzeros += std::size_t(c->num_residuals()) * cols;
    ++blocks;
  }
};

template <int D>
double* knot_ptr(Model<D>& m, long j) {
  return m.q.data() + std::size_t(j) * D;
}

// The path observations: the flight's on the parabola, the first interval's between the
// parabola's point at contact and knot 1, the others between their two knots.
template <int D>
void add_observations(PassProblem<D>& pp, const Setup& s, Model<D>& m, const std::vector<Block>& blocks,
                      const std::vector<double>& obs, const std::vector<double>& w) {
  double *f = m.f.data(), *g = &m.g;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const Block& bl = blocks[i];
    const double* o = &obs[i * s.R];
    const double* wi = &w[i * s.R];
    const double cnt = double(bl.b - bl.a), mid = 0.5 * double(bl.a + bl.b - 1);
    if (bl.interval == 0) {
      const double t = m.tau(mid), var = (cnt * cnt - 1) / (12 * m.fs * m.fs);
      pp.add(new ceres::AutoDiffCostFunction<FlightObs<D>, ceres::DYNAMIC, 2 * D, 1>(
                 new FlightObs<D>{&pp.ctx, o, wi, t, t * t + var}, int(s.R)),
             {f, g}, true, 0);
    } else {
      const long j = bl.interval;
      const double u = (mid - double(m.nc + std::size_t(j - 1) * m.K)) / double(m.K);
      if (j == 1)
        pp.add(new ceres::AutoDiffCostFunction<ContactObs<D>, ceres::DYNAMIC, 2 * D, 1, D>(
                   new ContactObs<D>{&pp.ctx, o, wi, u, m.tau(double(m.nc))}, int(s.R)),
               {f, g, knot_ptr(m, 1)}, true, 1);
      else
        pp.add(new ceres::AutoDiffCostFunction<KnotObs<D>, ceres::DYNAMIC, D, D>(new KnotObs<D>{&pp.ctx, o, wi, u},
                                                                                  int(s.R)),
               {knot_ptr(m, j - 1), knot_ptr(m, j)}, true, j);
    }
  }
}

// Smoothness prior: the S-th difference of knots h apart under a white S-th derivative of
// spectral density q has variance q c_S h^(2S-1) (the difference is the process convolved
// with S boxes of width h: c_2 = 2/3, c_3 = 11/20). M: the knots of the pass.
template <int D>
void add_prior(PassProblem<D>& pp, const Setup& s, Model<D>& m, std::size_t M) {
  const int S = s.opt.smoothing_order;
  const double h = m.h(), cS = S == 2 ? 2.0 / 3.0 : 11.0 / 20.0;
  const double wp = 1.0 / std::sqrt(s.opt.smoothing_psd * cS * std::pow(h, 2 * S - 1));
  static constexpr double c2[3] = {1, -2, 1}, c3[4] = {-1, 3, -3, 1};
  const double* coeff = S == 2 ? c2 : c3;
  if (S == 2)
    pp.interior = std::make_unique<InteriorPrior<D, 2>>(wp);
  else
    pp.interior = std::make_unique<InteriorPrior<D, 3>>(wp);
  for (long first = -(S - 1); first <= long(M) - S; ++first) {
    if (first >= 1) {
      std::vector<double*> ps;
      for (long j = first; j <= first + S; ++j) ps.push_back(knot_ptr(m, j));
      pp.add(pp.interior.get(), ps, false, first + S);
      continue;
    }
    auto* bp = new BoundaryPrior<D>{wp, S + 1, {}, {}, {}};
    auto* cost = new ceres::DynamicAutoDiffCostFunction<BoundaryPrior<D>, 4>(bp);
    cost->AddParameterBlock(2 * D);
    cost->AddParameterBlock(1);
    std::vector<double*> ps{m.f.data(), &m.g};
    for (int i = 0; i <= S; ++i) {
      const long j = first + i;
      bp->coeff[i] = coeff[i];
      bp->tau[i] = m.tau(double(m.nc)) + double(j) * h;
      bp->block[i] = j <= 0 ? 0 : int(ps.size());
      if (j > 0) {
        cost->AddParameterBlock(D);
        ps.push_back(knot_ptr(m, j));
      }
    }
    cost->SetNumResiduals(D);
    pp.add(cost, ps, true, first + S);
  }
}

ceres::Solver::Options pass_solver_options(const Setup& s, bool full) {
  ceres::Solver::Options so =
      fit::solver_options(full ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR, s.opt.max_iterations);
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;  // measured faster than EIGEN_SPARSE here (free mode 0.5 vs 0.7 s)
  so.logging_type = ceres::SILENT;
  // The problem is nearly linear but, with the prior, badly conditioned along the knot chain:
  // LM's default damping (radius 1e4) holds the smooth modes back for a dozen iterations.
  so.initial_trust_region_radius = 1e12;
  return so;
}

// The flight parameters' covariance (and g's, when fitted), from the near problem.
template <int D>
void flight_covariance(PassProblem<D>& pp, double* f, double* g, bool free_g, PassOutcome<D>& out) {
  const auto t1 = Clock::now();
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  co.num_threads = 1;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> want{{f, f}};
  if (free_g) want.insert(want.end(), {{f, g}, {g, g}});
  if (cov.Compute(want, &pp.near)) {
    Eigen::Matrix<double, 2 * D, 2 * D, Eigen::RowMajor> c;
    out.cov_ok = cov.GetCovarianceBlock(f, f, c.data());
    out.cov.template topLeftCorner<2 * D, 2 * D>() = c;
    if (free_g) {
      Eigen::Matrix<double, 2 * D, 1> fg;
      double gg = 0;
      out.cov_ok = out.cov_ok && cov.GetCovarianceBlock(f, g, fg.data()) && cov.GetCovarianceBlock(g, g, &gg);
      out.cov.template topRightCorner<2 * D, 1>() = fg;
      out.cov.template bottomLeftCorner<1, 2 * D>() = fg.transpose();
      out.cov(2 * D, 2 * D) = gg;
    }
  }
  out.cov_s = seconds_since(t1);
}

}  // namespace

template <int D>
PassOutcome<D> solve_pass(const Setup& s, Model<D>& m, bool fit_flight, bool full) {
  PassOutcome<D> out;
  const std::vector<Block> blocks = observation_blocks(s, m, full);
  std::vector<double> obs(blocks.size() * s.R), w(blocks.size() * s.R);
  block_means(s, blocks, obs, w);
  const bool want_cov = full && fit_flight && s.opt.covariance;
  PassProblem<D> pp(s, m, want_cov ? long(near_knots(s, m)) : -1, blocks.size());
  double *f = m.f.data(), *g = &m.g;
  const bool free_g = fit_flight && s.opt.free_gravity;
  if (!free_g) pp.fixed_g = g;
  pp.problem.AddParameterBlock(f, 2 * D);
  pp.problem.AddParameterBlock(g, 1);
  add_observations(pp, s, m, blocks, obs, w);
  add_prior(pp, s, m, full ? m.M : 0);
  if (!fit_flight) pp.problem.SetParameterBlockConstant(f);
  if (!free_g) {
    pp.problem.SetParameterBlockConstant(g);
    if (pp.near.HasParameterBlock(g)) pp.near.SetParameterBlockConstant(g);
  }
  out.parameters = std::size_t(pp.problem.NumParameters()) - (fit_flight ? 0 : 2 * D) - (free_g ? 0 : 1);
  out.blocks = pp.blocks, out.nonzeros = pp.nonzeros;

  const ceres::Solver::Options so = pass_solver_options(s, full);
  const auto t0 = Clock::now();
  ceres::Solve(so, &pp.problem, &out.summary);
  out.solve_s = seconds_since(t0);
  m.sync_contact_knot();
  if (want_cov && out.summary.IsSolutionUsable()) flight_covariance(pp, f, g, free_g, out);
  return out;
}

template PassOutcome<1> solve_pass<1>(const Setup&, Model<1>&, bool, bool);
template PassOutcome<3> solve_pass<3>(const Setup&, Model<3>&, bool, bool);

}  // namespace radar::batch
