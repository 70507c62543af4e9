#pragma once
// Cycle-slip detection by consistency (DESIGN.md §3). With R >= 4 receivers the per-sample
// least-squares locate leaves R - 3 redundant paths: its residual r_n = d_n - model(p_n)
// lies, to first order, in the null space of H^T, r_n = P_n eps_n with the projector
// P = I - H (H^T H)^-1 H^T. A cycle slip (receiver k's path jumps by s lambda, s = +-1, from
// sample c on) is a step s lambda P e_k in r: its size lambda sqrt(P_kk) tells whether the
// receiver's path is redundant enough to see it, its direction which receiver slipped.
//
// Each sample is located by one Gauss-Newton step from the previous sample's position with
// the pseudo-inverse of a linearisation computed within 5 mm (the chord method), and its
// residual projected by that linearisation's P: the converged residual to (rho kappa)^2 |G|
// |dp| (slip_detect.cpp). A longer step (the start, a slip) and a refractive bed (P's
// Jacobian is the one in air) take the full locate. Window sums come from running sums.
//
// Detection: for each candidate sample c, Delta(c) = mean(r[c, c+W)) - mean(r[c-W, c)) and
//   z_k(c) = (P Delta)_k / (sqrt(P_kk) sigma sqrt(2/W))   ~ N(0, 1) per receiver without a slip;
// a slip is declared at c when max_k |z_k(c)| exceeds the threshold and is the largest
// within W samples either side (the step's triangular response peaks at the slip sample).
// Threshold: 2 R Q(threshold) = false_alarm_per_sample (a union bound over the R receivers
// and both signs), so a record of M samples has a false alarm with probability at most
// M * false_alarm_per_sample (the sliding windows are correlated: the union bound over
// samples is conservative).
// Identification: each hypothesis (k, s) is undone on the W samples after c, which are
// located again; the step left must be consistent with the noise (below threshold +
// sqrt(R - 3) sigmas) for exactly one hypothesis. A second slip within the window fits no
// hypothesis: both windows are halved until one fits (down to 1 sample). Otherwise the
// slip is reported as unidentified and left uncorrected, and no decision is taken for the
// next W samples (the step stays in the residual): a symmetric geometry can make the steps
// of two receivers equal; two slips on the same sample match no single hypothesis. Two
// slips closer than W are both corrected when the earlier one has the larger z (it is
// decided first); otherwise the later is corrected and the earlier one missed. Receivers with P_kk < min_redundancy at the
// start are reported as undetectable: their slips move the position, not the residual.
// Correction: the path of k minus s lambda from c on; the buffered samples are located again.
//
// Streaming: process() takes blocks of paths [n * R] and writes the corrected paths delayed
// by latency() = 2 W - 1 samples; flush() writes the rest. A slip within W samples of either
// end of the record cannot be tested. Block-wise processing equals batch processing. No
// allocation per sample (slip events are appended to the summary).
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"
#include "libradar/locate/locate.h"

