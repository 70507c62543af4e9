#pragma once
// The batch track's model (batch_track*.cpp only; it includes Ceres): the position of the
// rest, the free-fall parabola and the knots after contact, and the Ceres cost terms of the
// path observations and the smoothness prior.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"
#include "libradar/iq/fit_common.h"

namespace radar::batch {

struct Ctx {
  const Geometry* g;
  const BedModel* bed;
  Vec3 p0;
  int R;
};

// The full position from the D fitted coordinates (D = 3: x y z; D = 1: z, x y at p0).
template <int D, typename T>
inline void place(const T* q, const Vec3& p0, T* p) {
  if constexpr (D == 3) {
    p[0] = q[0], p[1] = q[1], p[2] = q[2];
  } else {
    p[0] = T(p0.x()), p[1] = T(p0.y()), p[2] = q[0];
  }
}

// The parabola's fitted coordinates at tau after release, f = [p_r, v_r]; tau2 is tau^2 at a
// point, or the mean of tau^2 over a block; g a number or Ceres' parameter (free_gravity: the
// same arithmetic, so that a constant g gives the numbers a double gives).
template <int D, typename T, typename G>
inline void parabola(const T* f, double tau, double tau2, const G& g, T* q) {
  for (int i = 0; i < D; ++i) q[i] = f[i] + f[D + i] * tau;
  q[D - 1] -= T(0.5 * g * tau2);
}

template <int D, typename T>
inline void path_residuals(const Ctx& c, const T* q, const double* obs, const double* w, T* r) {
  T p[3];
  place<D>(q, c.p0, p);
  for (int k = 0; k < c.R; ++k) r[k] = (T(obs[k]) - bistatic_path(p, c.g->tx, c.g->rx[std::size_t(k)], *c.bed)) * w[k];
}

template <int D>
struct FlightObs {
  const Ctx* c;
  const double *obs, *w;
  double tau, tau2;
  template <typename T>
  bool operator()(const T* f, const T* g, T* r) const {
    T q[D];
    parabola<D>(f, tau, tau2, g[0], q);
    path_residuals<D>(*c, q, obs, w, r);
    return true;
  }
};

template <int D>
struct KnotObs {  // block mean position (1 - u) a + u b
  const Ctx* c;
  const double *obs, *w;
  double u;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    T q[D];
    for (int i = 0; i < D; ++i) q[i] = (1.0 - u) * a[i] + u * b[i];
    path_residuals<D>(*c, q, obs, w, r);
    return true;
  }
};

template <int D>
struct ContactObs {  // the first interval: from the parabola's point at contact to knot 1
  const Ctx* c;
  const double *obs, *w;
  double u, tau_c;
  template <typename T>
  bool operator()(const T* f, const T* g, const T* b, T* r) const {
    T a[D], q[D];
    parabola<D>(f, tau_c, tau_c * tau_c, g[0], a);
    for (int i = 0; i < D; ++i) q[i] = (1.0 - u) * a[i] + u * b[i];
    path_residuals<D>(*c, q, obs, w, r);
    return true;
  }
};

// Finite differences of order S = 2, 3 with both ends at free knots: linear, constant Jacobian.
template <int D, int S>
class InteriorPrior;
template <int D>
class InteriorPrior<D, 2> : public ceres::SizedCostFunction<D, D, D, D> {
 public:
  explicit InteriorPrior(double w) : w_(w) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    static constexpr double c[3] = {1, -2, 1};
    return eval(x, r, J, c, 3);
  }
  bool eval(double const* const* x, double* r, double** J, const double* c, int n) const {
    for (int i = 0; i < D; ++i) {
      double s = 0;
      for (int j = 0; j < n; ++j) s += c[j] * x[j][i];
      r[i] = w_ * s;
    }
    if (J)
      for (int j = 0; j < n; ++j)
        if (J[j])
          for (int i = 0; i < D * D; ++i) J[j][i] = (i / D == i % D) ? w_ * c[j] : 0.0;
    return true;
  }

 private:
  double w_;
};
template <int D>
class InteriorPrior<D, 3> : public ceres::SizedCostFunction<D, D, D, D, D> {
 public:
  explicit InteriorPrior(double w) : base_(w) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    static constexpr double c[4] = {-1, 3, -3, 1};
    return base_.eval(x, r, J, c, 4);
  }

 private:
  InteriorPrior<D, 2> base_;
};

