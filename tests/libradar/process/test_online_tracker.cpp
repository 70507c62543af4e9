#include <catch2/catch.hpp>

#include <cmath>

#include "libradar/base/optics.h"
#include "libradar/process/online_recording.h"
#include "libradar/process/online_tracker.h"
#include "tests/support.h"

using namespace radar;

namespace {

// The bundled drop released later than the file's 40 ms: the trigger learns the noise for
// 50 ms and the tracker holds 200 ms of rest before the start; 0.15 s more of rest at the
// end (the drop ends after 50 ms of it).
SimOptions online_scene(double height_m, std::uint64_t seed) {
  SimOptions o = test::sample_scene(height_m, seed);
  o.release_time_s = 0.3;
  o.duration_s += 0.41;
  return o;
}

struct Stream {
  RecordingInfo info;
  std::vector<double> volts;
  std::size_t samples() const { return volts.size() / (2 * info.num_receivers()); }
};

struct Run {
  std::vector<OnlinePosition> positions;
  std::vector<OnlineDrop> drops;
  OnlineOutput last;
  std::vector<OnlineState> states;  // after each call
};

Run run(const Stream& s, std::size_t block, const OnlineTrackerOptions& opt = {}) {
  OnlineTracker tracker(opt, s.info);
  Run r;
  const std::size_t N = s.samples(), C = 2 * s.info.num_receivers();
  for (std::size_t first = 0; first < N; first += block) {
    tracker.process(&s.volts[first * C], std::min(block, N - first), r.last);
    r.positions.insert(r.positions.end(), r.last.positions.begin(), r.last.positions.end());
    for (auto& d : r.last.finished) r.drops.push_back(std::move(d));
    r.states.push_back(r.last.state);
  }
  return r;
}

// The same positions at the same indices, bit for bit (runs of as many positions).
bool same_positions(const Run& a, const Run& b) {
  bool same = true;
  for (std::size_t i = 0; i < a.positions.size(); ++i)
    same = same && a.positions[i].index == b.positions[i].index && a.positions[i].position_m == b.positions[i].position_m;
  return same;
}

// The recording's samples with the sphere at position(n).
template <typename F>
Stream synthesise(const SimOptions& o, std::size_t N, F position) {
  SignalSynth synth(o);
  Stream s{sim_recording_info(o), std::vector<double>(N * o.geometry.rx.size() * 2)};
  std::vector<Vec3> p(N);
  for (std::size_t n = 0; n < N; ++n) p[n] = position(n);
  synth.generate(p.data(), N, s.volts.data());
  return s;
}

}  // namespace

TEST_CASE("OnlineTracker: any split into blocks gives bit-identical output") {
  const SimOptions o = online_scene(0.2, 301);
  const Stream s = synthesise(o, std::size_t(o.duration_s * o.sample_rate_hz), [&, m = MotionModel(o)](std::size_t n) {
    return m.at(n / o.sample_rate_hz).position_m;
  });
  const Run whole = run(s, s.samples());
  REQUIRE(whole.drops.size() == 1);
  REQUIRE(whole.drops[0].tracked);
  REQUIRE(whole.positions.size() > 1000);
  for (std::size_t block : {1ul, 333ul, 4096ul}) {
    INFO("block " << block);
    const Run r = run(s, block);
    REQUIRE(r.positions.size() == whole.positions.size());
    CHECK(same_positions(r, whole));
    REQUIRE(r.drops.size() == 1);
    CHECK(r.drops[0].impact.speed_mps == whole.drops[0].impact.speed_mps);
    CHECK(r.drops[0].stop_index == whole.drops[0].stop_index);
  }
}