namespace radar {

struct SlipDetectOptions {
  double wavelength_m = 0.0299792458;   // lambda, the path change of one slip, (0, 1] m (10 GHz in air)
  double noise_sigma_m = 1e-4;          // per-sample path noise, 1-sigma, (0, wavelength_m / 20] m
  int window = 16;                      // samples each side of a candidate step, [2, 4096]
  double false_alarm_per_sample = 1e-9; // bound on P(false slip) per sample, [1e-15, 1e-3]
  double min_redundancy = 0.01;         // P_kk below which a receiver's slips are undetectable, (0, 1)
  int max_iterations = 20;              // Gauss-Newton iterations of the per-sample locate, [1, 200]
  void validate() const;                // ConfigError naming the field
};

struct SlipEvent {
  std::size_t sample = 0;   // first sample carrying the slip (counted from reset)
  int receiver = -1;        // the receiver that slipped; -1: not identified
  int cycles = 0;           // +1: its path jumped by +lambda (corrected by -lambda), -1; 0: not identified
  double statistic = 0.0;   // max_k |z_k| at the slip [noise sigmas]
  bool corrected = false;
  std::string note;         // why not identified (the ambiguous receivers), or empty
};

struct SlipSummary {
  bool ok = true;                 // false: a step was found that no single slip explains
  std::string message = "slip detection never ran";
  std::size_t samples = 0;        // samples written out
  std::size_t corrected = 0;      // slips found and corrected
  std::size_t unidentified = 0;   // steps found but not attributed (left uncorrected)
  std::vector<SlipEvent> slips;   // in order of sample
  std::vector<int> undetectable_receivers;  // P_kk < min_redundancy at the start position
  double threshold_sigma = 0.0;   // the detection threshold on |z|
  double residual_rms_m = 0.0;    // RMS locate residual of the corrected paths written
  std::string brief() const;      // one line: counts and positions
};

class SlipDetector {
 public:
  // Throws ConfigError for fewer than 4 receivers (no redundant path: slips cannot be
  // detected), more than 16, or a bad option.
  SlipDetector(const Geometry& g, const BedModel& bed, const SlipDetectOptions& opt);
  // Starts a record: the position guess for its first sample.
  void reset(const Vec3& start);
  // paths [n * R] row-major; out [n * R] receives the corrected rows delayed by latency()
  // (out may equal paths). Returns the rows written.
  std::size_t process(const double* paths, std::size_t n, double* out);
  // Ends the record: writes the rows still held (at most latency()); returns how many.
  // reset() before the next record.
  std::size_t flush(double* out);
  std::size_t latency() const { return 2 * w_ - 1; }
  const SlipSummary& summary() const { return sum_; }

 private:
  std::size_t slot(std::size_t j) const { return j % cap_; }
  void locate(std::size_t j, Vec3& p);            // position and residual of sample j from the guess p
  // One Gauss-Newton step from p with H^+ of a linearisation within 5 mm, the residual r
  // projected by its P; false where that is not accurate enough (a long step, the bed).
  bool chord_step(const double* d, Vec3& p, double* r) const;
  double statistic(std::size_t c, double* delta, double* P) const;  // max_k |z_k(c)|; Delta and P out
  void linearise(const Vec3& p) const;            // P = I - H H^+ and H^+ at p, unless one is within 5 mm
  void finalise(std::size_t c);                   // decides on a slip at candidate c
  // The best two hypotheses (receiver k, sign s) for a step at c, windows of m samples:
  // distances of the step left [sigma of the m-sample difference].
  void hypotheses(std::size_t c, std::size_t m, const double* P, double& d1, int& k1, int& s1, double& d2, int& k2,
                  int& s2) const;
  void emit(std::size_t j, double* out);

  Geometry geom_;
  BedModel bed_;
  SlipDetectOptions opt_;
  Locator locator_;
  std::size_t r_ = 0, w_ = 0, cap_ = 0;
  double threshold_ = 0, sigma_delta_ = 0;
  // Ring buffers over the last cap_ samples: corrected paths, residuals, positions, z.
  std::vector<double> path_, res_, z_;
  std::vector<Vec3> pos_;
  std::vector<double> offset_;  // per receiver: the correction added to every new sample
  mutable std::vector<double> scratch_; // [R * R + R]
  std::vector<double> sums_;    // ring: per receiver, the residuals' sum over the samples before
  mutable std::vector<double> lin_P_, lin_pinv_;  // [R * R], [3 * R] (column-major), computed at lin_at_
  mutable Vec3 lin_at_ = Vec3::Zero();
  mutable bool have_lin_ = false, lin_full_rank_ = false;
  std::size_t next_ = 0;        // samples received
  std::size_t emitted_ = 0;     // samples written
  std::size_t last_slip_ = 0;   // candidates up to here are not compared with (NMS)
  bool any_slip_ = false;
  std::size_t quiet_until_ = 0; // after an uncorrected step: no decision up to here
  double res2_sum_ = 0;
  Vec3 start_ = Vec3::Zero();
  SlipSummary sum_;
};

// Batch: corrects paths [n * R] in place; equal to one process() and flush().
SlipSummary correct_slips(const Geometry& g, const BedModel& bed, const Vec3& start, double* paths, std::size_t n,
                          const SlipDetectOptions& opt);

}  // namespace radar
