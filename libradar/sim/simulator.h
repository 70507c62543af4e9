#pragma once
// The physically faithful simulator of DESIGN.md §3 (docs/scene.md): rest, release, free
// fall, penetration under the seed's drag law until the sphere stops, rest.
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "libradar/base/optics.h"
#include "libradar/recording/recording.h"
#include "libradar/sim/bench_effects.h"

namespace radar {

class BenchSynth;

// A simulated receiver's true IQ hardware: simulation truth that shapes the samples. What the
// processing may know of a receiver is the set-up's scene.receiver_constants (calibration).
struct SimReceiver {
  double gain = 1.0;                  // Q/I amplitude ratio, (0, 10]
  double skew_deg = 0.0;              // phase imbalance, (-45, 45)
  double dc_i = 0.0, dc_q = 0.0;      // offsets as fractions of the rest amplitude
  double phase0_rad = 0.0;            // receiver's constant phase
};

// A simulated run: the set-up it is recorded with (libradar/recording/setup.h; here geometry
// is the true antennas, which drive the synthesis, and sample_rate_hz at most 1e7) and what
// only a simulation has: the run's timing, the signal and its noise, the drag law, the motion,
// the receivers' true hardware and the truth kept.
struct SimOptions : Setup {
  double duration_s = 0.4;             // (0, 3600]
  double release_time_s = 0.05;        // [0, duration)
  double amplitude_v = 0.5;            // I amplitude at rest [V], > 0
  double snr_db = 33.0;                // per-sample SNR at rest, A^2 / (2 sigma^2)
  double gamma_kg_per_m = 0.01;        // drag law quadratic term, >= 0
  double kappa_n_per_m = 1.0;          // drag law depth term, >= 0
  Vec3 lateral_velocity_mps = Vec3::Zero();  // horizontal drift while moving (z ignored)
  double int16_scale_v = 0.0;          // volts per count; 0 = chosen from the signal range
  std::uint64_t seed = 1;
  std::size_t truth_decimation = 10;   // /truth keeps every k-th sample, >= 1
  // The geometry the recording carries (a lab's tape-measured one, for calibration sets);
  // nullopt = the true one. Same receiver count as geometry.
  std::optional<Geometry> nominal_geometry;
  std::vector<SimReceiver> receivers;  // [R]; empty = ideal receivers
  BenchEffects bench;                  // the rig's imperfections; none by default
  // ConfigError naming the bad field ("sim.snr_db", "scene.gravity_mps2"): the set-up's
  // fields too (Setup::validate("sim.")), so a SimOptions is never validated in part.
  void validate() const;
};

// Parses a scene JSON file (docs/scene.md). Unknown keys are errors naming the key.
SimOptions load_sim_scene(const std::string& path);
SimOptions parse_sim_scene(const std::string& json_text, const std::string& source_name);

// Noise-free projectile motion: position and velocity at time t.
struct MotionState { Vec3 position_m; Vec3 velocity_mps; };
class MotionModel {
 public:
  explicit MotionModel(const SimOptions& opt);
  MotionState at(double t) const;
  double contact_time_s() const { return contact_time_; }
  double stop_time_s() const { return stop_time_; }
  double impact_speed_mps() const { return impact_speed_; }
  double z_max_m() const { return z_max_; }  // final penetration depth below first contact

 private:
  SimOptions opt_;
  double contact_time_ = -1, stop_time_ = -1, impact_speed_ = 0, z_max_ = 0;
  std::vector<double> pen_t_, pen_z_, pen_v_;  // penetration integrated on a fine grid
};

// The receivers' I/Q samples for a sequence of positions, generated in order: the noise
// stream continues across calls, so any split into blocks gives the same samples.
// simulate_to_file writes them; the simulated DAQ device (daq/) streams them.
class SignalSynth {
 public:
  explicit SignalSynth(const SimOptions& opt);  // ConfigError naming the bad field
  ~SignalSynth();
  // out[(j * R + k) * 2 + c] volts for positions[j]; paths[j * R + k] [m] when not null.
  // The samples follow each other at the sample rate from the first call's time 0 (the bench's
  // drifts are functions of that time); velocities[j], when given, serve the multiplexed
  // ADC's channel delays (required when the scene declares bench.adc_channel_interval_s).
  void generate(const Vec3* positions, std::size_t count, double* out, double* paths = nullptr,
                const Vec3* velocities = nullptr);
  // Volts per count that keeps the whole motion within int16 (opt.int16_scale_v if set).
  double int16_scale_v(const MotionModel& motion) const;
  const SimReceiver& receiver(std::size_t k) const { return receivers_[k]; }

 private:
  double amplitude_v(const Vec3& p, std::size_t k) const;
  SimOptions opt_;
  BedModel bed_;
  double lambda_, sigma_;
  std::vector<SimReceiver> receivers_;
  std::vector<double> rest_product_, skew_rad_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
  std::unique_ptr<BenchSynth> bench_;  // null: the ideal signal of DESIGN.md §3
  std::uint64_t next_sample_ = 0;
};

// The recording attributes of a simulated run (start time now, no truth flag).
RecordingInfo sim_recording_info(const SimOptions& opt);

// Simulates the whole recording and writes it (with /truth) to `path`.
void simulate_to_file(const SimOptions& opt, const std::string& path, const Provenance& prov,
                      bool overwrite);

}  // namespace radar
