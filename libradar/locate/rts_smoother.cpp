#include "libradar/locate/rts_smoother.h"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "libradar/base/errors.h"

namespace radar {

void RtsOptions::validate() const {
  require(jerk_psd > 0 && jerk_psd <= 1e20, "rts.jerk_psd", jerk_psd, "in (0, 1e20] m^2/s^5");
  require(initial_velocity_sigma_mps > 0 && initial_velocity_sigma_mps <= 1e6, "rts.initial_velocity_sigma_mps",
          initial_velocity_sigma_mps, "in (0, 1e6] m/s");
  require(initial_accel_sigma_mps2 > 0 && initial_accel_sigma_mps2 <= 1e9, "rts.initial_accel_sigma_mps2",
          initial_accel_sigma_mps2, "in (0, 1e9] m/s^2");
}

RtsStorage::RtsStorage(std::size_t capacity, bool vertical)
    : capacity_(capacity), stride_(vertical ? 3 + 6 : 9 + 45), vertical_(vertical) {
  data_.resize(capacity * stride_);
}

namespace {

template <int A>
using State = Eigen::Matrix<double, 3 * A, 1>;
template <int A>
using Cov = Eigen::Matrix<double, 3 * A, 3 * A>;

// Transition and process noise of the white-jerk model over one step h (scaled time), with
// spectral density q (scaled): per axis [[h^5/20, h^4/8, h^3/6], [., h^3/3, h^2/2], [., ., h]] q.
template <int A>
void model(double h, double q, Cov<A>& F, Cov<A>& Q) {
  const Eigen::Matrix3d f = (Eigen::Matrix3d() << 1, h, h * h / 2, 0, 1, h, 0, 0, 1).finished();
  const double h2 = h * h, h3 = h2 * h;
  const Eigen::Matrix3d qq =
      q * (Eigen::Matrix3d() << h3 * h2 / 20, h2 * h2 / 8, h3 / 6, h2 * h2 / 8, h3 / 3, h2 / 2, h3 / 6, h2 / 2, h)
              .finished();
  F.setZero();
  Q.setZero();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      F.template block<A, A>(r * A, c * A) = f(r, c) * Eigen::Matrix<double, A, A>::Identity();
      Q.template block<A, A>(r * A, c * A) = qq(r, c) * Eigen::Matrix<double, A, A>::Identity();
    }
}

template <int A>
void store(const State<A>& x, const Cov<A>& P, double* out) {
  constexpr int S = 3 * A;
  for (int i = 0; i < S; ++i) out[i] = x[i];
  double* p = out + S;
  for (int r = 0; r < S; ++r)
    for (int c = r; c < S; ++c) *p++ = P(r, c);
}

template <int A>
void load(const double* in, State<A>& x, Cov<A>& P) {
  constexpr int S = 3 * A;
  for (int i = 0; i < S; ++i) x[i] = in[i];
  const double* p = in + S;
  for (int r = 0; r < S; ++r)
    for (int c = r; c < S; ++c) P(r, c) = P(c, r) = *p++;
}

// The measured coordinates: z alone, or x y z.
template <int A>
Eigen::Matrix<double, A, 1> measured(const Vec3& p) {
  if constexpr (A == 1) {
    return Eigen::Matrix<double, 1, 1>(p.z());
  } else {
    return p;
  }
}
template <int A>
Eigen::Matrix<double, A, A> measured_cov(const Eigen::Matrix3d& c) {
  if constexpr (A == 1) {
    return Eigen::Matrix<double, 1, 1>(c(2, 2));
  } else {
    return c;
  }
}

}  // namespace

RtsSmoother::RtsSmoother(const RtsOptions& opt, double sample_rate_hz) : opt_(opt) {
  opt_.validate();
  require(sample_rate_hz > 0 && std::isfinite(sample_rate_hz), "rts.sample_rate_hz", sample_rate_hz, "> 0 Hz");
  dt_ = 1.0 / sample_rate_hz;
}

