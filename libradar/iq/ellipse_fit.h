#pragma once
// IQ-mismatch estimation (DESIGN.md §3). Receiver model:
//   I = A(t) cos(phi) + I0,   Q = g A(t) sin(phi + psi) + Q0
// with the amplitude A drifting smoothly along the trajectory. Rungs:
//   - algebraic, one of (on centred, scaled data; none models the drift: the trace is a
//     spiral, not an ellipse):
//       Direct: Halir-Flusser, the ellipse constraint built in; biased by the noise on
//         short arcs (it shrinks and flattens the ellipse);
//       Taubin: generalised eigenproblem with the gradient-weighted normalisation
//         (removes the leading noise bias up to a term in e = (1,0,1,0,0,0));
//       Hyper:  Kanatani's hyper-renormalisation (Kanatani, Al-Sharadqah, Chernov & Sugaya
//         2012; its first pass is HyperLS, Kanatani & Rangarajan 2011): no second-order
//         noise bias. Taubin and Hyper may return a hyperbola on a short noisy arc: they
//         then fall back to Direct, with a note;
//   - geometric: Levenberg-Marquardt (Ceres) on the orthogonal distance of each sample to
//     the model with A a Chebyshev polynomial along the arc (the start's unwrapped phase); with known receiver constants
//     (g, psi) it fits only the circle (centre and amplitude).
#include <complex>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "libradar/base/process_result.h"
#include "libradar/base/option_fields.h"

namespace radar {

// The algebraic conic fits (see above).
enum class AlgebraicFit { Direct, Taubin, Hyper };
template <>
struct EnumNames<AlgebraicFit> {
  static constexpr const char* names[] = {"direct", "taubin", "hyper"};
};

struct EllipseFitOptions {
  bool geometric = true;            // refine the algebraic fit by LM (accurate path)
  AlgebraicFit algebraic = AlgebraicFit::Hyper;  // the fit alone (geometric = false) or LM's start
  int hyper_iterations = 20;        // reweighting passes of Hyper (1 = HyperLS), [1, 100]
  int amplitude_degree = 4;         // Chebyshev degree of A(t), [0, 8]; lowered on short arcs
  double min_arc_turns = 0.35;      // shorter arcs do not determine g and psi, [0.05, 5] turns
  // The DC offsets may drift (a real bench's oscillator leakage and clutter): the geometric fit
  // tries Chebyshev degrees up to this and keeps the one the information criterion picks, [0, 3].
  int dc_drift_degree = DcDrift::kMaxDegree;
  int max_iterations = 100;         // LM iterations, [1, 1000]
  double max_gain = 5.0;            // a fitted gain outside [1/max_gain, max_gain] is no receiver's, [1.1, 100]
  double min_snr = 10.0;            // amplitude / residual RMS below this: the ellipse is noise, [1, 1e6]
  std::optional<ReceiverConstants> constants;  // known g, psi: fit the circle only
  static const std::vector<Field<EllipseFitOptions>>& fields();  // each field's range, unit and help: validate(), the option table
  void validate() const;            // ConfigError naming the field
};

// The correction: z = I' + j Q' with I' = I - I0, Q' = ((Q - Q0)/g - I' sin psi) / cos psi,
// so that z = A e^{j phi}.
class IqCorrector {
 public:
  IqCorrector() = default;
  explicit IqCorrector(const ReceiverCorrection& c);
  std::complex<double> operator()(double i, double q) const {
    const double ic = i - i0_;
    return {ic, ((q - q0_) * inv_g_ - ic * sin_psi_) * inv_cos_psi_};
  }
  // re[n] + j im[n] = (*this)(iq[n * stride], iq[n * stride + 1]), n < count: the same
  // arithmetic, bit for bit, in SIMD lanes (simd.h), into the phase tracker's split layout.
  void apply(const double* iq, std::size_t stride, std::size_t count, double* re, double* im) const;

 private:
  double i0_ = 0, q0_ = 0, inv_g_ = 1, sin_psi_ = 0, inv_cos_psi_ = 1;
};

struct EllipseFitResult {
  bool ok = false;
  std::string message;              // why not ok, or notes (degree lowered, ...)
  ReceiverCorrection correction;
  // Chebyshev coefficients of the amplitude along the arc: on the algebraic start's unwrapped
  // phase over [phase0_rad, phase1_rad] (a function of where the target is, not of time).
  std::vector<double> amplitude_coeffs;
  double phase0_rad = 0, phase1_rad = 1;
};

// Fits the receiver model to samples (t[n], i[n], q[n]), in time order. Samples should span
// the motion; samples at rest may be included (they pin one point of the ellipse). The
// amplitude runs along the arc (its unwrapped phase), the offsets' drift in time.
EllipseFitResult fit_iq_ellipse(const std::vector<double>& t, const std::vector<double>& i,
                                const std::vector<double>& q, const EllipseFitOptions& opt);

// Direct algebraic fit only (Halir & Flusser 1998), exposed for tests and the ladder.
// Returns false when the points do not determine an ellipse (b^2 - 4ac >= 0).
bool fit_ellipse_direct(const std::vector<double>& i, const std::vector<double>& q,
                        ReceiverCorrection& out);

struct AlgebraicFitResult {
  bool ok = false;           // out holds an ellipse
  bool fell_back = false;    // Taubin/Hyper gave no ellipse; out is the Direct fit
  double discriminant = 0;   // b^2 - 4ac of the requested method's conic (centred, scaled data; < 0: ellipse)
  int iterations = 0;        // Hyper's reweighting passes (1 for Taubin and Direct)
  std::string message;       // why not ok, or the fallback note
};

// One algebraic fit of the ladder; `iterations` bounds Hyper's passes, [1, 100].
AlgebraicFitResult fit_ellipse_algebraic(const std::vector<double>& i, const std::vector<double>& q,
                                         AlgebraicFit method, ReceiverCorrection& out, int iterations = 20);

// Turns covered by the corrected trace (unwrapped phase span / 2 pi).
double arc_turns(const std::vector<double>& i, const std::vector<double>& q, const ReceiverCorrection& c);

}  // namespace radar