// First-order bound on the height difference between two IQ corrections of the same samples
// (a, b): per receiver the phase error of a misfit is at most |dg|/(2g) (gain), |dpsi| (skew)
// and (|dI0| + |dQ0|/g)/(A cos psi) (offsets); the path difference at most twice that (the
// rest reference carries one error, the moving sample another) times lambda / (2 pi), plus
// the two rest means' own noise (3 sigma each); the z-only solve's dz = h.dd / h.h, with
// h_k = dd_k/dz at the release point, is at most sum |h_k| max|dd| / h.h.
double height_difference_bound(const RecordingInfo& info, const std::vector<ReceiverCorrection>& a,
                               const std::vector<ReceiverCorrection>& b, double rest_noise_rad) {
  const std::size_t R = info.num_receivers();
  const double lambda = wavelength_m(info.carrier_frequency_hz, info.scene);
  const BedModel bed = BedModel::from_scene(info.scene);
  std::vector<double> up(R), down(R);
  const Vec3 p = info.scene.initial_position_m, dz(0, 0, 1e-4);
  model_paths(info.geometry, bed, p + dz, up.data());
  model_paths(info.geometry, bed, p - dz, down.data());
  double worst = 0, habs = 0, h2 = 0;
  for (std::size_t k = 0; k < R; ++k) {
    const double h = (up[k] - down[k]) / 2e-4;
    habs += std::abs(h), h2 += h * h;
    const double phase = std::abs(a[k].gain - b[k].gain) / (2 * b[k].gain) + std::abs(a[k].skew_rad - b[k].skew_rad) +
                         (std::abs(a[k].dc_i_v - b[k].dc_i_v) + std::abs(a[k].dc_q_v - b[k].dc_q_v) / b[k].gain) /
                             (b[k].amplitude_v * std::cos(b[k].skew_rad));
    worst = std::max(worst, lambda / (2 * M_PI) * (2 * phase + rest_noise_rad));
  }
  return worst * habs / h2;
}

TEST_CASE("OnlineTracker: a simulated drop follows the truth and radar process --mode fast") {
  const SimOptions o = online_scene(0.2, 302);
  test::TempDir tmp("radar-test-online");
  const std::string rec = tmp.file("drop.h5");
  simulate_to_file(o, rec, Provenance::current("test"), false);
  const OnlineRun online = track_recording_online(rec, OnlineTrackerOptions{});
  const ProcessResult fast = process_recording(rec, ProcessOptions::preset(ProcessOptions::Mode::Fast));
  RecordingReader rd(rec);
  const Truth truth = rd.read_truth();
  REQUIRE(online.drops.size() == 1);
  const OnlineDrop& d = online.drops[0];
  REQUIRE(d.tracked);
  // The same output grid (samples 0, D, 2D, ...) and the same samples, noise included: the
  // online position against the offline one at the same sample differs by the IQ fits only.
  const std::size_t D = std::size_t(std::llround(fast.trajectory.time_s[1] * o.sample_rate_hz));
  double max_dz = 0;
  std::size_t n = 0;
  for (const OnlinePosition& p : online.positions) {
    if (p.time_s < truth.release_time_s || p.time_s > truth.stop_time_s) continue;
    REQUIRE(p.index % D == 0);
    max_dz = std::max(max_dz, std::abs(p.position_m.z() - fast.trajectory.position_m[p.index / D].z()));
    ++n;
  }
  REQUIRE(n > 1000);  // the whole motion
  // The rest means: the online one over reference_s, the offline one over 80 % of the rest
  // before the detected start; per-sample phase noise 1 / sqrt(2 SNR).
  const double sigma_phi = 1 / std::sqrt(2 * std::pow(10, o.snr_db / 10)), fs = o.sample_rate_hz;
  const double rest_noise = 3 * sigma_phi * (1 / std::sqrt(OnlineTrackerOptions{}.reference_s * fs) +
                                             1 / std::sqrt(0.8 * o.release_time_s * fs));
  const double bound = height_difference_bound(rd.info(), d.iq, fast.iq, rest_noise);
  const double online_rmse = height_rmse_m(online.result.trajectory, truth), fast_rmse = height_rmse_m(fast.trajectory, truth);
  INFO("height RMSE online " << online_rmse << " m, fast " << fast_rmse << " m; max |online - fast| " << max_dz
       << " m, bound " << bound << " m; the online fit on " << d.iq[0].arc_turns << " turns");
  CHECK(max_dz < bound);
  CHECK(bound < 1e-4);  // not vacuous: the online constants within a few 1e-3 of the whole drop's (42 um measured)
  // Against the truth: the fast mode's error plus at most the difference between the two.
  CHECK(online_rmse < fast_rmse + bound);
  // The impact from the free fall's parabola: the fast mode's sigma is ~5e-6 m/s; the online
  // fit's periodic phase error, mostly averaged out over the fall's ~12 turns, adds its own
  // (2e-5 m/s measured): 2e-4 is ten times that.
  REQUIRE(d.impact.found);
  CHECK(d.impact.speed_mps == Approx(truth.impact_speed_mps).margin(2e-4));
  CHECK(d.impact.speed_mps == Approx(fast.impact.speed_mps).margin(2e-4));
}

