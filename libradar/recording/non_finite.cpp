#include "libradar/recording/non_finite.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "libradar/base/errors.h"

namespace radar {
namespace {

bool finite_pair(const double* v) { return std::isfinite(v[0]) && std::isfinite(v[1]); }

}  // namespace

void bridge_non_finite(double* buf, std::size_t first, std::size_t count, std::size_t R, std::size_t N,
                       std::size_t max_run, const RawRead& raw, const std::string& path, std::set<BridgedRun>& runs) {
  const std::size_t C = 2 * R;
  std::vector<double> side;  // samples read around a run that reaches beyond buf
  // Receiver k's (I, Q) at sample n, from buf or the file; false if not finite or outside.
  auto at = [&](std::size_t n, std::size_t k, double* iq) {
    if (n >= first && n < first + count) {
      std::copy_n(buf + (n - first) * C + 2 * k, 2, iq);
    } else {
      side.resize(C);
      raw(n, 1, side.data());
      std::copy_n(side.data() + 2 * k, 2, iq);
    }
    return finite_pair(iq);
  };
  for (std::size_t k = 0; k < R; ++k) {
    for (std::size_t i = 0; i < count; ++i) {
      if (finite_pair(buf + i * C + 2 * k)) continue;
      // The run's whole extent in the file, looked for at most max_run + 1 samples either way.
      double left[2], right[2], v[2];
      std::size_t a = first + i, b = first + i + 1;
      bool has_left = false, has_right = false;
      while (a > 0 && first + i - a <= max_run && !(has_left = at(a - 1, k, left))) --a;
      while (b < N && b - a <= max_run && !(has_right = at(b, k, right))) ++b;
      const std::size_t run = b - a;
      if (run > max_run || (!has_left && a > 0) || (!has_right && b < N))
        throw DataError(path, fmt::format("/iq sample {} receiver {}: not a finite number{}", a, k,
                                          max_run == 0 ? std::string()
                                                       : fmt::format(" (a run of more than max_bridged_samples = {})", max_run)));
      if (!has_left && !has_right)
        throw DataError(path, fmt::format("/iq receiver {}: no finite sample", k));
      if (!has_left) std::copy_n(right, 2, left);
      if (!has_right) std::copy_n(left, 2, right);
      for (std::size_t n = std::max(a, first); n < std::min(b, first + count); ++n) {
        const double w = double(n - a + 1) / double(run + 1);
        for (int c = 0; c < 2; ++c) v[c] = left[c] + w * (right[c] - left[c]);
        std::copy_n(v, 2, buf + (n - first) * C + 2 * k);
      }
      runs.insert({a, run, k});
      i = b - first - 1;  // continue after the run (b may lie beyond buf: the loop then ends)
    }
  }
}

std::string describe_bridged(const std::set<BridgedRun>& runs, double sample_rate_hz) {
  std::size_t total = 0;
  const BridgedRun* longest = nullptr;
  for (const auto& r : runs) {
    total += r.count;
    if (!longest || r.count > longest->count) longest = &r;
  }
  if (!longest) return {};
  return fmt::format("{} run{} of non-finite samples ({} sample{}, the longest {} = {:.3g} ms at sample {} of receiver "
                     "{}) bridged by linear interpolation in I/Q",
                     runs.size(), runs.size() == 1 ? "" : "s", total, total == 1 ? "" : "s", longest->count,
                     1e3 * double(longest->count) / sample_rate_hz, longest->first, longest->receiver);
}

}  // namespace radar
