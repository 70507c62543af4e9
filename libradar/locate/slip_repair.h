#pragma once
// Cycle slips of a vertical fall, with any number of receivers from 3 (issue 19; DESIGN.md §3).
// A slip is a jump of one wavelength of path in one receiver (the unwrapping lost or gained a
// turn: low SNR, a fast passage). In a vertical fall every receiver's path is a function of
// the one height, so each receiver is predicted by the others: z located from the receivers
// but k (z alone needs one), then e_k = d_k - d_k(z_-k). Without a slip e_k is noise and the
// model's misfit (micrometres); a slip of s turns in k steps e_k by s lambda within the
// smoothing's span. A slip in another receiver j moves z_-k, and e_k by a fraction of lambda
// that is no integer, so the receiver whose e steps by whole turns is the one that slipped.
// Repaired: its path less s lambda from the step on; the samples inside the step (the
// smoothing mixed both sides) take its prediction from the others, and are counted as spoiled.
// A step that is no whole number of turns, or slower than the smoothing, is no slip: it is
// reported, not repaired (a lateral motion, an echo...).
#include <cstddef>
#include <string>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/base/scene.h"
#include "libradar/locate/locate.h"

namespace radar {

struct SlipRepairOptions {
  double wavelength_m = 0.0299792458;  // one turn of path, (0, 1] m
  // A step counts as whole turns when e_k is within this many wavelengths of an integer on both
  // sides of it: (0, 0.25]. The smoothed paths' noise is at most tens of micrometres at 10 dB,
  // 1e-3 lambda: 0.15 lambda leaves two orders of margin, and half-turn steps (another
  // receiver's slip seen through z_-k, with three alike receivers) are refused.
  double integer_tolerance = 0.15;
  std::size_t max_step_samples = 8;  // the longest step (output samples): the smoothing's span, >= 1
  void validate() const;             // ConfigError naming the field
};

struct SlipRepairResult {
  std::size_t repaired = 0;          // slips undone
  std::size_t spoiled_samples = 0;   // samples inside the repaired steps, predicted from the others
  std::vector<std::string> notes;    // one per slip repaired, and per step left ("receiver 1: ...")
  bool unrepaired = false;           // a step of at least a quarter turn that is no slip was left
};

// paths: [M * R] absolute paths of the output samples at times time_s [M], corrected in place;
// start: the release point (x, y held there). R >= 3; fewer: nothing is done.
SlipRepairResult repair_vertical_slips(const Geometry& g, const BedModel& bed, const LocateOptions& locate,
                                       const Vec3& start, const double* time_s, std::size_t M, double* paths,
                                       const SlipRepairOptions& opt);

}  // namespace radar
