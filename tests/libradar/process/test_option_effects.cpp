// Every option of `radar process` does what it says (issue 19, item 9): each entry of
// process_option_table(), set to a non-default valid value, run through the pipeline on a
// small simulated recording of the bundled rig (0.15 s at 200 kHz), against the same run
// without it. The rows below are the table: option -> what changes -> how it is checked.
// Where an option has no effect (in a mode, or on data that do not need it) it is refused
// there, or the row asserts the mootness docs/processing.md ("What each option changes")
// documents.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "libradar/process/option_table.h"
#include "libradar/process/pipeline.h"
#include "tests/support.h"

using namespace radar;

namespace {

using Given = std::vector<std::pair<std::string, std::string>>;

enum class Rec {
  Drop,        // 2 cm fall, 0.15 s
  LongRest,    // the same fall after 0.2 s of rest: pass 1's coarse scan trims the rest
  NonFinite,   // Drop with a run of 100 NaN samples in receiver 0
  Clipped,     // int16, full scale 0.7 V: one receiver clips in 11 % of the motion's blocks
  LowSnr,      // 6 dB, calibrated receivers: plain unwrapping slips
  Calibrated,  // Drop whose scene declares the receivers' true constants
  DriftingDc,  // the bundled 0.2 m drop (0.3 s) whose offsets drift by 10 % of the amplitude
  Carrier,     // Drop for 0.3 s (0.17 s of rest after the stop) while the carrier drifts by 100 ppm/s
};

SimOptions drop_sim(std::uint64_t seed = 11) {
  SimOptions o = test::bundled_sim();
  o.scene.initial_position_m.z() = o.scene.contact_z_m() + 0.02;
  o.seed = seed;
  o.duration_s = 0.15;
  return o;
}

std::vector<std::optional<ReceiverConstants>> true_constants(const SimOptions& o) {
  std::vector<std::optional<ReceiverConstants>> c;
  for (const auto& r : o.receivers) c.push_back(ReceiverConstants{r.gain, r.skew_deg * M_PI / 180});
  return c;
}

// `src` copied to `dst` with samples [first, first + count) of receiver 0's I made NaN.
void with_nan_run(const std::string& src, const std::string& dst, std::size_t first, std::size_t count) {
  RecordingReader rd(src);
  const RecordingInfo info = rd.info();
  const std::size_t n = info.num_samples, w = 2 * info.num_receivers();
  std::vector<double> v(n * w);
  rd.read(0, n, v.data());
  for (std::size_t i = first; i < first + count; ++i) v[i * w] = std::numeric_limits<double>::quiet_NaN();
  RecordingWriter out(dst, info, Provenance::current("test"));
  out.append(v.data(), n);
  out.commit();
}

struct Recordings {
  test::TempDir tmp{"radar-test-options"};
  std::map<Rec, std::string> path;
  std::map<Rec, double> truth_mps;  // the simulated impact speed
  std::string constants = tmp.file("constants.json"), geometry = tmp.file("geometry.json");
  Recordings() {
    auto sim = [&](Rec r, const SimOptions& o) {
      path[r] = tmp.file("rec" + std::to_string(int(r)) + ".h5");
      simulate_to_file(o, path[r], Provenance::current("test"), false);
      truth_mps[r] = RecordingReader(path[r]).read_truth().impact_speed_mps;
    };
    sim(Rec::Drop, drop_sim());
    SimOptions o = drop_sim();
    o.release_time_s = 0.2, o.duration_s = 0.35;
    sim(Rec::LongRest, o);
    path[Rec::NonFinite] = tmp.file("nan.h5"), truth_mps[Rec::NonFinite] = truth_mps[Rec::Drop];
    with_nan_run(path[Rec::Drop], path[Rec::NonFinite], 20000, 100);
    o = drop_sim();
    o.sample_type = SampleType::Int16, o.int16_scale_v = 0.7 / 32767;
    sim(Rec::Clipped, o);
    o = drop_sim(2);
    o.snr_db = 6, o.scene.receiver_constants = true_constants(o);
    sim(Rec::LowSnr, o);
    o = drop_sim();
    o.scene.receiver_constants = true_constants(o);
    sim(Rec::Calibrated, o);
    o = test::bundled_sim();
    o.duration_s = 0.3;
    o.bench.receivers.resize(o.geometry.rx.size());
    for (auto& r : o.bench.receivers) r.dc_drift_i = {0.1}, r.dc_drift_q = {0.05, -0.05};
    sim(Rec::DriftingDc, o);
    o = drop_sim();
    o.duration_s = 0.3, o.bench.carrier_drift_ppm_per_s = 100;
    sim(Rec::Carrier, o);
    std::ofstream(constants) << R"([{"gain": 1.1, "skew_deg": 5}, {"gain": 0.85, "skew_deg": -8}, null])";
    std::ofstream(geometry) << R"({"format": "radar-geometry", "version": 1, "tx_m": [1.4, 0.0, 0.9], )"
                            << R"("rx_m": [[1.35, 0.25, 1.05], [1.45, -0.25, 0.95], [1.40, 0.05, 0.65]]})";
  }
};

const Recordings& recordings() {
  static const Recordings r;
  return r;
}

struct Outcome {
  std::optional<ProcessResult> result;
  std::string error;     // what it threw
  std::string provenance;  // the effective options (process_options_json)
  double truth_mps = 0;
  const ProcessResult& ok() const {
    INFO("refused: " << error);
    REQUIRE(result);
    return *result;
  }
};

Outcome run(Rec rec, const Given& values) {
  Outcome o;
  o.truth_mps = recordings().truth_mps.at(rec);
  try {
    GivenOptions g;
    g.values = values;
    const ProcessOptions opt = make_process_options(g, OptionSpelling::CommandLine);
    o.provenance = process_options_json(opt);
    o.result = process_recording(recordings().path.at(rec), opt);
  } catch (const std::runtime_error& e) {  // ConfigError, DataError, ProcessingError
    o.error = e.what();
  }
  return o;
}

// Bit-identical results, the wall times aside.
bool identical(const ProcessResult& a, const ProcessResult& b) {
  const Trajectory &s = a.trajectory, &t = b.trajectory;
  const auto& i = a.impact;
  const auto& j = b.impact;
  bool iq = a.iq.size() == b.iq.size();
  for (std::size_t k = 0; iq && k < a.iq.size(); ++k)
    iq = a.iq[k].gain == b.iq[k].gain && a.iq[k].skew_rad == b.iq[k].skew_rad && a.iq[k].dc_i_v == b.iq[k].dc_i_v;
  return iq && s.time_s == t.time_s && s.position_m == t.position_m && s.velocity_mps == t.velocity_mps &&
         s.path_m == t.path_m && i.speed_mps == j.speed_mps && i.speed_sigma_mps == j.speed_sigma_mps &&
         i.time_s == j.time_s && i.method == j.method && i.fit_samples == j.fit_samples &&
         a.motion.start_time_s == b.motion.start_time_s && a.motion.rest_samples == b.motion.rest_samples &&
         a.motion_model == b.motion_model && a.diagnostics == b.diagnostics;
}

double max_dz(const ProcessResult& a, const ProcessResult& b) {
  REQUIRE(a.trajectory.size() == b.trajectory.size());
  double m = 0;
  for (std::size_t i = 0; i < a.trajectory.size(); ++i)
    m = std::max(m, std::abs(a.trajectory.position_m[i].z() - b.trajectory.position_m[i].z()));
  return m;
}

bool any_contains(const std::vector<std::string>& lines, const std::string& what) {
  return std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(what) != std::string::npos; });
}

