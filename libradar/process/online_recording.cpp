#include "libradar/process/online_recording.h"

#include <fmt/format.h>

#include <algorithm>

#include "libradar/base/errors.h"
#include "libradar/recording/recording.h"

namespace radar {

std::string describe(const OnlineDrop& d, double fs) {
  std::string s = fmt::format("drop {}: {:.4f} - {:.4f} s, ", d.number, double(d.start_index) / fs, double(d.stop_index) / fs);
  if (!d.tracked) return s + "not tracked: " + d.message;
  s += fmt::format("{} positions", d.trajectory.size());
  if (d.impact.found) s += fmt::format(", impact {:.5f} m/s at {:.5f} s", d.impact.speed_mps, d.impact.time_s);
  else s += ", no impact";
  s += ", IQ fit: " + d.iq_fit;
  return d.message.empty() ? s : s + " (" + d.message + ")";
}

OnlineRun track_recording_online(const std::string& path, const OnlineTrackerOptions& opt, std::size_t block_samples) {
  require(block_samples >= 1 && block_samples <= 10000000, "block_samples", double(block_samples), "in [1, 1e7]");
  RecordingReader rd(path);
  rd.bridge_non_finite_runs(opt.process.max_bridged_samples);  // as offline: the same samples in
  const RecordingInfo info = effective_info(rd.info(), opt.process, path);  // a mismatch named with the file
  if (info.num_receivers() < 3)  // as offline, naming the file (the tracker names its stream)
    throw ProcessingError(fmt::format("{}: {} receiver(s): locating in 3-D needs at least 3", path, info.num_receivers()));
  OnlineTracker tracker(opt, info);
  const std::size_t R = info.num_receivers(), N = info.num_samples;
  std::vector<double> volts(block_samples * R * 2);
  OnlineRun run;
  OnlineOutput out;
  auto take = [&] {
    run.positions.insert(run.positions.end(), out.positions.begin(), out.positions.end());
    for (auto& d : out.finished) run.drops.push_back(std::move(d));
  };
  for (std::size_t first = 0; first < N; first += block_samples) {
    const std::size_t count = std::min(block_samples, N - first);
    rd.read(first, count, volts.data());
    tracker.process(volts.data(), count, out);
    take();
  }
  tracker.finish(out);
  take();
  ProcessResult& r = run.result;
  r.num_receivers = R, r.sample_rate_hz = info.sample_rate_hz;
  r.geometry_source = opt.process.geometry_origin();
  r.motion_model = tracker.motion_model();
  const OnlineDrop* first = nullptr;
  for (const OnlineDrop& d : run.drops) {
    r.diagnostics.push_back(describe(d, info.sample_rate_hz));
    if (!d.tracked) continue;
    Trajectory& t = r.trajectory;
    const Trajectory& s = d.trajectory;
    t.time_s.insert(t.time_s.end(), s.time_s.begin(), s.time_s.end());
    t.position_m.insert(t.position_m.end(), s.position_m.begin(), s.position_m.end());
    t.velocity_mps.insert(t.velocity_mps.end(), s.velocity_mps.begin(), s.velocity_mps.end());
    t.path_m.insert(t.path_m.end(), s.path_m.begin(), s.path_m.end());
    if (!first) first = &d;
  }
  if (!first)
    throw ProcessingError(fmt::format("{}: no drop tracked online ({} drops; {})", path, run.drops.size(),
                                      run.drops.empty() ? out.message : run.drops.back().message));
  r.iq = first->iq;
  r.impact = first->impact;
  r.motion = {true, double(first->start_index) / info.sample_rate_hz, double(first->stop_index) / info.sample_rate_hz, 0};
  r.locate_residual_rms_m = first->locate.residual_rms_m;
  if (!r.impact.found) r.diagnostics.push_back("the projectile never reached the bed surface");
  if (!rd.bridged().empty()) r.diagnostics.push_back(describe_bridged(rd.bridged(), info.sample_rate_hz));
  return run;
}

}  // namespace radar