// A difference that reaches back into the parabola: knots at or before contact are its points.
template <int D>
struct BoundaryPrior {
  double w;
  int n;                 // knots in the difference, order + 1
  double coeff[4];
  double tau[4];         // for parabola knots: time after release
  int block[4];          // 0: the parabola (parameter blocks 0 and 1, f and g), j >= 2: parameter block j
  template <typename T>
  bool operator()(T const* const* x, T* r) const {
    for (int i = 0; i < D; ++i) r[i] = T(0.0);
    for (int s = 0; s < n; ++s) {
      T q[D];
      if (block[s] == 0)
        parabola<D>(x[0], tau[s], tau[s] * tau[s], x[1][0], q);
      else
        for (int i = 0; i < D; ++i) q[i] = x[block[s]][i];
      for (int i = 0; i < D; ++i) r[i] += coeff[s] * q[i];
    }
    for (int i = 0; i < D; ++i) r[i] *= w;
    return true;
  }
};

// The model with its parameters: what Ceres adjusts and what the outputs are evaluated from.
template <int D>
struct Model {
  std::size_t N = 0, nr = 0, nc = 0, K = 2, M = 0;  // knots 0..M at nc + j K
  std::size_t window = 0;         // flight samples observed before contact (max_window_s); 0 = all
  double fs = 1.0, g = 9.81;      // g: the scene's, or Ceres' parameter (free_gravity)
  Vec3 p0 = Vec3::Zero();
  std::array<double, 2 * D> f{};  // p_r, v_r: fitted coordinates
  std::vector<double> q;          // (M + 1) * D; knot 0 is the parabola's point at contact

  double h() const { return double(K) / fs; }
  std::size_t first_observed() const { return window > 0 && nc - nr > window ? nc - window : nr; }
  double tau(double n) const { return (n - double(nr)) / fs; }
  void parabola_at(double t, double* out) const { parabola<D>(f.data(), t, t * t, g, out); }
  void knot(long j, double* out) const {
    if (j <= 0)
      parabola_at(tau(double(nc)) + double(j) * h(), out);
    else
      for (int i = 0; i < D; ++i) out[i] = q[std::size_t(j) * D + i];
  }
  Vec3 full(const double* c) const {
    Vec3 p;
    place<D>(c, p0, p.data());
    return p;
  }
  void sync_contact_knot() { parabola_at(tau(double(nc)), q.data()); }
  void resize(std::size_t n, std::size_t r, std::size_t c, std::size_t k) {
    N = n, nr = r, nc = c, K = k;
    M = (N - nc + K - 1) / K;
    q.assign((M + 1) * D, 0.0);
  }
  Vec3 position(std::size_t n) const {
    if (n < nr) return p0;
    double c[D];
    if (n < nc) {
      parabola_at(tau(double(n)), c);
      return full(c);
    }
    between_knots(n, [this](long j, double* out) { knot(j, out); }, c);
    return full(c);
  }
  // Linear interpolation at sample n >= nc of a quantity given at the knots by at(j, out).
  template <class At>
  void between_knots(std::size_t n, const At& at, double* c) const {
    const std::size_t j = (n - nc) / K;
    const double u = double(n - nc - j * K) / double(K);
    double a[D], b[D];
    at(long(j), a);
    at(long(j + 1), b);
    for (int i = 0; i < D; ++i) c[i] = (1 - u) * a[i] + u * b[i];
  }
  // Knot velocity: central difference (one-sided at the last knot), in fitted coordinates.
  void knot_velocity(long j, double* out) const {
    double a[D], b[D];
    const bool last = std::size_t(j) >= M;
    knot(j - 1, a);
    knot(last ? j : j + 1, b);
    const double span = last ? h() : 2 * h();
    for (int i = 0; i < D; ++i) out[i] = (b[i] - a[i]) / span;
  }
  Vec3 velocity(std::size_t n) const {
    Vec3 v = Vec3::Zero();
    if (n < nr) return v;
    double c[D];
    if (n < nc) {
      for (int i = 0; i < D; ++i) c[i] = f[D + i];
      c[D - 1] -= g * tau(double(n));
    } else {
      between_knots(n, [this](long j, double* out) { knot_velocity(j, out); }, c);
    }
    if constexpr (D == 3) {
      v = Vec3(c[0], c[1], c[2]);
    } else {
      v.z() = c[0];
    }
    return v;
  }
};

}  // namespace radar::batch