// Two drops as the simulated device plays them: each drop plays the scene from its release,
// then the sphere is put back at once (a step the trigger ignores); the second drop 0.3 s
// after the lift. dc_jump [R][2] V, when given, is added to every sample from the lift on
// (the receivers' offsets drift between the drops).
struct TwoDrops {
  SimOptions o = online_scene(0.15, 303);
  MotionModel motion{o};
  double fs = o.sample_rate_hz;
  std::size_t play = std::size_t((o.duration_s - o.release_time_s) * fs);
  std::size_t first = std::size_t(o.release_time_s * fs), second = first + play + std::size_t(0.3 * fs);
  Stream stream(const std::vector<double>& dc_jump = {}) const {
    Stream s = synthesise(o, second + play, [&](std::size_t n) {
      for (std::size_t at : {first, second})
        if (n >= at && n < at + play) return motion.at(o.release_time_s + double(n - at) / fs).position_m;
      return o.scene.initial_position_m;
    });
    const std::size_t C = 2 * s.info.num_receivers();
    if (!dc_jump.empty())
      for (std::size_t n = first + play; n < s.samples(); ++n)
        for (std::size_t c = 0; c < C; ++c) s.volts[n * C + c] += dc_jump[c];
    return s;
  }
  // Per receiver, I and Q offsets that move its rest point by `fraction` of the radius of the
  // circle `iq`, along the rest point's direction (off the circle: a move along it is not
  // seen at the rest point).
  std::vector<double> off_circle(const std::vector<ReceiverCorrection>& iq, double fraction) const {
    const Stream s0 = stream();
    const std::size_t R = s0.info.num_receivers(), C = 2 * R;
    std::vector<double> d(C);
    for (std::size_t k = 0; k < R; ++k) {
      double mi = 0, mq = 0;
      for (std::size_t n = 0; n < first; ++n) mi += s0.volts[n * C + 2 * k], mq += s0.volts[n * C + 2 * k + 1];
      const double di = mi / double(first) - iq[k].dc_i_v, dq = mq / double(first) - iq[k].dc_q_v;
      const double norm = std::hypot(di, dq);
      d[2 * k] = fraction * iq[k].amplitude_v * di / norm, d[2 * k + 1] = fraction * iq[k].amplitude_v * dq / norm;
    }
    return d;
  }
  // The positions of drop 2 in the fall and the penetration (index in [second, second + play)):
  // the RMS of their height against the truth.
  double second_height_rmse(const Run& r) const {
    double e2 = 0;
    std::size_t n = 0;
    for (const OnlinePosition& p : r.positions)
      if (p.index >= second && p.index < second + play) {
        const double z = motion.at(o.release_time_s + double(p.index - second) / fs).position_m.z();
        e2 += (p.position_m.z() - z) * (p.position_m.z() - z), ++n;
      }
    REQUIRE(n > 1000);
    return std::sqrt(e2 / double(n));
  }
};

// From the tracker's output, run with blocks of `block`: `seen`, the samples from `at` until
// the end of the call that first reports drop `drop` started (the trigger's delay, to a
// block); `latency`, until the end of the call that gives the first position at or after `at`.
struct Latency {
  std::size_t seen = 0, latency = 0;
};
Latency latency_at(const Stream& s, std::size_t block, std::size_t at, std::uint64_t drop, const OnlineTrackerOptions& opt = {}) {
  OnlineTracker tracker(opt, s.info);
  OnlineOutput out;
  Latency l{s.samples(), s.samples()};
  const std::size_t N = s.samples(), C = 2 * s.info.num_receivers();
  for (std::size_t first = 0; first < N; first += block) {
    tracker.process(&s.volts[first * C], std::min(block, N - first), out);
    if (out.drops >= drop && l.seen == N) l.seen = std::size_t(out.samples - at);
    for (const OnlinePosition& p : out.positions)
      if (p.index >= at) return l.latency = std::size_t(out.samples - at), l;
  }
  return l;
}

