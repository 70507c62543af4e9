#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/recording/non_finite.h"

using namespace radar;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kR = 3, kC = 2 * kR;

// A recording of n samples: receiver k's I and Q distinct smooth functions of n.
std::vector<double> signal(std::size_t n) {
  std::vector<double> v(n * kC);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < kC; ++c) v[i * kC + c] = std::sin(0.01 * double(i) + double(c));
  return v;
}

RawRead reader(const std::vector<double>& file) {
  return [&file](std::size_t first, std::size_t count, double* out) {
    std::copy_n(file.data() + first * kC, count * kC, out);
  };
}

// Bridges `file` read in reads of `chunk` samples, as RecordingReader does.
std::vector<double> bridged(const std::vector<double>& file, std::size_t chunk, std::size_t max_run,
                            std::set<BridgedRun>& runs) {
  const std::size_t n = file.size() / kC;
  std::vector<double> out(file.size());
  for (std::size_t first = 0; first < n; first += chunk) {
    const std::size_t count = std::min(chunk, n - first);
    std::copy_n(file.data() + first * kC, count * kC, out.data() + first * kC);
    bridge_non_finite(out.data() + first * kC, first, count, kR, n, max_run, reader(file), "f.h5", runs);
  }
  return out;
}
}  // namespace

TEST_CASE("Non-finite: a short run is the line between its neighbours, the other receivers untouched") {
  std::vector<double> file = signal(100);
  const std::vector<double> clean = file;
  for (std::size_t n = 40; n < 44; ++n) file[n * kC + 2] = kNaN;  // receiver 1's I, samples 40-43
  file[43 * kC + 3] = std::numeric_limits<double>::infinity();
  std::set<BridgedRun> runs;
  const std::vector<double> out = bridged(file, 100, 64, runs);
  REQUIRE(runs.size() == 1);
  CHECK(runs.begin()->first == 40);
  CHECK(runs.begin()->count == 4);
  CHECK(runs.begin()->receiver == 1);
  for (std::size_t n = 40; n < 44; ++n)
    for (std::size_t c = 2; c < 4; ++c) {
      const double w = double(n - 39) / 5.0;
      CHECK(out[n * kC + c] == Approx(clean[39 * kC + c] + w * (clean[44 * kC + c] - clean[39 * kC + c])).epsilon(1e-14));
    }
  for (std::size_t i = 0; i < out.size(); ++i)
    if (i % kC < 2 || i % kC >= 4 || i / kC < 40 || i / kC >= 44) CHECK(out[i] == clean[i]);
}

TEST_CASE("Non-finite: the bridged samples do not depend on how the recording is cut into reads") {
  std::mt19937 rng(7);
  std::vector<double> file = signal(1000);
  // Runs of 1-20 samples at random places, across read boundaries too, and at both ends.
  for (int r = 0; r < 25; ++r) {
    const std::size_t at = rng() % 980, len = 1 + rng() % 20, c = rng() % kC;
    for (std::size_t n = at; n < at + len; ++n) file[n * kC + c] = kNaN;
  }
  for (std::size_t n = 0; n < 5; ++n) file[n * kC] = kNaN;
  for (std::size_t n = 995; n < 1000; ++n) file[n * kC + 5] = kNaN;
  std::set<BridgedRun> whole_runs;
  const std::vector<double> whole = bridged(file, 1000, 64, whole_runs);
  for (double x : whole) REQUIRE(std::isfinite(x));
  for (std::size_t chunk : {1, 7, 16, 333}) {
    std::set<BridgedRun> runs;
    CHECK(bridged(file, chunk, 64, runs) == whole);  // bit for bit
    CHECK(runs.size() == whole_runs.size());
  }
}

TEST_CASE("Non-finite: runs at the recording's ends take the one neighbour's value") {
  std::vector<double> file = signal(50);
  const std::vector<double> clean = file;
  file[0] = file[kC] = kNaN;               // receiver 0, samples 0-1
  file[49 * kC + 4] = kNaN;                // receiver 2, the last sample
  std::set<BridgedRun> runs;
  const std::vector<double> out = bridged(file, 50, 64, runs);
  CHECK(out[0] == clean[2 * kC]);
  CHECK(out[kC + 1] == clean[2 * kC + 1]);
  CHECK(out[49 * kC + 4] == clean[48 * kC + 4]);
  CHECK(runs.size() == 2);
}

TEST_CASE("Non-finite: a run longer than the limit, any run with limit 0, a receiver without a finite sample are DataErrors") {
  std::vector<double> file = signal(200);
  for (std::size_t n = 100; n < 165; ++n) file[n * kC + 4] = kNaN;  // 65 samples of receiver 2
  std::set<BridgedRun> runs;
  CHECK_THROWS_AS(bridged(file, 200, 64, runs), DataError);
  CHECK_THROWS_WITH(bridged(file, 30, 64, runs),
                    Catch::Contains("f.h5") && Catch::Contains("/iq sample 100 receiver 2: not a finite number (a run "
                                                               "of more than max_bridged_samples = 64)"));
  CHECK_NOTHROW(bridged(file, 30, 65, runs));
  std::vector<double> one = signal(10);
  one[3 * kC] = kNaN;
  CHECK_THROWS_WITH(bridged(one, 10, 0, runs), Catch::Contains("/iq sample 3 receiver 0: not a finite number") &&
                                                   !Catch::Contains("run of"));
  std::vector<double> dead = signal(10);
  for (std::size_t n = 0; n < 10; ++n) dead[n * kC + 1] = kNaN;
  CHECK_THROWS_WITH(bridged(dead, 10, 64, runs), Catch::Contains("receiver 0: no finite sample"));
}

TEST_CASE("Non-finite: the report counts runs and samples and names the longest") {
  const std::set<BridgedRun> runs = {{100, 3, 0}, {2000, 10, 1}, {5000, 1, 2}};
  CHECK(describe_bridged(runs, 200e3) ==
        "3 runs of non-finite samples (14 samples, the longest 10 = 0.05 ms at sample 2000 of receiver 1) bridged by "
        "linear interpolation in I/Q");
  CHECK(describe_bridged({}, 200e3).empty());
}
