#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "libradar/base/unwrap.h"

using radar::CycleCounter;

TEST_CASE("Unwrap: a fresh counter takes the first phase as it is, +-pi included") {
  for (double w : {M_PI, -M_PI, 3.0, -3.0, 0.0}) {
    CycleCounter c;
    CHECK(c.next(w) == w);  // |w| <= pi is no step from the counter's 0: no turn counted
    CHECK(c.cycles == 0);
  }
}

TEST_CASE("Unwrap: steps below pi in magnitude unwrap, larger ones alias to the other sense") {
  // The conjugate-product limit of DESIGN.md §3, both senses; 1.01 pi per sample looks like
  // -0.99 pi.
  for (double step : {0.99 * M_PI, -0.99 * M_PI, 1.01 * M_PI}) {
    CycleCounter c;
    const double first = c.next(0.0);
    double last = first;
    for (int i = 1; i < 1000; ++i) last = c.next(std::remainder(step * i, 2 * M_PI));
    const double seen = step > M_PI ? step - 2 * M_PI : step;
    // Each wrapped input is step i rounded once (~1e-13 rad at i ~ 1000): the span is exact to that.
    CHECK(last - first == Approx(seen * 999).margin(1e-9));
  }
}

TEST_CASE("Unwrap: 2 pi k + w stays exact where the fits' running sum of 2 pi steps drifts") {
  // 200 turns upwards. CycleCounter::next forms 2 pi k + w from the integer count each time;
  // SummedTurns (the fits' form) adds 2 pi per turn, which first differs from 2 pi k past 11
  // turns. Both count the same turns.
  CycleCounter c;
  radar::SummedTurns s;
  double running = 0;  // a running offset of 2 pi steps, written out
  int drifted = 0;
  for (int turn = 0; turn < 200; ++turn)
    for (double w : {-3.0, -1.0, 1.0, 3.0}) {
      if (w == -3.0 && turn > 0) running += 2 * M_PI;
      CHECK(c.next(w) == CycleCounter::kTwoPi * double(turn) + w);
      CHECK(s.next(w) == w + running);
      CHECK(c.cycles == turn);
      CHECK(s.counter.cycles == turn);
      drifted += running != CycleCounter::kTwoPi * double(turn);
    }
  CHECK(drifted > 0);  // the drift the counter avoids is real (no test of what cannot happen)
}

TEST_CASE("Unwrap: the block form equals the sample form, in any split, in place too") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.8);
  std::vector<double> w(5000);
  double phase = 0;
  for (double& v : w) phase += 0.7 + noise(rng), v = std::remainder(phase, 2 * M_PI);
  std::vector<double> one(w.size()), blocks(w.size()), inplace = w;
  CycleCounter a, b, c;
  for (std::size_t n = 0; n < w.size(); ++n) one[n] = a.next(w[n]);
  for (std::size_t first = 0; first < w.size(); first += 333)
    b.unwrap(&w[first], std::min<std::size_t>(333, w.size() - first), &blocks[first]);
  c.unwrap(inplace.data(), inplace.size(), inplace.data());
  CHECK(blocks == one);  // the same arithmetic per sample: bit-identical
  CHECK(inplace == one);
  CHECK(b.cycles == a.cycles);
  CHECK(a.cycles != 0);
}