bool gains_differ(const ProcessResult& a, const ProcessResult& b) {
  for (std::size_t k = 0; k < a.iq.size(); ++k)
    if (a.iq[k].gain != b.iq[k].gain) return true;
  return false;
}

std::vector<std::string> iq_methods(const ProcessResult& r) {
  std::vector<std::string> m;
  for (const auto& c : r.iq) m.push_back(c.method);
  return m;
}

using Check = std::function<void(const Outcome& without, const Outcome& with)>;

struct Row {
  std::string option;
  std::string changes;  // what changes: the table's middle column
  Rec rec;
  Given base;           // both runs
  std::string value;    // the option's
  Check check;          // how it is checked
};

// Results that must not change (what the option names is not a result: documented so).
const Check kUnchanged = [](const Outcome& a, const Outcome& b) { CHECK(identical(a.ok(), b.ok())); };
// The trajectory moves, at the level of the arithmetic only (two methods exact to 1e-11 rad:
// positions within 1e-9 m); a nanometre bounds it.
const Check kRounding = [](const Outcome& a, const Outcome& b) {
  const double d = max_dz(a.ok(), b.ok());
  CHECK(d > 0);
  CHECK(d < 1e-9);
};
const Check kTrajectory = [](const Outcome& a, const Outcome& b) { CHECK(max_dz(a.ok(), b.ok()) > 0); };
const Check kGains = [](const Outcome& a, const Outcome& b) { CHECK(gains_differ(a.ok(), b.ok())); };
Check model_becomes(const std::string& model) {
  return [model](const Outcome& a, const Outcome& b) {
    CHECK(a.ok().motion_model != model);
    CHECK(b.ok().motion_model == model);
  };
}
Check warns(const std::string& what) {
  return [what](const Outcome& a, const Outcome& b) {
    CHECK_FALSE(any_contains(a.ok().diagnostics, what));
    CHECK(any_contains(b.ok().diagnostics, what));
  };
}
Check iq_method_becomes(const std::string& method) {
  return [method](const Outcome& a, const Outcome& b) {
    CHECK(a.ok().iq.at(0).method != method);
    CHECK(b.ok().iq.at(0).method == method);
  };
}
Check motion_start_moves() {
  return [](const Outcome& a, const Outcome& b) { CHECK(a.ok().motion.start_time_s != b.ok().motion.start_time_s); };
}

