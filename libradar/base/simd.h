#pragma once
// Explicit SIMD lanes for the streaming kernels (GCC/Clang vector extensions, no intrinsics):
// V2 = two doubles (SSE2, the x86-64 baseline; NEON on arm64) and V4 = four (AVX2, used where
// the processor has it, chosen at run time by has_avx2()). A kernel written once over the lane
// type does the same IEEE operations in every lane, and AVX2 is used without FMA (nothing is
// fused), so scalar, two-lane and four-lane forms give equal results, bit for bit: the output
// does not depend on the machine. The helpers are always inlined so that a function compiled
// with RADAR_AVX2 compiles them for AVX2.
#include <cstdint>
#include <cstring>

#pragma GCC diagnostic ignored "-Wpsabi"  // V4 values never cross a call: everything is inlined

#define RADAR_LANES inline __attribute__((always_inline))
#if defined(__x86_64__) && defined(__GNUC__)
#define RADAR_AVX2 __attribute__((target("avx2")))
#define RADAR_HAS_AVX2 1
#else
#define RADAR_AVX2
#define RADAR_HAS_AVX2 0
#endif

namespace radar::simd {

typedef double V2 __attribute__((vector_size(16)));
typedef std::int64_t M2 __attribute__((vector_size(16)));  // what a V2 comparison gives
typedef double V4 __attribute__((vector_size(32)));
typedef std::int64_t M4 __attribute__((vector_size(32)));
template <class V> struct MaskOf;
template <> struct MaskOf<V2> { using type = M2; };
template <> struct MaskOf<V4> { using type = M4; };

inline bool has_avx2() {
#if RADAR_HAS_AVX2
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
#else
  return false;
#endif
}

RADAR_LANES double sel(bool m, double a, double b) { return m ? a : b; }
template <class M, class V> RADAR_LANES V sel(M m, V a, V b) { return m ? a : b; }
RADAR_LANES double abs_of(double a) { return __builtin_fabs(a); }
template <class V> RADAR_LANES V abs_of(V a) {
  using M = typename MaskOf<V>::type;
  return V(M(a) & (M{} + INT64_MAX));
}
RADAR_LANES double with_sign_of(double a, double s) { return __builtin_copysign(a, s); }
template <class V> RADAR_LANES V with_sign_of(V a, V s) {
  using M = typename MaskOf<V>::type;
  const M sign = M{} + INT64_MIN;
  return V((M(a) & ~sign) | (M(s) & sign));
}
template <class V> RADAR_LANES V splat(double c) { return V{} + c; }
template <class V> RADAR_LANES V load(const double* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class V> RADAR_LANES void store(double* p, V v) { std::memcpy(p, &v, sizeof v); }
template <class V> constexpr std::size_t lanes() { return sizeof(V) / sizeof(double); }

// out[j] = sum_i a[j * lda + i] b[i], i < n, j < P, in one pass over b: each as four partial
// sums (index mod 4) combined (s0 + s1) + (s2 + s3), then the last n mod 4 terms in order; the
// same arithmetic with V2 or V4 lanes, and for every P.
template <class V, std::size_t P>
RADAR_LANES void dots(const double* a, std::size_t lda, const double* b, std::size_t n, double* out) {
  std::size_t i = 0;
  double s[P][4];
  if constexpr (lanes<V>() == 4) {
    V4 acc[P] = {};
    for (; i + 4 <= n; i += 4) {
      const V4 x = load<V4>(b + i);
      for (std::size_t j = 0; j < P; ++j) acc[j] += load<V4>(a + j * lda + i) * x;
    }
    for (std::size_t j = 0; j < P; ++j) store(s[j], acc[j]);
  } else {
    V2 lo[P] = {}, hi[P] = {};
    for (; i + 4 <= n; i += 4) {
      const V2 x0 = load<V2>(b + i), x1 = load<V2>(b + i + 2);
      for (std::size_t j = 0; j < P; ++j) lo[j] += load<V2>(a + j * lda + i) * x0, hi[j] += load<V2>(a + j * lda + i + 2) * x1;
    }
    for (std::size_t j = 0; j < P; ++j) store(s[j], lo[j]), store(s[j] + 2, hi[j]);
  }
  for (std::size_t j = 0; j < P; ++j) {
    double r = (s[j][0] + s[j][1]) + (s[j][2] + s[j][3]);
    for (std::size_t k = i; k < n; ++k) r += a[j * lda + k] * b[k];
    out[j] = r;
  }
}
template <class V> RADAR_LANES double dot(const double* a, const double* b, std::size_t n) {
  double r;
  dots<V, 1>(a, 0, b, n, &r);
  return r;
}

}  // namespace radar::simd