TEST_CASE("OnlineTracker: two drops in one stream are both tracked") {
  const TwoDrops t;
  const Stream s = t.stream();
  const Run r = run(s, 2000);
  REQUIRE(r.drops.size() == 2);
  for (const OnlineDrop& d : r.drops) {
    INFO("drop " << d.number << ": " << d.message);
    CHECK(d.tracked);
    REQUIRE(d.impact.found);
    // The fast mode's impact speed error on this scene is ~1e-3 m/s (docs/benchmarks.md);
    // the online IQ fit on the fall's first ~0.5 turns adds its own (test above): 1 cm/s holds both.
    CHECK(d.impact.speed_mps == Approx(t.motion.impact_speed_mps()).margin(0.01));
  }
  CHECK(r.drops[0].iq_fit == "own");
  CHECK(r.drops[1].iq_fit == "previous drop's");
  CHECK(r.drops[1].start_index > r.drops[0].stop_index);
  CHECK(r.last.drops == 2);
  CHECK(r.last.state == OnlineState::Ended);
}

TEST_CASE("OnlineTracker: a second drop reuses the first drop's IQ fit and is located at once") {
  const TwoDrops t;
  const Stream s = t.stream();
  OnlineTrackerOptions own;
  own.reuse_fit = false;
  const Run reused = run(s, 2000), waited = run(s, 2000, own);
  REQUIRE(reused.drops.size() == 2);
  REQUIRE(waited.drops.size() == 2);
  CHECK(reused.drops[1].iq_fit == "previous drop's");
  CHECK(waited.drops[1].iq_fit == "own");
  // The same first drop either way; the second corrected by the first's constants.
  CHECK(reused.drops[0].impact.speed_mps == waited.drops[0].impact.speed_mps);
  CHECK(reused.drops[1].iq[0].dc_i_v == reused.drops[0].iq[0].dc_i_v);
  // Latency of the release's position: the trigger's delay (its min_motion_s, 20 ms, after
  // ~8 ms to see the fall at 33 dB) and the block, as the call that sees the start gives the
  // positions; with its own fit, the ~0.1 s of fall the arc's turn needs on top.
  const std::size_t ms = std::size_t(t.fs / 1000);
  for (std::size_t block : {200ul, 2000ul}) {
    const Latency l = latency_at(s, block, t.second, 2), own_l = latency_at(s, block, t.second, 2, own);
    INFO("block " << block << ": the start seen " << double(l.seen) / ms << " ms after the release, its position "
                  << double(l.latency) / ms << " ms after it, " << double(own_l.latency) / ms << " ms with its own fit");
    CHECK(l.latency == l.seen);             // in the call that sees the start: trigger delay + block
    CHECK(l.seen <= block + 30 * ms + ms);  // min_motion_s + ~8 ms + a window
    CHECK(own_l.latency > l.latency + 50 * ms);
  }
  // A shorter min_motion_s (a knock still lasts less) brings it under the 20 ms.
  OnlineTrackerOptions quick;
  quick.trigger.min_motion_s = 0.005;
  const Latency q = latency_at(s, 200, t.second, 2, quick);
  INFO("min_motion_s 5 ms, 1 ms blocks: the release's position " << double(q.latency) / ms << " ms after it");
  CHECK(q.latency == q.seen);
  CHECK(q.latency <= 20 * ms);
  // Heights: the first drop's constants on the second fall as good as its own fit (the same
  // hardware; both fitted on ~1 turn), within the impact's existing 1 cm/s.
  const double rmse = t.second_height_rmse(reused), rmse_own = t.second_height_rmse(waited);
  INFO("drop 2 height RMSE: reused " << rmse << " m, own " << rmse_own << " m");
  CHECK(rmse < 1e-4);
  CHECK(rmse < 2 * rmse_own + 1e-5);
  CHECK(reused.drops[1].impact.speed_mps == Approx(t.motion.impact_speed_mps()).margin(0.01));
  // Any split still gives the same output, bit for bit.
  for (std::size_t block : {1ul, 333ul, 4096ul}) {
    INFO("block " << block);
    const Run r = run(s, block);
    REQUIRE(r.positions.size() == reused.positions.size());
    CHECK(same_positions(r, reused));
  }
}