void RtsSmoother::reset(const Vec3& position, const Eigen::Matrix3d& position_cov, RtsStorage& storage) {
  if (storage.vertical() != opt_.vertical) throw ConfigError("rts: the storage was sized for the other mode");
  storage.size_ = 0;
  first_ = true;
  summary_ = {};
  nis_sum_ = 0;
  origin_ = position;
  const int A = opt_.vertical ? 1 : 3;
  // Smoothing time of a white-jerk filter: (r / q)^(1/6), r = sigma^2 dt the noise density.
  const double var = opt_.vertical ? position_cov(2, 2) : position_cov.trace() / 3;
  T_ = (var > 0 && std::isfinite(var)) ? std::pow(var * dt_ / opt_.jerk_psd, 1.0 / 6.0) : dt_;
  T_ = std::min(std::max(T_, dt_), 1e6 * dt_);
  x_.setZero();
  P_.setZero();
  for (int i = 0; i < A; ++i) {
    const int ax = opt_.vertical ? 2 : i;
    x_[i] = position[ax];  // the state holds positions relative to nothing: metres as given
    P_(i + A, i + A) = std::pow(opt_.initial_velocity_sigma_mps * T_, 2);
    P_(i + 2 * A, i + 2 * A) = std::pow(opt_.initial_accel_sigma_mps2 * T_ * T_, 2);
  }
  if (opt_.vertical)
    P_(0, 0) = position_cov(2, 2);
  else
    P_.topLeftCorner<3, 3>() = position_cov;
}

template <int A>
void RtsSmoother::filter_impl(const Vec3* positions, const Eigen::Matrix3d* covs, std::size_t cov_stride,
                              std::size_t n, RtsStorage& st) {
  constexpr int S = 3 * A;
  Cov<A> F, Q;
  model<A>(dt_ / T_, opt_.jerk_psd * std::pow(T_, 5), F, Q);
  State<A> x = x_.template head<S>();
  Cov<A> P = P_.template topLeftCorner<S, S>();
  for (std::size_t i = 0; i < n; ++i) {
    if (!first_) {
      x = F * x;
      P = F * P * F.transpose() + Q;
    }
    first_ = false;
    const Eigen::Matrix<double, A, 1> y = measured<A>(positions[i]) - x.template head<A>();
    const Eigen::Matrix<double, A, A> Sm =
        P.template topLeftCorner<A, A>() + measured_cov<A>(covs[i * cov_stride]);
    const Eigen::LLT<Eigen::Matrix<double, A, A>> llt(Sm);
    if (llt.info() == Eigen::Success && y.allFinite()) {
      // K = P H^T S^-1; P -= L L^T with L = P H^T chol(S)^-T: symmetric by construction.
      const Eigen::Matrix<double, S, A> PHt = P.template leftCols<A>();
      const Eigen::Matrix<double, A, S> LT = llt.matrixL().solve(PHt.transpose());
      const Eigen::Matrix<double, A, 1> w = llt.matrixL().solve(y);
      x += LT.transpose() * w;
      P -= LT.transpose() * LT;
      nis_sum_ += w.squaredNorm() / A;
    } else {
      ++summary_.skipped;
    }
    store<A>(x, P, &st.data_[(st.size_ + i) * st.stride_]);
  }
  st.size_ += n;
  summary_.samples += n;
  summary_.mean_nis = summary_.samples > summary_.skipped ? nis_sum_ / double(summary_.samples - summary_.skipped) : 0;
  x_.template head<S>() = x;
  P_.template topLeftCorner<S, S>() = P;
}

void RtsSmoother::filter(const Vec3* positions, const Eigen::Matrix3d* covs, std::size_t cov_stride, std::size_t n,
                         RtsStorage& storage) {
  if (storage.vertical() != opt_.vertical) throw ConfigError("rts: the storage was sized for the other mode");
  if (storage.size_ + n > storage.capacity_)
    throw ConfigError("rts: storage for " + std::to_string(storage.capacity_) + " samples cannot take " +
                      std::to_string(storage.size_ + n));
  if (opt_.vertical)
    filter_impl<1>(positions, covs, cov_stride, n, storage);
  else
    filter_impl<3>(positions, covs, cov_stride, n, storage);
}