// The table itself: over 100 lines because it has a row per option, not logic.
std::vector<Row> rows() {
  const Recordings& r = recordings();
  const Given accurate = {{"mode", "accurate"}}, batch = {{"mode", "batch"}}, drift = {{"lateral-drift", "on"}};
  return {
      {"mode", "the preset: accurate runs the joint IQ fit", Rec::Drop, {}, "accurate",
       iq_method_becomes("vertical joint")},
      {"motion-model", "the motion model solved", Rec::Drop, {}, "free", model_becomes("free")},
      {"plane-azimuth", "the plane's direction: y moves", Rec::Drop, {{"motion-model", "planar"}}, "30",
       [](const Outcome& a, const Outcome& b) {
         auto y_spread = [](const ProcessResult& p) {
           const auto mm = std::minmax_element(p.trajectory.position_m.begin(), p.trajectory.position_m.end(),
                                               [](const Vec3& u, const Vec3& v) { return u.y() < v.y(); });
           return mm.second->y() - mm.first->y();
         };
         CHECK(y_spread(a.ok()) == 0.0);  // the scene's azimuth 0: the x-z plane
         CHECK(y_spread(b.ok()) > 0.0);
       }},
      {"plane-azimuth", "refused without the planar model (it has no plane)", Rec::Drop, {}, "30",
       [](const Outcome& a, const Outcome& b) {
         a.ok();
         CHECK_THAT(b.error, Catch::Contains("--plane-azimuth") && Catch::Contains("only the planar motion model"));
       }},
      {"joint-fit", "the joint IQ fit runs", Rec::Drop, {}, "always", iq_method_becomes("vertical joint")},
      {"joint-fit", "the joint IQ fit does not run", Rec::Drop, accurate, "never", iq_method_becomes("geometric")},
      {"locate", "each sample's solve", Rec::Drop, {}, "closed-form", kTrajectory},
      {"phase", "the phase method (exact both)", Rec::Drop, {}, "atan2", kRounding},
      {"phase", "Doppler-aided unwrapping: the slip plain unwrapping makes at 6 dB is gone", Rec::LowSnr,
       {{"phase", "atan2"}, {"block", "5e-4"}, {"iq-min-snr", "1"}}, "doppler",
       [](const Outcome& a, const Outcome& b) {
         const ImpactResult &x = a.ok().impact, &y = b.ok().impact;
         CHECK(std::abs(x.speed_mps - a.truth_mps) > 0.1);  // a slip: 0.4 m/s off (measured)
         CHECK(std::abs(y.speed_mps - b.truth_mps) < 3 * y.speed_sigma_mps);
       }},
      {"iq-decimation", "the I/Q low-passed and decimated", Rec::Drop, {}, "4", kTrajectory},
      {"batch", "the batch fit gives the trajectory and impact", Rec::Drop, {}, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().impact.method == "free-fall fit (g known)");
         CHECK(b.ok().impact.method == "batch trajectory fit (g known)");
       }},
      {"rts", "the RTS smoother replaces the Savitzky-Golay", Rec::Drop, {}, "true",
       [](const Outcome& a, const Outcome& b) {
         auto ran = [](const ProcessResult& p) {
           return std::any_of(p.stage_seconds.begin(), p.stage_seconds.end(),
                              [](const auto& s) { return s.first == "RTS smoother"; });
         };
         CHECK_FALSE(ran(a.ok()));
         CHECK(ran(b.ok()));
         CHECK(max_dz(a.ok(), b.ok()) > 0);
       }},
      {"bed-index", "the bed's index estimated (here it runs to its range's end: no bed model)", Rec::Drop, {},
       "estimate", warns("bed index")},
      {"lateral-drift", "the vertical model with a drift", Rec::Drop, {}, "on", model_becomes("vertical+drift")},
      {"free-g", "g fitted in the impact fit", Rec::Drop, {}, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().impact.fitted_gravity_mps2 == 0);
         CHECK(b.ok().impact.method == "free-fall fit (g free)");
         // The fitted g within 4 of its sigmas of the simulation's.
         CHECK(std::abs(b.ok().impact.fitted_gravity_mps2 - 9.81) < 4 * b.ok().impact.fitted_gravity_sigma_mps2);
       }},
      {"free-g", "g a parameter of the batch fit's flight", Rec::Drop, batch, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().impact.fitted_gravity_mps2 == 0);
         const ImpactResult& im = b.ok().impact;
         CHECK(im.method == "batch trajectory fit (g free)");
         CHECK(im.fitted_gravity_sigma_mps2 > 0);
         CHECK(std::abs(im.fitted_gravity_mps2 - 9.81) < 4 * im.fitted_gravity_sigma_mps2);
         // g free costs precision: the speed's sigma grows (4x at the window's end, DESIGN.md §3).
         CHECK(im.speed_sigma_mps > 2 * a.ok().impact.speed_sigma_mps);
       }},
      {"block", "the block means: the motion's start on a 0.5 ms grid", Rec::Drop, {}, "5e-4", motion_start_moves()},
      {"iq-fit-points", "the points of each receiver's IQ fit", Rec::Drop, {}, "200", kGains},
      {"joint-fit-points", "the points of the joint IQ fit", Rec::Drop, accurate, "300", kGains},
      {"joint-fit-below-turns", "the joint IQ fit runs on arcs of fewer turns than this", Rec::Drop, {}, "100",
       iq_method_becomes("vertical joint")},
      {"joint-fit-points", "moot: the fast mode runs no joint fit on arcs long enough for their own", Rec::Drop, {},
       "300", kUnchanged},
      {"algebraic-iq", "the algebraic IQ fit alone", Rec::Drop, {}, "true", iq_method_becomes("hyper")},
      {"iq-algebraic", "which algebraic fit", Rec::Drop, {{"algebraic-iq", "true"}}, "taubin",
       iq_method_becomes("taubin")},
      {"iq-algebraic", "the geometric fit's start only: its result within 1e-8", Rec::Drop, {}, "taubin",
       [](const Outcome& a, const Outcome& b) {
         CHECK(gains_differ(a.ok(), b.ok()));
         CHECK(std::abs(a.ok().iq[0].gain - b.ok().iq[0].gain) < 1e-8);
       }},
      {"no-ideal-fallback", "an arc too short is refused, not an ideal receiver", Rec::Drop,
       {{"motion-model", "free"}, {"iq-min-arc-turns", "5"}}, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(any_contains(a.ok().diagnostics, "assuming an ideal receiver"));
         CHECK_THAT(b.error, Catch::Contains("below iq.min_arc_turns = 5"));
       }},
      {"estimate-iq", "the scene's receiver constants ignored", Rec::Calibrated, {}, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(iq_methods(a.ok()) == std::vector<std::string>(3, "constants"));
         CHECK(iq_methods(b.ok()) == std::vector<std::string>(3, "geometric"));
       }},
      {"receiver-constants", "the receivers' constants from the file", Rec::Drop, {}, r.constants,
       [](const Outcome&, const Outcome& b) {
         CHECK(iq_methods(b.ok()) == std::vector<std::string>({"constants", "constants", "geometric"}));
         CHECK(b.ok().iq[0].gain == 1.1);
       }},
      {"geometry", "the antennas from the file", Rec::Drop, {}, r.geometry,
       [&r](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().geometry_source == "recording");
         CHECK(b.ok().geometry_source == r.geometry);
       }},
      {"smoothing-window", "the smoothing, and so the output's rate (20 per window)", Rec::Drop, {}, "0.004",
       [](const Outcome& a, const Outcome& b) { CHECK(b.ok().trajectory.size() * 2 == a.ok().trajectory.size()); }},
      {"output-decimation", "the output's rate", Rec::Drop, {}, "10",
       [](const Outcome&, const Outcome& b) { CHECK(b.ok().trajectory.size() == 30000 / 10); }},
      {"impact-window", "the impact fit's window: its last 30 ms", Rec::Drop, {}, "0.03",
       [](const Outcome& a, const Outcome& b) {
         const ImpactResult &x = a.ok().impact, &y = b.ok().impact;
         CHECK(y.fit_samples < x.fit_samples);
         CHECK(y.fit_end_s - y.fit_start_s <= 0.03 + 1e-9);
       }},
      {"impact-window", "the batch fit's flight observed over its last 30 ms", Rec::Drop, batch, "0.03",
       [](const Outcome& a, const Outcome& b) {
         const ImpactResult &x = a.ok().impact, &y = b.ok().impact;
         CHECK(y.fit_samples == 6000);  // 30 ms at 200 kHz
         CHECK(x.fit_samples > 12000);  // the whole flight, 64 ms
         CHECK(y.speed_sigma_mps > x.speed_sigma_mps);
       }},
      {"bridge-non-finite", "the longest run of NaN bridged", Rec::NonFinite, {}, "200",
       [](const Outcome& a, const Outcome& b) {
         CHECK_THAT(a.error, Catch::Contains("max_bridged_samples = 64"));
         CHECK(any_contains(b.ok().diagnostics, "bridged by linear interpolation"));
       }},
      {"threads", "moot for the results: bit-identical whatever the threads (their number is the speed)",
       Rec::Drop, {}, "1", kUnchanged},
      {"read-samples", "moot for the results: the reader's memory only", Rec::Drop, {}, "1000", kUnchanged},
      {"max-clipped-fraction", "the clipping accepted", Rec::Clipped, {}, "0.2",
       [](const Outcome& a, const Outcome& b) {
         CHECK_THAT(a.error, Catch::Contains("clipped at the ADC's full scale"));
         CHECK(any_contains(b.ok().diagnostics, "left out of its IQ fit"));
       }},
      {"fine-means-max-samples", "pass 1's coarse scan: the fine means of the motion and 0.1 s about it only",
       Rec::LongRest, {}, "10000",
       [](const Outcome& a, const Outcome& b) { CHECK(b.ok().motion.rest_samples != a.ok().motion.rest_samples); }},
      {"detect-noise-window", "the noise learnt over 10 ms", Rec::Drop, {}, "0.01", motion_start_moves()},
      {"detect-threshold", "a later start at 30 sigmas", Rec::Drop, {}, "30",
       [](const Outcome& a, const Outcome& b) { CHECK(b.ok().motion.start_time_s > a.ok().motion.start_time_s); }},
      {"detect-average", "the block means averaged over 2 ms", Rec::Drop, {}, "2e-3", motion_start_moves()},
      {"detect-reference-fraction", "the rest's reference", Rec::Drop, {}, "0.5",
       [](const Outcome& a, const Outcome& b) { CHECK(b.ok().motion.rest_samples != a.ok().motion.rest_samples); }},
      {"iq-hyper-iterations", "hyper's passes", Rec::Drop, {{"algebraic-iq", "true"}}, "1", kGains},
      {"iq-amplitude-degree", "the amplitude's polynomial (capped at the arc's whole turns: here 1)", Rec::Drop, {},
       "0", kGains},
      {"iq-dc-drift-degree", "no drifting-DC candidate: constant offsets misfit the vertical fall, kept as the 3-D "
       "solve wanders", Rec::DriftingDc, {}, "0",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().motion_model == "vertical");
         CHECK(any_contains(a.ok().diagnostics, "the DC offsets drift in time"));
         CHECK_FALSE(any_contains(b.ok().diagnostics, "the DC offsets drift in time"));
         CHECK(any_contains(b.ok().diagnostics, "lateral motion does not explain the vertical model's misfit"));
       }},
      {"iq-min-arc-turns", "arcs below 5 turns: gain and skew from the joint fit", Rec::Drop, {}, "5",
       warns("below iq.min_arc_turns = 5")},
      {"iq-max-iterations", "the IQ fits' iterations", Rec::Drop, {}, "1", kGains},
      {"iq-max-gain", "a gain beyond 1.15 is implausible", Rec::Drop, {}, "1.15", warns("outside iq.max_gain = 1.15")},
      {"iq-min-snr", "an amplitude below 1000 residuals is noise: the receiver refused (here 24)", Rec::Drop, {},
       "1000",
       [](const Outcome& a, const Outcome& b) {
         a.ok();
         CHECK_THAT(b.error, Catch::Contains("times the residual"));
       }},
      {"vertical-max-iterations", "the joint fit stops at 1 iteration", Rec::Drop, accurate, "1",
       warns("stopped at vertical.max_iterations = 1")},
      {"vertical-amplitude-degree", "the joint fit's amplitude model", Rec::Drop, accurate, "0", kGains},
      {"vertical-max-misfit", "vertical rejected, and lateral motion no better (with the chi-square's test tight too)",
       Rec::Drop, {{"vertical-max-reduced-chi2", "1"}}, "1e-9", warns("lateral motion does not explain")},
      {"vertical-max-reduced-chi2", "vertical rejected, and lateral motion no better (with the misfit's test tight too)",
       Rec::Drop, {{"vertical-max-misfit", "1e-9"}}, "1", warns("lateral motion does not explain")},
      {"vertical-warn-depth-sigma", "the depth scale's warning", Rec::Drop, accurate, "1e-9",
       warns("depth scale is poorly determined")},
      {"phase-arctan", "the arctangent (exact both)", Rec::Drop, {}, "std", kRounding},
      {"phase-anchor-interval", "the increments re-anchored every 64 samples", Rec::Drop, {}, "64", kRounding},
      {"phase-block-samples", "moot for the results: the tracker's blocks equal one pass", Rec::Drop, {}, "64",
       kUnchanged},
      {"smoothing-degree", "the smoothing polynomial", Rec::Drop, {}, "4", kTrajectory},
      {"locate-max-iterations", "each sample's iterations: 3 suffice from the warm start, 2 leave most unconverged",
       Rec::Drop, {}, "2",
       [](const Outcome& a, const Outcome& b) {
         a.ok();
         CHECK_THAT(b.error, Catch::Contains("locate did not converge"));
       }},
      {"locate-tolerance", "each sample's stop", Rec::Drop, {}, "1e-4", kTrajectory},
      {"impact-guard", "the impact fit's guards: it starts 5 ms after the motion", Rec::Drop, {}, "0.005",
       [](const Outcome&, const Outcome& b) {
         CHECK(b.ok().impact.fit_start_s == Approx(b.ok().motion.start_time_s + 0.005).margin(1e-4));
       }},
      {"impact-guard", "moot in batch mode: the batch fit models release and contact", Rec::Drop, batch, "0.005",
       kUnchanged},
      {"impact-min-window", "a fall shorter than 100 ms is not fitted", Rec::Drop, {}, "0.1",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().impact.speed_source == "fit");
         CHECK(b.ok().impact.speed_source == "declared_height");
       }},
      {"impact-min-window", "moot in batch mode: its own shortest flight (200 samples)", Rec::Drop, batch, "0.1",
       kUnchanged},
      {"drift-min-motion", "the drift needs 0.5 s of motion: solved in 3-D", Rec::Drop, drift, "0.5",
       model_becomes("free")},
      {"drift-min-motion", "moot without a drift modelled", Rec::Drop, {}, "0.5", kUnchanged},
      {"drift-min-samples", "the drift needs 1000 points: solved in 3-D", Rec::Drop, drift, "1000",
       model_becomes("free")},
      {"drift-min-samples", "moot without a drift modelled", Rec::Drop, {}, "1000", kUnchanged},
      {"no-carrier-drift", "the carrier's drift is not taken off the paths", Rec::Carrier, {}, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().carrier_drift);
         CHECK_FALSE(b.ok().carrier_drift);
         CHECK(b.ok().carrier_drift_sigma_per_s == 0);
         CHECK(max_dz(a.ok(), b.ok()) > 0);
       }},
      {"no-carrier-drift", "on a steady carrier, the budget's term: the declared stability alone", Rec::Drop, {}, "true",
       [](const Outcome& a, const Outcome& b) {
         CHECK(max_dz(a.ok(), b.ok()) == 0);
         CHECK(a.ok().impact.speed_sigma_mps < b.ok().impact.speed_sigma_mps);
       }},
      {"carrier-stability", "a less stable oscillator: larger sigmas", Rec::Drop, {}, "1e-4",
       [](const Outcome& a, const Outcome& b) {
         CHECK(max_dz(a.ok(), b.ok()) == 0);
         CHECK(a.ok().impact.speed_sigma_mps < b.ok().impact.speed_sigma_mps);
       }},
      {"carrier-drift-significance", "a 100 ppm/s drift is not significant enough to model", Rec::Carrier, {}, "100",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().carrier_drift);
         CHECK_FALSE(b.ok().carrier_drift);
       }},
      {"carrier-drift-max-reduced-chi2", "offsets drifting each their own way taken for one carrier drift",
       Rec::DriftingDc, {{"iq-dc-drift-degree", "0"}}, "1e6",
       [](const Outcome& a, const Outcome& b) {
         CHECK(any_contains(a.ok().diagnostics, "not as one carrier drift"));
         CHECK_FALSE(a.ok().carrier_drift);
         CHECK(b.ok().carrier_drift);
       }},
      {"carrier-drift-rest-margin", "less rest fitted: the rate's sigma grows", Rec::Carrier, {}, "0.03",
       [](const Outcome& a, const Outcome& b) {
         CHECK(b.ok().carrier_drift_sigma_per_s > a.ok().carrier_drift_sigma_per_s);
       }},
      {"carrier-drift-min-rest", "no rest of a second: nothing fitted", Rec::Carrier, {}, "1",
       [](const Outcome& a, const Outcome& b) {
         CHECK(a.ok().carrier_drift_sigma_per_s > 0);
         CHECK(b.ok().carrier_drift_sigma_per_s == 0);
       }},
  };
}

}  // namespace