TEST_CASE("OnlineTracker: offsets that jump between drops refit the second drop and say so") {
  const TwoDrops t;
  const Run base = run(t.stream(), 2000);
  REQUIRE(base.drops.size() == 2);
  const Run r = run(t.stream(t.off_circle(base.drops[0].iq, 0.02)), 2000);
  REQUIRE(r.drops.size() == 2);
  CHECK(r.drops[0].iq_fit == "own");
  CHECK(r.drops[1].iq_fit == "own");
  CHECK(r.drops[1].tracked);
  CHECK_THAT(r.drops[1].message, Catch::Contains("previous drop's IQ fit not reused") &&
                                     Catch::Contains("off the previous corrected circle"));
  CHECK(r.drops[1].iq[0].dc_i_v != r.drops[0].iq[0].dc_i_v);
  CHECK(r.drops[1].impact.speed_mps == Approx(t.motion.impact_speed_mps()).margin(0.01));
  INFO("drop 2 height RMSE with its own fit " << t.second_height_rmse(r) << " m");
  CHECK(t.second_height_rmse(r) < 1e-4);
}

TEST_CASE("OnlineTracker: IQ corrections given from an earlier run locate the first drop at once") {
  const TwoDrops t;
  const Stream s = t.stream();
  const Run earlier = run(s, 2000);  // its first drop's own fit: the same hardware's constants
  REQUIRE(earlier.drops.size() == 2);
  OnlineTrackerOptions given;
  given.initial_iq = earlier.drops[0].iq;
  const Run r = run(s, 2000, given);
  REQUIRE(r.drops.size() == 2);
  CHECK(r.drops[0].iq_fit == "given");
  CHECK(r.drops[1].iq_fit == "given");  // a reused set stays what it was
  CHECK(r.drops[0].impact.speed_mps == Approx(t.motion.impact_speed_mps()).margin(0.01));
  // The first drop's release located in the call that sees the start, as a second drop's
  // (test above): under 20 ms with 1 ms blocks and min_motion_s 5 ms, ~0.1 s more without.
  const std::size_t ms = std::size_t(t.fs / 1000);
  given.trigger.min_motion_s = 0.005;
  OnlineTrackerOptions own = given;
  own.initial_iq.clear();
  const Latency l = latency_at(s, 200, t.first, 1, given), own_l = latency_at(s, 200, t.first, 1, own);
  INFO("the first release's position " << double(l.latency) / ms << " ms after it, " << double(own_l.latency) / ms
                                       << " ms with its own fit");
  CHECK(l.latency <= 20 * ms);
  CHECK(own_l.latency > l.latency + 50 * ms);
  // Offsets that moved since (2 % of the radius off the given circle): the drop fits its own.
  OnlineTrackerOptions moved;
  moved.initial_iq = earlier.drops[0].iq;
  const std::vector<double> shift = t.off_circle(moved.initial_iq, 0.02);
  for (std::size_t k = 0; k < moved.initial_iq.size(); ++k)
    moved.initial_iq[k].dc_i_v -= shift[2 * k], moved.initial_iq[k].dc_q_v -= shift[2 * k + 1];
  const Run m = run(s, 2000, moved);
  REQUIRE(m.drops.size() == 2);
  CHECK(m.drops[0].iq_fit == "own");
  CHECK_THAT(m.drops[0].message, Catch::Contains("the given IQ corrections not reused"));
  CHECK(m.drops[1].iq_fit == "previous drop's");
  // One set per receiver, or none.
  given.initial_iq.pop_back();
  CHECK_THROWS_WITH(OnlineTracker(given, s.info), Catch::Contains("initial_iq"));
}

