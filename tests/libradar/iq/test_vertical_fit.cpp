// The joint vertical fit's uncertainties against the scatter of its estimates over seeds.
#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/process/pipeline.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/simulator.h"
#include "tests/support.h"

using namespace radar;

TEST_CASE("Vertical fit: the IQ constants' sigmas match their scatter over seeds") {
  // Accurate mode refines every receiver's constants in the joint vertical fit. At 20 dB the
  // noise, not the model, dominates their errors, so each (error / sigma)^2 has mean 1. Over
  // 16 seeds and 3 independent receivers (48 draws per parameter at least; the four
  // parameters of one receiver are correlated) the mean of chi-square 1 has a standard
  // deviation of at most sqrt(2 / 48) = 0.2: [0.4, 2] is 3 of them below and 5 above (where
  // what the model leaves would add).
  const ProcessOptions accurate = ProcessOptions::preset(ProcessOptions::Mode::Accurate);
  test::TempDir tmp("radar-test-vertical-fit");
  double z2 = 0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 16; ++seed) {
    SimOptions o = test::sample_scene(0.2, 300 + seed);
    o.snr_db = 20;
    o.truth_decimation = 100;
    const std::string rec = tmp.file("run.h5");
    simulate_to_file(o, rec, Provenance::current("test"), true);
    const ProcessResult r = process_recording(rec, accurate);
    REQUIRE(r.iq.size() == o.receivers.size());
    for (std::size_t k = 0; k < r.iq.size(); ++k) {
      const ReceiverCorrection& q = r.iq[k];
      const SimReceiver& t = o.receivers[k];
      INFO("seed " << seed << " receiver " << k << " " << q.method);
      REQUIRE(q.gain_sigma > 0);
      const double e[4][2] = {{q.gain - t.gain, q.gain_sigma},
                              {q.skew_rad - t.skew_deg * M_PI / 180, q.skew_sigma_rad},
                              {q.dc_i_v - t.dc_i * o.amplitude_v, q.dc_i_sigma_v},
                              {q.dc_q_v - t.dc_q * o.amplitude_v, q.dc_q_sigma_v}};
      for (const auto& x : e) z2 += std::pow(x[0] / x[1], 2), ++n;
    }
  }
  const double mean = z2 / n;
  INFO("mean (error / sigma)^2 = " << mean);
  CHECK(mean > 0.4);
  CHECK(mean < 2.0);
}

TEST_CASE("Vertical fit: a fit stopped by its iteration limit says so, a converged one does not") {
  // Released at the surface into a stiff bed the arcs are short (0.1-0.3 turns, the bench's
  // short-arc scene) and the joint fit crawls
  // along the valley of circles that fit an arc: 5 iterations cannot converge; the nominal
  // drop's several turns converge in a handful.
  test::TempDir tmp("radar-test-vertical-fit");
  auto warnings = [&](double height_m, int max_iterations) {
    SimOptions o = test::sample_scene(height_m, 7);
    o.kappa_n_per_m = 20;
    o.truth_decimation = 100;
    const std::string rec = tmp.file("run.h5");
    simulate_to_file(o, rec, Provenance::current("test"), true);
    ProcessOptions po = ProcessOptions::preset(ProcessOptions::Mode::Accurate);
    po.vertical.max_iterations = max_iterations;
    int n = 0;
    for (const std::string& d : process_recording(rec, po).diagnostics)
      n += d.find("stopped at vertical.max_iterations = " + std::to_string(max_iterations)) != std::string::npos;
    return n;
  };
  CHECK(warnings(0.0, 5) == 1);
  CHECK(warnings(0.2, 100) == 0);
}
