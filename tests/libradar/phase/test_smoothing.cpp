#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "libradar/phase/smoothing.h"

using radar::SavitzkyGolay;

TEST_CASE("Smoothing: a parabola passes unchanged, ends included, and its slope is exact") {
  const std::size_t n = 3000;
  std::vector<double> y(n), out(n), slope(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = 0.3 - 2e-4 * i - 3e-8 * double(i) * i;
  SavitzkyGolay(200, 2).apply(y.data(), n, 1, out.data(), 1);
  SavitzkyGolay(200, 2, 1).apply(y.data(), n, 1, slope.data(), 1);
  for (std::size_t i = 0; i < n; ++i) {
    CHECK(out[i] == Approx(y[i]).margin(1e-12));  // degree-2 fit of a degree-2 curve: exact to rounding
    CHECK(slope[i] == Approx(-2e-4 - 6e-8 * double(i)).margin(1e-12));
  }
}

TEST_CASE("Smoothing: white noise falls as 1.5 / sqrt(window)") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 1);
  const std::size_t n = 200000, half = 200;
  std::vector<double> y(n), out(n);
  for (auto& v : y) v = noise(rng);
  SavitzkyGolay(half, 2).apply(y.data(), n, 1, out.data(), 1);
  double s2 = 0;
  for (std::size_t i = half; i < n - half; ++i) s2 += out[i] * out[i] / (n - 2 * half);
  // Centre weight of a quadratic SG: 3(3W^2 - 7) / (4W(W^2 - 4)) = 5.6e-3 for W = 401; 2e5
  // samples of a correlated series (~500 independent per W) estimate it to a few percent.
  CHECK(s2 == Approx(3.0 * (3.0 * 401 * 401 - 7) / (4.0 * 401 * (401.0 * 401 - 4))).epsilon(0.05));
}

TEST_CASE("Smoothing: strided data and a series shorter than the window") {
  std::vector<double> y = {1, 2, 3, 4, 5, 6}, out(6);
  SavitzkyGolay(10, 2).apply(y.data(), 3, 2, out.data(), 2);  // 1, 3, 5: a line
  CHECK(out[0] == Approx(1));
  CHECK(out[2] == Approx(3));
  CHECK(out[4] == Approx(5));
}

TEST_CASE("Smoothing: the decimating stream equals the batch filter at every D-th sample, whatever the blocks") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 1e-3);
  struct Filter {
    std::size_t half;
    int degree;
  };
  // (200, 2): the pipeline's; (37, 4) with D = 12: blocks offset from the stream's start;
  // (10, 2): a window the batch filter sums directly instead of by FFT; (60, 6): the highest
  // degree, the most moments per block.
  for (const Filter f : {Filter{200, 2}, Filter{37, 4}, Filter{10, 2}, Filter{60, 6}}) {
    for (std::size_t n : {5ul, 40ul, 401ul, 402ul, 5003ul}) {
      std::vector<double> y(n), batch(n);
      for (std::size_t i = 0; i < n; ++i) y[i] = 100.0 + 1e-3 * i - 2e-7 * double(i) * i + noise(rng);
      SavitzkyGolay(f.half, f.degree).apply(y.data(), n, 1, batch.data(), 1);
      // D = 1 and 7 sum the weights directly; 12 and 20 go by the blocks' moments.
      for (std::size_t dec : {1ul, 7ul, 12ul, 20ul}) {
        for (std::size_t block : {1ul, 97ul, 4096ul}) {
          radar::DecimatingSmoother ds(f.half, f.degree, dec, block);
          std::vector<double> out(n / dec + 4);
          std::size_t m = 0;
          for (std::size_t i = 0; i < n; i += block) m += ds.process(&y[i], std::min(block, n - i), 1, &out[m]);
          m += ds.finish(&out[m]);
          REQUIRE(m == (n + dec - 1) / dec);
          double worst = 0;
          for (std::size_t j = 0; j < m; ++j) worst = std::max(worst, std::abs(out[j] - batch[j * dec]));
          INFO("half " << f.half << " degree " << f.degree << " n " << n << " decimation " << dec << " block "
                       << block);
          // Same weights, summed directly or by moments instead of by FFT: equal to the
          // rounding, ~1e-16 of the 100-unit offset times the weights' absolute sum (~2),
          // amplified by the moments' basis conditioning (< 1e3 for degree 4).
          CHECK(worst < 1e-11);
          // Written in place (input, commit) and sharing the filter's weights: the same outputs, bit for bit.
          radar::DecimatingSmoother zc(SavitzkyGolay(f.half, f.degree), dec, block);
          std::vector<double> again(out.size());
          std::size_t m2 = 0;
          for (std::size_t i = 0; i < n; i += block) {
            const std::size_t count = std::min(block, n - i);
            std::copy(&y[i], &y[i] + count, zc.input(count));
            m2 += zc.commit(count, &again[m2]);
          }
          m2 += zc.finish(&again[m2]);
          CHECK(m2 == m);
          CHECK(again == out);
        }
      }
    }
  }
}