TEST_CASE("OnlineTracker: at rest and at low SNR it gives no positions and says why") {
  SimOptions o = online_scene(0.2, 304);
  const double fs = o.sample_rate_hz;
  SECTION("at rest") {
    const Stream s = synthesise(o, std::size_t(0.5 * fs), [&](std::size_t) { return o.scene.initial_position_m; });
    const Run r = run(s, 2000);
    CHECK(r.positions.empty());
    CHECK(r.drops.empty());
    CHECK(r.states.front() == OnlineState::Learning);
    CHECK(r.last.state == OnlineState::AtRest);
    CHECK_THAT(r.last.message, Catch::Contains("at rest"));
    CHECK(r.last.receivers[0].level_v > 0);
    Stream bad = s;
    bad.volts[(1234 * 3 + 2) * 2 + 1] = NAN;
    CHECK_THROWS_WITH(run(bad, 2000), Catch::Contains("sample 1234 receiver 2") && Catch::Contains("not a finite number"));
  }
  SECTION("too low an SNR for the trigger") {
    o.snr_db = 3;  // the I/Q means of 1 ms windows move by less than 8 sigma even at the impact
    const MotionModel motion(o);
    const Stream s = synthesise(o, std::size_t(o.duration_s * fs), [&](std::size_t n) { return motion.at(n / fs).position_m; });
    const Run r = run(s, 2000);
    CHECK(r.positions.empty());
    CHECK(r.drops.empty());
    CHECK_THAT(r.last.message, Catch::Contains("nothing moves beyond the noise"));
  }
  SECTION("low SNR") {
    // The trigger sees the fall ~130 ms late; the rest before it holds still, its SNR too low.
    o.snr_db = 8;
    const MotionModel motion(o);
    const Stream s = synthesise(o, std::size_t(o.duration_s * fs), [&](std::size_t n) { return motion.at(n / fs).position_m; });
    const Run r = run(s, 2000);
    CHECK(r.positions.empty());
    REQUIRE(r.drops.size() == 1);
    CHECK_FALSE(r.drops[0].tracked);
    CHECK_THAT(r.drops[0].message, Catch::Contains("SNR"));
    CHECK_THAT(r.last.message, Catch::Contains("not tracked"));
  }
}

TEST_CASE("OnlineTracker: bad options and streams name the field") {
  auto message = [](auto change) {
    OnlineTrackerOptions o;
    change(o);
    return test::thrown_message<ConfigError>([&] { o.validate(); });
  };
  using O = OnlineTrackerOptions;
  CHECK_THAT(message([](O& o) { o.lead_s = 0; }), Catch::Contains("lead_s"));
  CHECK_THAT(message([](O& o) { o.reference_s = o.lead_s; }), Catch::Contains("reference_s"));
  CHECK_THAT(message([](O& o) { o.fit_after_s = -1; }), Catch::Contains("fit_after_s"));
  CHECK_THAT(message([](O& o) { o.fit_retry_s = 0; }), Catch::Contains("fit_retry_s"));
  CHECK_THAT(message([](O& o) { o.max_fit_wait_s = o.fit_after_s / 2; }), Catch::Contains("max_fit_wait_s"));
  CHECK_THAT(message([](O& o) { o.min_fit_turns = 0.1; }), Catch::Contains("min_fit_turns"));
  CHECK_THAT(message([](O& o) { o.min_snr_db = 100; }), Catch::Contains("min_snr_db"));
  CHECK_THAT(message([](O& o) { o.reuse_fit_sigmas = 0.5; }), Catch::Contains("reuse_fit_sigmas"));
  CHECK_THAT(message([](O& o) { o.speed_window_s = 0; }), Catch::Contains("speed_window_s"));
  CHECK_THAT(message([](O& o) { o.max_drop_s = 0; }), Catch::Contains("max_drop_s"));
  CHECK_THAT(message([](O& o) { o.trigger.window_s = 0; }), Catch::Contains("trigger.window_s"));
  CHECK_THAT(message([](O& o) { o.process.batch = true; }), Catch::Contains("process.batch"));
  CHECK_THAT(message([](O& o) { o.process.rts = true; }), Catch::Contains("process.rts"));
  CHECK_THAT(message([](O& o) { o.process.doppler = true; }), Catch::Contains("process.doppler"));
  CHECK_THAT(message([](O& o) { o.process.iq_decimation = 4; }), Catch::Contains("process.iq_decimation"));
  CHECK_THAT(message([](O& o) { o.process.block_s = 1; }), Catch::Contains("block_s"));
  const SimOptions scene = online_scene(0.1, 305);
  RecordingInfo two = sim_recording_info(scene);
  two.geometry.rx.resize(2);
  CHECK_THAT(test::thrown_message<ConfigError>([&] { OnlineTracker t({}, two); }), Catch::Contains("2 receiver"));
  OnlineTrackerOptions constants;
  constants.process.receiver_constants.resize(2);
  CHECK_THAT(test::thrown_message<ConfigError>([&] { OnlineTracker t(constants, sim_recording_info(scene)); }),
             Catch::Contains("receiver_constants"));
}
