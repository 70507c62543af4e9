#include <catch2/catch.hpp>

#include "libradar/iq/motion_trigger.h"
#include "tests/support.h"

using namespace radar;

namespace {

struct Signal {
  std::vector<double> volts;
  std::size_t receivers;
};

// `seconds` of the scene's I/Q, the sphere at position(t).
template <typename F>
Signal synthesise(const SimOptions& scene, double seconds, F position) {
  SignalSynth synth(scene);
  const std::size_t N = std::size_t(seconds * scene.sample_rate_hz), R = scene.geometry.rx.size();
  std::vector<Vec3> p(N);
  for (std::size_t n = 0; n < N; ++n) p[n] = position(n / scene.sample_rate_hz);
  Signal s{std::vector<double>(N * R * 2), R};
  synth.generate(p.data(), N, s.volts.data());
  return s;
}

std::vector<TriggerEvent> run(const Signal& s, double fs, std::size_t block, const MotionTriggerOptions& opt = {}) {
  MotionTrigger trig(opt, s.receivers, fs);
  std::vector<TriggerEvent> events;
  const std::size_t N = s.volts.size() / (s.receivers * 2);
  for (std::size_t first = 0; first < N; first += block)
    trig.process(&s.volts[first * s.receivers * 2], std::min(block, N - first), events);
  return events;
}

}  // namespace

TEST_CASE("MotionTrigger: a drop starts one event just after the release and ends it after the stop") {
  SimOptions scene = test::sample_scene(0.1, 4);
  scene.duration_s += 0.5;  // rest after the stop, for the event to end
  const MotionModel motion(scene);
  const Signal s = synthesise(scene, scene.duration_s, [&](double t) { return motion.at(t).position_m; });
  const double fs = scene.sample_rate_hz;
  const auto events = run(s, fs, 1000);
  REQUIRE(events.size() == 2);
  CHECK(events[0].kind == TriggerEvent::Kind::Start);
  // The first window whose mean moves by 8 sigma: at 33 dB and 200-sample means that is a
  // path rate of ~0.1 m/s, reached ~5 ms after the release; the fall itself lasts 143 ms.
  CHECK(events[0].index / fs > scene.release_time_s);
  CHECK(events[0].index / fs < scene.release_time_s + 0.02);
  CHECK(events[1].kind == TriggerEvent::Kind::Stop);
  // The sphere creeps to its stop (speed -> 0): the last window that moves by 8 sigma is
  // within the last few ms of the motion, never after it.
  CHECK(events[1].index / fs <= motion.stop_time_s() + 0.002);
  CHECK(events[1].index / fs > motion.contact_time_s());
}

TEST_CASE("MotionTrigger: any split into blocks gives the same events") {
  SimOptions scene = test::sample_scene(0.05, 5);
  scene.duration_s += 0.5;
  const MotionModel motion(scene);
  const Signal s = synthesise(scene, scene.duration_s, [&](double t) { return motion.at(t).position_m; });
  const auto a = run(s, scene.sample_rate_hz, 1), b = run(s, scene.sample_rate_hz, 4099);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i].index == b[i].index);
}

TEST_CASE("MotionTrigger: rest, noise and a step shorter than min_motion start nothing") {
  const SimOptions scene = test::sample_scene(0.1, 6);
  const Vec3 p0 = scene.scene.initial_position_m;
  // 5 s of rest, then the sphere put back 5 mm higher at once (as the simulated device does).
  const Signal s = synthesise(scene, 5.0, [&](double t) { return t < 2.5 ? p0 : Vec3(p0 + Vec3(0, 0, 0.005)); });
  CHECK(run(s, scene.sample_rate_hz, 2000).empty());
  MotionTriggerOptions eager;
  eager.min_motion_s = 0;  // a single moving window is an event: the step is one
  const auto events = run(s, scene.sample_rate_hz, 2000, eager);
  REQUIRE(events.size() == 2);
  CHECK(std::abs(events[0].index / scene.sample_rate_hz - 2.5) < 2e-3);
}

TEST_CASE("MotionTrigger: bad options name the field") {
  MotionTriggerOptions o;
  o.threshold_sigma = 1;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("trigger.threshold_sigma"));
  o = {};
  o.rest_s = 1e-5;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("trigger.rest_s"));
}