template <int A>
void RtsSmoother::smooth_impl(const RtsStorage& st, Vec3* position, Vec3* velocity, Vec3* position_sigma,
                              Vec3* velocity_sigma) const {
  Cov<A> F, Q;
  model<A>(dt_ / T_, opt_.jerk_psd * std::pow(T_, 5), F, Q);
  auto emit = [&](std::size_t n, const State<A>& x, const Cov<A>& P) {
    Vec3 p = origin_, v = Vec3::Zero(), sp = Vec3::Zero(), sv = Vec3::Zero();
    for (int i = 0; i < A; ++i) {
      const int ax = A == 1 ? 2 : i;
      p[ax] = x[i];
      v[ax] = x[A + i] / T_;
      sp[ax] = std::sqrt(std::max(P(i, i), 0.0));
      sv[ax] = std::sqrt(std::max(P(A + i, A + i), 0.0)) / T_;
    }
    if (position) position[n] = p;
    if (velocity) velocity[n] = v;
    if (position_sigma) position_sigma[n] = sp;
    if (velocity_sigma) velocity_sigma[n] = sv;
  };
  const std::size_t N = st.size_;
  if (N == 0) return;
  State<A> xs, xf;
  Cov<A> Ps, Pf;
  load<A>(&st.data_[(N - 1) * st.stride_], xs, Ps);
  emit(N - 1, xs, Ps);
  for (std::size_t n = N - 1; n-- > 0;) {
    load<A>(&st.data_[n * st.stride_], xf, Pf);
    const State<A> xp = F * xf;
    const Cov<A> FPf = F * Pf;
    const Cov<A> Pp = FPf * F.transpose() + Q;
    // C = Pf F^T Pp^-1, from Pp C^T = F Pf (Pp symmetric positive definite: Cholesky).
    const Cov<A> C = Pp.llt().solve(FPf).transpose();
    xs = xf + C * (xs - xp);
    Ps = Pf + C * (Ps - Pp) * C.transpose();
    Ps = 0.5 * (Ps + Ps.transpose()).eval();
    emit(n, xs, Ps);
  }
}

RtsSummary RtsSmoother::smooth(const RtsStorage& storage, Vec3* position, Vec3* velocity, Vec3* position_sigma,
                               Vec3* velocity_sigma) const {
  if (storage.vertical() != opt_.vertical) throw ConfigError("rts: the storage was sized for the other mode");
  if (opt_.vertical)
    smooth_impl<1>(storage, position, velocity, position_sigma, velocity_sigma);
  else
    smooth_impl<3>(storage, position, velocity, position_sigma, velocity_sigma);
  return summary_;
}

Eigen::Matrix3d locate_covariance(const Geometry& g, const Vec3& p, const double* sigma, bool vertical,
                                  const BedModel& bed) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, 16, 3>;
  const Eigen::Index R = Eigen::Index(g.rx.size());
  Rows Hw(R, 3);  // rows weighted by 1 / sigma_d: the Fisher information is Hw^T Hw
  visit_paths(g, bed, p, [&](std::size_t k, double, const Vec3& grad, double) {
    Hw.row(Eigen::Index(k)) = grad.transpose() / sigma[k];
  });
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  if (vertical) {
    const double fz = Hw.col(2).squaredNorm();
    cov(2, 2) = fz > 0 ? 1 / fz : inf;
    return cov;
  }
  const Eigen::JacobiSVD<Rows> svd(Hw, Eigen::ComputeFullV);
  const auto& s = svd.singularValues();
  if (s.size() < 3 || !(s[2] > 1e-12 * s[0])) return Eigen::Matrix3d::Constant(inf);
  const Eigen::Matrix3d V = svd.matrixV();
  return V * s.cwiseInverse().cwiseAbs2().asDiagonal() * V.transpose();
}

}  // namespace radar
