#pragma once
// Phase unwrapping by an integer cycle counter, the wrapped phase kept apart (DESIGN.md §3).
// One implementation of the turns between successive wrapped phases, for every place that
// unwraps them: the phase tracker's Atan2 rung (after its vectorised arctangent), the ellipse
// fit's arc (arc_turns) and the joint vertical fit's start. (The tracker's Increments rung
// sums conjugate-product increments instead and reconciles its count only at anchors: see
// phase_tracker.cpp.)
//
// Two forms of the unwrapped phase from the same count:
//   CycleCounter::next   2 pi k + w, formed per sample from the integer count k and the wrapped
//                        phase w: rounding does not accumulate over long recordings;
//   SummedTurns::next    w plus a running sum of the counter's 2 pi steps: the fits' form,
//                        which drifts by ulps once an arc passes about 11 turns (a sum of 2 pi
//                        steps first differs from 2 pi k there).
// The fits keep the second because their outputs depend on those bits: the bench's h30cm
// scene reaches 14 turns, and 2 pi k + w changes its IQ gains in the last bits. Moving them
// to CycleCounter::next is a change of outputs, for a digest update of its own.
//
// Header only: the tracker's loop over a block must inline to the compare-and-add it was.
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace radar {

// Whole turns to add to the count between successive wrapped phases prev and w, both in
// [-pi, pi]: +1 where the phase fell by more than pi (it passed +pi going up and wrapped), -1
// where it rose by more than pi, else 0 (a NaN: 0). So a true step below pi in magnitude is
// unwrapped right: the conjugate-product limit of DESIGN.md §3. Branch-free.
inline std::int64_t cycle_step(double prev, double w) {
  const double d = w - prev;
  return std::int64_t(d < -M_PI) - std::int64_t(d > M_PI);
}

// The count and the last wrapped phase. A fresh counter takes its first phase as it is:
// |w| <= pi is no step from 0.
struct CycleCounter {
  static constexpr double kTwoPi = 2.0 * M_PI;
  std::int64_t cycles = 0;  // whole turns counted so far
  double wrapped = 0.0;     // the last wrapped phase given [rad]

  // Counts the turn from the last wrapped phase to w in [-pi, pi]; returns it (-1, 0 or +1).
  std::int64_t count(double w) {
    const std::int64_t step = cycle_step(wrapped, w);
    cycles += step;
    wrapped = w;
    return step;
  }

  // The unwrapped phase [rad] of the next wrapped phase w: 2 pi k + w.
  double next(double w) {
    count(w);
    return kTwoPi * double(cycles) + w;
  }

  // out[n] = next(w[n]), n < count (out may be w): the count and the last phase held in
  // locals, so that the loop keeps them in registers.
  void unwrap(const double* w, std::size_t count, double* out) {
    std::int64_t k = cycles;
    double prev = wrapped;
    for (std::size_t n = 0; n < count; ++n) {
      const double wn = w[n];
      k += cycle_step(prev, wn);
      prev = wn;
      out[n] = kTwoPi * double(k) + wn;
    }
    cycles = k;
    wrapped = prev;
  }
};

// The fits' form (see above): the counter's turns summed, 2 pi at a time, into a running
// offset; the unwrapped phase is w + offset.
struct SummedTurns {
  CycleCounter counter;
  double offset = 0.0;  // [rad]
  double next(double w) {
    offset += CycleCounter::kTwoPi * double(counter.count(w));
    return w + offset;
  }
};

}  // namespace radar
