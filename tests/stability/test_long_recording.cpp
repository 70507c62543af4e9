// A recording of 10^8 samples through the streaming kernels of pass 2 (phase tracking, both
// methods, and the decimating smoother): no drift, memory bounded by the block, not the run.
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "libradar/phase/phase_tracker.h"
#include "libradar/phase/smoothing.h"
#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "tests/support.h"

using namespace radar;

namespace {

double resident_mb() {
  std::ifstream in("/proc/self/statm");
  double pages = 0, rss = 0;
  in >> pages >> rss;
  return rss * 4096.0 / 1048576.0;
}

}  // namespace

TEST_CASE("Stability: a recording of 10^8 samples does not drift and runs in bounded memory") {
  // The phase advances by 2 pi k / M per sample (k changing every 10^7 samples, both signs):
  // its exact value is an integer count, and the samples come from a table, so the truth
  // carries no rounding at all. Rates up to 0.057 rad per sample, 5e6 rad in total.
  constexpr std::int64_t M = 4096;
  std::vector<std::complex<double>> table(M);
  for (std::int64_t i = 0; i < M; ++i) table[i] = std::polar(1.0, 2 * M_PI * double(i) / double(M));
  const std::int64_t rates[] = {37, 29, -23, 37, 11, -37, 31, 17, 5, 33};
  const std::size_t N = 100'000'000, B = 16384, segment = N / 10, D = 20, half = 200;
  for (const auto method : {PhaseOptions::Method::Atan2, PhaseOptions::Method::Increments}) {
    PhaseOptions po;
    po.method = method;
    po.arctan = PhaseOptions::Arctan::Polynomial;
    PhaseTracker tracker(po);
    DecimatingSmoother smoother(half, 2, D, B);
    std::vector<std::complex<double>> z(B);
    std::vector<double> phase(B), out(B / D + 2);
    const double rss0 = resident_mb();
    std::int64_t count = 0;  // exact phase in units of 2 pi / M
    double worst = 0, worst_smoothed = 0;
    std::size_t next_out = 0;
    for (std::size_t first = 0; first < N; first += B) {
      const std::size_t n = std::min(B, N - first);
      std::int64_t c = count;
      for (std::size_t i = 0; i < n; ++i) {
        z[i] = table[((c % M) + M) % M];
        c += rates[(first + i) / segment];
      }
      tracker.process(z.data(), n, 1, phase.data(), 1);
      // The exact unwrapped phase of the block's last sample.
      const double exact_last = 2 * M_PI * double(c - rates[(first + n - 1) / segment]) / double(M);
      worst = std::max(worst, std::abs(phase[n - 1] - exact_last));
      const std::size_t m = smoother.process(phase.data(), n, 1, out.data());
      for (std::size_t j = 0; j < m; ++j, next_out += D) {
        const std::size_t s = next_out, seg = s / segment;
        if (s % segment < half + 1 || s % segment + half + 1 > segment) continue;  // a rate change in the window
        // Inside a segment the phase is a line: the degree-2 fit returns it exactly.
        std::int64_t e = 0;
        for (std::size_t q = 0; q < seg; ++q) e += rates[q] * std::int64_t(segment);
        e += rates[seg] * std::int64_t(s % segment);
        worst_smoothed = std::max(worst_smoothed, std::abs(out[j] - 2 * M_PI * double(e) / double(M)));
      }
      count = c;
    }
    INFO((method == PhaseOptions::Method::Atan2 ? "atan2" : "increments"));
    // Rounding of a 5e6 rad phase (1e-9 rad) plus, for increments, at most anchor_interval *
    // kIncrementMaxError = 1e-5 rad between anchors; atan2 re-forms every sample from the
    // integer cycle count, so nothing accumulates in either.
    CHECK(worst < (method == PhaseOptions::Method::Atan2 ? 1e-8 : 2e-5));
    CHECK(worst_smoothed < (method == PhaseOptions::Method::Atan2 ? 1e-7 : 2e-5));
    // Nothing grows with the run: the block buffers only (a few MB of slack for the allocator).
    CHECK(resident_mb() - rss0 < 8);
  }
}

TEST_CASE("Stability: a 10^8-sample recording through the whole pipeline, from the file, in bounded memory") {
  // 500 s at 200 kHz (1.2 GB of int16), the drop 400 s in, 100 s of rest after it: pass 1 scans the rest in coarse
  // blocks and reads fine ones around the motion only; pass 2 streams.
  test::TempDir tmp("radar-test-long");
  SimOptions o = test::sample_scene(0.1, 17);
  o.sample_type = SampleType::Int16;
  o.release_time_s = 400.0, o.duration_s = 500.0;
  o.truth_decimation = 200;  // 1 kHz truth
  const std::string rec = tmp.file("long.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  ProcessOptions po;
  po.output_decimation = 2000;  // 100 Hz: the output is what grows with the recording (80 B a sample)
  po.num_threads = 1;
  reset_peak_memory();
  const double rss0 = resident_mb();
  const ProcessResult r = process_recording(rec, po);
  const double grew = peak_memory_mb() - rss0;
  const Truth truth = RecordingReader(rec).read_truth();
  REQUIRE(r.trajectory.size() == 100'000'000 / 2000 + (100'000'000 % 2000 ? 1 : 0));
  CHECK(r.motion.start_time_s == Approx(400.0).margin(0.01));
  // The 100 Hz output gives the fall ~14 points: the fit's sigma is ~1e-4 m/s.
  CHECK(std::abs(r.impact.speed_mps - truth.impact_speed_mps) < 5 * r.impact.speed_sigma_mps + 1e-4);
  // 400 s of rest: the phase reference and the unwrapping carry no drift into the drop.
  // Compared at the output samples themselves (every 10th truth sample): interpolating 10 ms
  // apart would add a dt^2 / 8 of the bed's deceleration, millimetres.
  double s2 = 0;
  std::size_t n = 0;
  for (std::size_t j = 0; j < r.trajectory.size(); ++j) {
    const double t = r.trajectory.time_s[j];
    if (t < r.motion.start_time_s || t > r.motion.stop_time_s) continue;
    const std::size_t i = std::size_t(std::lround(t * 1000.0));
    REQUIRE(std::abs(truth.time_s[i] - t) < 1e-9);
    s2 += std::pow(r.trajectory.position_m[j].z() - truth.position_m[i].z(), 2), ++n;
  }
  REQUIRE(n > 20);
  CHECK(std::sqrt(s2 / double(n)) < 5e-5);  // the nominal drop's 5-20 um, with margin
  const Vec3 end = r.trajectory.position_m.back();
  CHECK(std::abs(end.z() - truth.position_m.back().z()) < 5e-5);
  INFO("peak memory grew by " << grew << " MB");
  // Bounded: coarse block means (10^8 / 200 x 48 B = 24 MB), the fine ones around the motion
  // (~2 MB), the read block (0.8 MB) and the output (4 MB), against a 1.2 GB recording.
  CHECK(grew < 80);
}
