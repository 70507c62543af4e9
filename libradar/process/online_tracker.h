#pragma once
// Online processing: the offline stages (pipeline.h, --mode fast) on a stream that arrives in
// blocks. The receivers' I/Q ellipses cannot be fitted at rest (the phasor is a point), so:
//   at rest    the motion trigger (motion_trigger.h) watches; a bounded ring holds the
//              latest raw samples;
//   buffering  from the trigger's start, the samples from lead_s before it are held until
//              enough arc is traced for each receiver's own IQ fit (block_means.h's fit_receivers);
//   tracking   the held samples, then every block as it comes: IQ correction, unwrapping
//              (PhaseTracker), path smoothing (DecimatingSmoother) and the per-sample locate
//              of the fast mode; the path's rest value is the known initial position's;
//   ended      after the trigger's stop: the smoother's tail, the impact fit, re-armed.
// Pure block processing, no threads: any split of the stream into blocks gives the same
// output, bit for bit. Once tracking, a block's positions come out of the same call, except
// the last half smoothing window (1 ms by default), which needs the next samples.
#include <cstddef>
#include <cstdint>
#include <complex>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "libradar/iq/motion_trigger.h"
#include "libradar/locate/locate.h"
#include "libradar/phase/phase_tracker.h"
#include "libradar/phase/smoothing.h"
#include "libradar/process/block_means.h"
#include "libradar/process/options.h"
#include "libradar/recording/recording.h"