TEST_CASE("Option table: every option does what it says") {
  const std::vector<Row> table = rows();
  for (const ProcessOption& o : process_option_table()) {  // no option without its row
    INFO(o.name);
    CHECK(std::any_of(table.begin(), table.end(), [&](const Row& r) { return r.option == o.name; }));
  }
  std::map<std::string, Outcome> without;  // the runs without the option, by recording and base
  for (const Row& row : table) {
    INFO("--" << row.option << " " << row.value << ": " << row.changes);
    const std::string key = std::to_string(int(row.rec)) + nlohmann::json(row.base).dump();
    if (!without.count(key)) without[key] = run(row.rec, row.base);
    Given given;  // the base with the option's value in place of the base's own
    for (const auto& b : row.base)
      if (b.first != row.option) given.push_back(b);
    given.emplace_back(row.option, row.value);
    const Outcome with = run(row.rec, given);
    const Outcome& base = without[key];
    // The provenance records it: its effective value differs from the run without it (the
    // mode, a preset, is recorded by the fields it sets).
    REQUIRE_FALSE(with.provenance.empty());
    const auto pa = nlohmann::json::parse(base.provenance), pb = nlohmann::json::parse(with.provenance);
    const ProcessOption& o = *find_process_option(row.option);
    if (row.option == "mode")
      CHECK(pa != pb);
    else
      CHECK(pa.at(o.python_name()) != pb.at(o.python_name()));
    row.check(base, with);
  }
}