namespace radar {

struct OnlineTrackerOptions {
  // The offline stages' options, as `radar process --mode fast` sets them; online they take
  // block_s, max_fit_points, iq, receiver_constants, scene_receiver_constants, ideal_fallback,
  // phase, smoothing, output_decimation, locate, impact, motion_model and plane_azimuth_deg.
  // Not online (ConfigError): batch, rts, doppler, iq_decimation > 1, lateral_drift or
  // estimate_bed_index Yes. motion_model Auto is vertical online (the offline adequacy test
  // needs the whole drop): declare free in the scene or the options for 3-D motion.
  ProcessOptions process = ProcessOptions::preset(ProcessOptions::Mode::Fast);
  // The trigger; rest_s shorter than the trigger's own default, so that a drop ends soon
  // after the stop (and well before the simulated device puts the sphere back).
  MotionTriggerOptions trigger = [] {
    MotionTriggerOptions t;
    t.rest_s = 0.05;
    // 5 ms of motion start a drop (the recorder waits 20 ms): a drop whose IQ fit is reused
    // is then located 15 ms after its release; a step (one or two moving 1 ms windows) still
    // starts nothing.
    t.min_motion_s = 0.005;
    return t;
  }();
  double lead_s = 0.2;  // rest held before the trigger's start: the rest reference and the smoother's start, [0.002, 1] s
  // The rest reference: the first reference_s of the held lead (at most half of what the
  // stream gave), its mean phase the path's rest value. The trigger sees a fall late, the
  // later the lower the SNR (6 ms after the release at 33 dB, 30 ms at 20 dB, 100 ms at
  // 10 dB): the rest of the lead absorbs that. [0.001, lead_s / 2] s.
  double reference_s = 0.1;
  double fit_after_s = 0.03;        // first IQ fit this long after the start, [0, 1] s
  double fit_retry_s = 0.01;        // then again every this long while an arc is too short, [1e-3, 1] s
  // The last attempt, this long after the start; then (arcs still short) process.ideal_fallback
  // decides: ideal receivers, or the drop is not tracked. Bounds the ring: [fit_after_s, 2] s.
  double max_fit_wait_s = 0.2;
  // Arc each receiver's own ellipse fit waits for; receivers with known constants (a circle
  // fit) wait for fit_after_s only. The trade, measured on the bundled drop: 0.5 turns (the
  // fit ~70 ms into the fall) leave 12 um RMS of height error, 1 turn (~100 ms) 6 um; the
  // offline fit over the whole drop 4 um. [process.iq.min_arc_turns, 5] turns.
  double min_fit_turns = 1.0;
  // Reuse the previous drop's IQ corrections (gain, skew, offsets: the receivers' hardware,
  // unchanged over a session) from the trigger's start, instead of waiting for the new drop's
  // own fit: positions from the call that sees the start. Only if every receiver's rest point
  // (the mean of the rest reference) lies on the previous corrected circle: | |z_rest| - A | <=
  // reuse_fit_sigmas * sigma, A the previous radius, sigma^2 = the rest mean's noise (noise
  // variance / samples, the Q component's scaled by 1 / (g cos psi)) + the previous fit's
  // offset variances; else (the offsets drifted) the drop waits for its own fit, as without.
  // A drift along the circle at the rest point is not seen there (it moves |z| by dc^2 / 2A).
  bool reuse_fit = true;
  double reuse_fit_sigmas = 5.0;    // the tolerance above, [1, 100] sigma
  // IQ corrections reused as the previous drop's from the first drop on (an earlier run's
  // result: `--iq-from`), held to the same test, so a first drop need not wait ~0.1 s for
  // its own fit either. One per receiver, or empty (the first drop fits its own).
  std::vector<ReceiverCorrection> initial_iq;
  double min_snr_db = 10.0;         // per-sample SNR at rest below which a drop is not tracked (cycle slips), [-20, 60] dB
  double speed_window_s = 2e-3;     // the live speed: the position's change over this span, [1e-4, 0.1] s
  double max_drop_s = 10.0;         // positions kept per drop for its impact fit (the tracking goes on), [0.1, 3600] s
  void validate() const;            // ConfigError naming the bad field
};

enum class OnlineState {
  Learning,   // the trigger learns the noise at rest
  AtRest,     // armed, nothing moves
  Buffering,  // moving: samples held until the IQ fit
  Tracking,   // positions per block
  Untracked,  // moving, but this drop cannot be tracked (the message says why)
  Ended,      // at rest after a drop, re-armed
};
const char* to_string(OnlineState s);

struct OnlinePosition {
  std::uint64_t index = 0;  // stream index of the sample (first_index given at construction + samples since)
  double time_s = 0;        // index / sample_rate_hz
  Vec3 position_m = Vec3::Zero();
  bool buffered = false;    // the sample was held while the IQ fit waited (its delay is the buffering's)
};

struct OnlineReceiver {
  double level_v = 0;         // RMS of |I + jQ| over the last call's samples, raw (offsets included) [V]
  double amplitude_v = 0;     // tracking: RMS of the corrected |z| over the last call's samples [V]; else 0
  bool fitted = false;        // the current (or last) drop's IQ fit exists
  double fit_residual = 0;    // its RMS residual relative to the radius (amplitude at rest)
  double arc_turns = 0;       // arc it was fitted on [turns]
  double snr_db = 0;          // per-sample SNR at rest, A^2 / (2 sigma^2), from the rest before the drop
  double path_change_m = 0;   // smoothed unwrapped path minus its rest value (latest; held after the drop)
};

struct OnlineDrop {             // a drop that ended
  std::uint64_t number = 0;     // 1, 2, ... since construction
  bool tracked = false;
  std::string message;          // why not tracked, or notes
  std::uint64_t start_index = 0, stop_index = 0;  // the trigger's
  std::vector<ReceiverCorrection> iq;
  std::string iq_fit;           // the IQ corrections used: "own" (fitted on this drop), "previous drop's" (reused), "given" (initial_iq), "ideal" (fallback); "" untracked
  Trajectory trajectory;        // its positions (at most max_drop_s), velocities and absolute paths
  ImpactResult impact;
  LocateSummary locate;
};

struct OnlineOutput {
  std::vector<OnlinePosition> positions;  // new since the previous call, in stream order
  std::vector<double> paths_m;            // [positions * R]: their absolute optical paths
  std::vector<OnlineReceiver> receivers;  // [R]
  std::vector<OnlineDrop> finished;       // drops that ended in this call
  OnlineState state = OnlineState::Learning;
  std::uint64_t drops = 0;                // drops started so far
  std::uint64_t samples = 0;              // stream index one past the last sample given
  bool have_position = false;             // the current or last drop has a position:
  Vec3 position_m = Vec3::Zero();         //   the latest
  double speed_mps = 0;                   //   and its speed over speed_window_s
  std::size_t delay_samples = 0;          // max over this call's positions of samples - index
  std::size_t max_delay_samples = 0;      // over the stream, buffering included
  std::size_t max_tracking_delay_samples = 0;  // over the stream, positions not buffered
  std::string message;                    // what the tracker is doing, or why there are no positions
};

class OnlineTracker {
 public:
  // info: rates, geometry and scene of the stream (num_samples unused; opt.process.geometry,
  // if given, replaces its geometry); first_index: the stream index of the first sample to
  // come. ConfigError for bad options or a stream that cannot be located (fewer than 3
  // receivers, receiver_constants or geometry of another receiver count).
  OnlineTracker(const OnlineTrackerOptions& opt, const RecordingInfo& info, std::uint64_t first_index = 0);
  const OnlineTrackerOptions& options() const { return opt_; }
  // Forgets the stream (after a gap): learning again from `first_index`.
  void reset(std::uint64_t first_index);
  // volts [count, R, 2] (RecordingReader layout), the samples following the previous call's.
  // Fills `out` (its vectors keep their capacity: no allocation once grown).
  void process(const double* volts, std::size_t count, OnlineOutput& out);
  // The stream ended: a drop in progress ends here (its tail, its impact), as if at rest.
  void finish(OnlineOutput& out);
  bool motion_vertical() const { return vertical_; }
  const std::string& motion_model() const { return model_; }  // "vertical", "planar" or "free"

 private:
  struct Receiver {
    IqCorrector correct;
    PhaseTracker phase;
    DecimatingSmoother smooth;
    double d0 = 0, ref = 0;  // path at the initial position [m]; rest phase [rad]
  };
  enum class Fit { Ok, Wait, Fail };  // Wait: an arc too short or a fit that failed (more motion may help)
  void step(const double* v, std::size_t m, OnlineOutput& out);
  void report(std::size_t count, OnlineOutput& out);
  void on_start(std::uint64_t start, OnlineOutput& out);  // the trigger's start: the drop's held samples, its rest
  bool reuse_previous_fit(std::string& why);  // prev_iq_ fits this drop's rest point (reuse_fit)
  void try_fit(bool last, OnlineOutput& out);
  Fit fit(bool fallback, bool accept_short, std::string& why);
  BlockMeans held_means(MotionDetection& det);  // pass 1's block means of the held samples
  std::string short_arc(const std::vector<ReceiverCorrection>& iq) const;  // "" if every arc is long enough
  struct RestNoise {
    double spread_var, noise_var;  // per component [V^2]: the held rest's variance; the noise's
  };
  RestNoise rest_noise(std::size_t k);
  static constexpr double kMaxRestSpread = 2;  // spread / noise beyond which the held rest is not rest
  void start_tracking(OnlineOutput& out);
  // Corrects and unwraps v[m] into phases_ from column `at`; live: a block as it comes (its amplitude counts).
  void unwrap(const double* v, std::size_t m, bool live, std::size_t at);
  void smooth_and_emit(std::size_t at, std::size_t m, bool buffered, OnlineOutput& out);
  void emit(std::size_t count, bool buffered, OnlineOutput& out);
  void end_drop(std::uint64_t stop, const std::string& why, OnlineOutput& out);
  void untracked(const std::string& why);
  double* ring_at(std::uint64_t n);  // sample n (local index), while still in the ring

  OnlineTrackerOptions opt_;
  ProcessOptions po_;  // resolved: one thread, the receiver constants
  RecordingInfo info_;
  std::size_t R_, C_;
  double fs_, lambda_ = 0;
  std::size_t window_ = 0, learn_ = 0, D_ = 1, half_ = 0, fine_ = 1, chunk_ = 1, ring_len_ = 0, dstride_ = 0;
  bool vertical_ = false;
  std::string model_;
  LocateOptions locate_opt_;
  BedModel bed_;
  std::optional<MotionTrigger> trigger_;
  std::optional<Locator> locator_;
  std::deque<Receiver> rx_;      // deque: the stages own buffers, built in place
  std::vector<double> ring_;     // [ring_len_ * C]: the latest raw samples
  std::vector<double> phases_;   // [R][ring_len_]: unwrapped phases of the held samples, or of a block
  std::vector<double> dec_, paths_, flat_;
  std::vector<std::complex<double>> z_;
  std::vector<Vec3> located_, recent_;
  std::vector<TriggerEvent> events_;
  std::vector<ReceiverCorrection> iq_;
  std::vector<ReceiverCorrection> prev_iq_;  // the last own fit of a tracked drop (reuse_fit), else initial_iq
  bool prev_own_ = false;                     // prev_iq_ is a drop's own fit, not initial_iq
  std::uint64_t first_index_ = 0, n_ = 0;  // n_: samples since construction or reset (local index)
  OnlineState state_ = OnlineState::Learning;
  std::string message_;
  // The current drop, in local indices: trigger start, first held sample (a multiple of D),
  // end of the rest reference, next fit attempt, end of the previous drop.
  std::uint64_t drops_ = 0, start_ = 0, b0_ = 0, ref_end_ = 0, next_fit_ = 0, prev_end_ = 0;
  std::size_t emitted_ = 0;  // smoothed outputs so far in this drop (output j is sample b0 + j D)
  OnlineDrop drop_;
  double drop_locate_res2_ = 0;
  Vec3 warm_ = Vec3::Zero(), last_p_ = Vec3::Zero();
  bool have_p_ = false;
  double speed_ = 0;
  std::size_t speed_lag_ = 1;
  std::size_t max_delay_ = 0, max_tracking_delay_ = 0;
  std::vector<OnlineReceiver> snap_;         // [R]
  std::vector<double> level_sum_, amp_sum_;  // [R] over the current call
  std::vector<double> noise_var_;            // [R] per component at rest before the drop [V^2]
  std::size_t amp_n_ = 0;
};

}  // namespace radar
