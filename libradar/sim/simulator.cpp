#include "libradar/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <random>
#include <string>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/sim/bench_synth.h"

namespace radar {
namespace {

// 1 us resolves the penetration (tens of ms) to RK4 errors far below a micrometre; the node
// cap bounds the table (24 MB) when a slow sphere is still moving in a very long recording.
constexpr double kPenetrationStep_s = 1e-6;
constexpr std::size_t kMaxPenetrationNodes = 1000000;
constexpr std::size_t kBlockSamples = 8192;
constexpr double kInt16TargetCounts = 30000.0;  // headroom to 32767 for what 5 sigma misses

struct DragLaw {
  double m, g, gamma, kappa, lam;
  // Downward acceleration at depth z, downward speed v (the seed paper's law).
  double accel(double z, double v) const {
    return g - (gamma * v * v + kappa * lam * -std::expm1(-z / lam)) / m;
  }
};

struct PenState {
  double z, v;
};

PenState rk4(const DragLaw& law, const PenState& s, double h) {
  const double k1z = s.v, k1v = law.accel(s.z, s.v);
  const double k2z = s.v + 0.5 * h * k1v, k2v = law.accel(s.z + 0.5 * h * k1z, k2z);
  const double k3z = s.v + 0.5 * h * k2v, k3v = law.accel(s.z + 0.5 * h * k2z, k3z);
  const double k4z = s.v + h * k3v, k4v = law.accel(s.z + h * k3z, k4z);
  return {s.z + h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z), s.v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)};
}

// Largest tau in [0, h] with f(rk4(s, tau)) > 0, given f(s) > 0 >= f(rk4(s, h)). Each trial
// is one RK4 step from s, so the event lands on the integrated trajectory, not on a chord.
template <typename F>
double bisect_event(const DragLaw& law, const PenState& s, double h, F f) {
  double lo = 0, hi = h;
  for (int it = 0; it < 60 && hi - lo > 1e-18; ++it) {
    const double mid = 0.5 * (lo + hi);
    (f(rk4(law, s, mid)) > 0 ? lo : hi) = mid;
  }
  return hi;
}

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

void SimOptions::validate() const {
  auto finite = [](double x) { return std::isfinite(x); };
  // The set-up allows any rate; the cap is what a synthesis can afford to compute and hold.
  require(sample_rate_hz > 0 && sample_rate_hz <= 10e6, "sim.sample_rate_hz", sample_rate_hz, "in (0, 1e7] Hz");
  Setup::validate("sim.");
  require(duration_s > 0 && duration_s <= 3600, "sim.duration_s", duration_s, "in (0, 3600] s");
  require(duration_s * sample_rate_hz >= 1, "sim.duration_s", duration_s, ">= one sample period");
  require(release_time_s >= 0 && release_time_s < duration_s, "sim.release_time_s", release_time_s,
          "in [0, duration_s) s");
  require(amplitude_v > 0 && finite(amplitude_v), "sim.amplitude_v", amplitude_v, "> 0 V");
  // Above ~300 dB the noise is below double rounding: the upper end serves noise-free tests.
  require(snr_db >= -30 && snr_db <= 400, "sim.snr_db", snr_db, "in [-30, 400] dB");
  require(gamma_kg_per_m >= 0 && finite(gamma_kg_per_m), "sim.gamma_kg_per_m", gamma_kg_per_m, ">= 0 kg/m");
  require(kappa_n_per_m >= 0 && finite(kappa_n_per_m), "sim.kappa_n_per_m", kappa_n_per_m, ">= 0 N/m");
  for (int i = 0; i < 2; ++i)
    require(finite(lateral_velocity_mps[i]), "sim.lateral_velocity_mps[" + std::to_string(i) + "]",
            lateral_velocity_mps[i], "finite");
  require(int16_scale_v >= 0 && finite(int16_scale_v), "sim.int16_scale_v", int16_scale_v,
          ">= 0 V per count (0 = automatic)");
  require(truth_decimation >= 1, "sim.truth_decimation", static_cast<double>(truth_decimation), ">= 1");
  require(receivers.empty() || receivers.size() == geometry.rx.size(), "sim.receivers count",
          static_cast<double>(receivers.size()), "0 or the number of geometry.rx (" + std::to_string(geometry.rx.size()) + ")");
  for (std::size_t k = 0; k < receivers.size(); ++k) {
    const SimReceiver& r = receivers[k];
    const std::string name = "sim.receivers[" + std::to_string(k) + "].";
    require(r.gain > 0 && r.gain <= 10, name + "gain", r.gain, "in (0, 10]");
    require(r.skew_deg > -45 && r.skew_deg < 45, name + "skew_deg", r.skew_deg, "in (-45, 45) deg");
    require(finite(r.dc_i) && std::abs(r.dc_i) <= 100, name + "dc_i", r.dc_i, "in [-100, 100] (x amplitude_v)");
    require(finite(r.dc_q) && std::abs(r.dc_q) <= 100, name + "dc_q", r.dc_q, "in [-100, 100] (x amplitude_v)");
    require(finite(r.phase0_rad), name + "phase0_rad", r.phase0_rad, "finite");
  }
  bench.validate(geometry.rx.size(), sample_rate_hz);
  if (nominal_geometry) {
    require(nominal_geometry->rx.size() == geometry.rx.size(), "nominal_geometry.rx count",
            static_cast<double>(nominal_geometry->rx.size()),
            "the number of geometry.rx (" + std::to_string(geometry.rx.size()) + ")");
    nominal_geometry->validate("nominal_geometry");
  }
}

MotionModel::MotionModel(const SimOptions& opt) : opt_(opt) {
  const Scene& sc = opt_.scene;
  const double g = sc.gravity_mps2, tr = opt_.release_time_s;
  const double height = sc.initial_position_m.z() - sc.contact_z_m();
  if (height > 0) {
    contact_time_ = tr + std::sqrt(2 * height / g);
    impact_speed_ = std::sqrt(2 * g * height);
  } else {
    contact_time_ = tr;  // released at (or embedded below) the surface
  }
  // An embedded start keeps its depth: the drag law's z is depth below first contact.
  PenState s{std::max(0.0, -height), impact_speed_};
  pen_t_ = {0.0};
  pen_z_ = {s.z};
  pen_v_ = {s.v};
  const DragLaw law{sc.mass_kg(), g, opt_.gamma_kg_per_m, opt_.kappa_n_per_m, sc.drag_length_m};
  const double bottom = sc.bed_depth_m, t_cap = opt_.duration_s - contact_time_;
  if (s.z >= bottom || (s.v <= 0 && law.accel(s.z, 0) <= 0)) {
    stop_time_ = contact_time_;  // resting on the floor, or held by static friction
    z_max_ = s.z;
    pen_v_.back() = 0;
    return;
  }
  const double h = std::max(kPenetrationStep_s, t_cap / kMaxPenetrationNodes);
  for (std::size_t i = 0; t_cap > 0; ++i) {
    const double t_i = i * h;  // from the index, not accumulated: no drift over 1e6 steps
    if (t_i >= t_cap) break;    // still moving at the end of the recording
    PenState next = rk4(law, s, h);
    double tau = h;
    bool stopped = false;
    if (next.v <= 0) {
      tau = bisect_event(law, s, h, [](const PenState& q) { return q.v; });
      next = {rk4(law, s, tau).z, 0.0};
      stopped = true;
    }
    if (next.z >= bottom) {  // the floor comes first: stop there with the arrival speed
      tau = bisect_event(law, s, tau, [bottom](const PenState& q) { return bottom - q.z; });
      next = {bottom, rk4(law, s, tau).v};
      stopped = true;
    }
    pen_t_.push_back(t_i + tau);
    pen_z_.push_back(next.z);
    pen_v_.push_back(next.v);
    s = next;
    if (stopped) {
      stop_time_ = contact_time_ + t_i + tau;
      break;
    }
  }
  z_max_ = pen_z_.back();
}

MotionState MotionModel::at(double t) const {
  const Vec3& p0 = opt_.scene.initial_position_m;
  MotionState st{p0, Vec3::Zero()};
  const double tr = opt_.release_time_s;
  if (t <= tr) return st;
  const double move_end = stop_time_ >= 0 ? stop_time_ : std::numeric_limits<double>::infinity();
  const bool moving = t < move_end;
  const double drift_s = std::min(t, move_end) - tr;
  for (int i = 0; i < 2; ++i) {
    st.position_m[i] += opt_.lateral_velocity_mps[i] * drift_s;
    st.velocity_mps[i] = moving ? opt_.lateral_velocity_mps[i] : 0.0;
  }
  if (t < contact_time_) {
    const double dt = t - tr;
    st.position_m.z() = p0.z() - 0.5 * opt_.scene.gravity_mps2 * dt * dt;
    st.velocity_mps.z() = -opt_.scene.gravity_mps2 * dt;
    return st;
  }
  const double tau = t - contact_time_;
  double z, v;
  if (tau >= pen_t_.back()) {
    // After the stop: at rest. Past a capped table (outside the recording): coast.
    v = stop_time_ >= 0 ? 0.0 : pen_v_.back();
    z = pen_z_.back() + v * (tau - pen_t_.back());
  } else {
    const std::size_t i = std::upper_bound(pen_t_.begin(), pen_t_.end(), tau) - pen_t_.begin() - 1;
    const double h = pen_t_[i + 1] - pen_t_[i], u = (tau - pen_t_[i]) / h;
    const double u2 = u * u, u3 = u2 * u;
    // Cubic Hermite: C1 in z with the integrated v as slope, error O(h^4) like RK4 itself.
    z = (2 * u3 - 3 * u2 + 1) * pen_z_[i] + (u3 - 2 * u2 + u) * h * pen_v_[i] + (-2 * u3 + 3 * u2) * pen_z_[i + 1] +
        (u3 - u2) * h * pen_v_[i + 1];
    v = pen_v_[i] + u * (pen_v_[i + 1] - pen_v_[i]);
  }
  st.position_m.z() = opt_.scene.contact_z_m() - z;
  st.velocity_mps.z() = 0.0 - v;  // +0 at rest, not -0, in the truth tables
  return st;
}

SignalSynth::SignalSynth(const SimOptions& opt)
    : opt_(opt),
      bed_(BedModel::from_scene(opt.scene)),
      lambda_(wavelength_m(opt.carrier_frequency_hz, opt.scene)),
      sigma_(opt.amplitude_v / std::sqrt(2 * std::pow(10.0, opt.snr_db / 10))),
      rng_(opt.seed),
      noise_(0.0, sigma_) {
  opt_.validate();
  const std::size_t R = opt_.geometry.rx.size();
  receivers_ = opt_.receivers.empty() ? std::vector<SimReceiver>(R) : opt_.receivers;
  const Vec3& p0 = opt_.scene.initial_position_m;
  for (std::size_t k = 0; k < R; ++k) {
    rest_product_.push_back((p0 - opt_.geometry.tx).norm() * (p0 - opt_.geometry.rx[k]).norm());
    skew_rad_.push_back(receivers_[k].skew_deg * M_PI / 180);
  }
  if (opt_.bench.any()) bench_ = std::make_unique<BenchSynth>(opt_, receivers_);
}

SignalSynth::~SignalSynth() = default;

double SignalSynth::amplitude_v(const Vec3& p, std::size_t k) const {
  const Geometry& g = opt_.geometry;
  return opt_.amplitude_v * (rest_product_[k] / ((p - g.tx).norm() * (p - g.rx[k]).norm()));
}

double SignalSynth::int16_scale_v(const MotionModel& motion) const {
  if (opt_.int16_scale_v > 0) return opt_.int16_scale_v;
  // The amplitude swells as the sphere nears the antennas: scan the motion (no IQ kept).
  const double A = opt_.amplitude_v;
  const std::size_t N = static_cast<std::size_t>(std::llround(opt_.duration_s * opt_.sample_rate_hz));
  double peak = 0;
  for (std::size_t n = 0; n < N; ++n) {
    const Vec3 p = motion.at(n / opt_.sample_rate_hz).position_m;
    if (bench_) {
      peak = std::max(peak, bench_->peak_v(p));
      continue;
    }
    for (std::size_t k = 0; k < receivers_.size(); ++k) {
      const SimReceiver& r = receivers_[k];
      const double a = amplitude_v(p, k);
      peak = std::max({peak, a + std::abs(r.dc_i) * A, r.gain * a + std::abs(r.dc_q) * A});
    }
  }
  return (peak + 5 * sigma_) / kInt16TargetCounts;
}

void SignalSynth::generate(const Vec3* positions, std::size_t count, double* out, double* paths,
                           const Vec3* velocities) {
  const std::size_t R = receivers_.size();
  if (bench_) {
    if (opt_.bench.adc_channel_interval_s > 0 && !velocities)
      throw ConfigError("sim.bench.adc_channel_interval_s: this simulation has no velocities for the channels' delays");
    for (std::size_t j = 0; j < count; ++j, ++next_sample_) {
      double* iq = &out[j * R * 2];
      bench_->sample(positions[j], velocities ? velocities[j] : Vec3::Zero(), next_sample_ / opt_.sample_rate_hz, iq,
                     paths ? &paths[j * R] : nullptr);
      for (std::size_t c = 0; c < 2 * R; ++c) iq[c] += noise_(rng_);
    }
    return;
  }
  next_sample_ += count;
  const double A = opt_.amplitude_v;
  for (std::size_t j = 0; j < count; ++j) {
    for (std::size_t k = 0; k < R; ++k) {
      const SimReceiver& r = receivers_[k];
      const double path = bistatic_path(positions[j], opt_.geometry.tx, opt_.geometry.rx[k], bed_);
      if (paths) paths[j * R + k] = path;
      // Only the fractional cycle matters; taking it before scaling by 2 pi keeps the
      // phase exact to ~1e-14 rad even for paths of many wavelengths.
      const double cycles = path / lambda_;
      const double phi = 2 * M_PI * (cycles - std::floor(cycles)) + r.phase0_rad;
      const double a = amplitude_v(positions[j], k);
      double* iq = &out[(j * R + k) * 2];
      iq[0] = a * std::cos(phi) + r.dc_i * A + noise_(rng_);
      iq[1] = r.gain * a * std::sin(phi + skew_rad_[k]) + r.dc_q * A + noise_(rng_);
    }
  }
}

RecordingInfo sim_recording_info(const SimOptions& opt) {
  RecordingInfo info(opt);
  info.start_time = utc_now_iso8601();
  info.num_samples = static_cast<std::size_t>(std::llround(opt.duration_s * opt.sample_rate_hz));
  info.chunk_samples = 4096;
  info.geometry = opt.nominal_geometry.value_or(opt.geometry);  // what the lab believes
  return info;
}

void simulate_to_file(const SimOptions& opt, const std::string& path, const Provenance& prov, bool overwrite) {
  opt.validate();
  const MotionModel motion(opt);
  SignalSynth synth(opt);
  const std::size_t R = opt.geometry.rx.size();
  RecordingInfo info = sim_recording_info(opt);
  const std::size_t N = info.num_samples;
  info.has_truth = true;
  if (opt.sample_type == SampleType::Int16) info.scale = synth.int16_scale_v(motion);

  RecordingWriter writer(path, info, prov, overwrite);
  Truth truth;
  const std::size_t M = (N + opt.truth_decimation - 1) / opt.truth_decimation;
  truth.time_s.reserve(M);
  truth.position_m.reserve(M);
  truth.velocity_mps.reserve(M);
  truth.path_m.reserve(M * R);
  std::vector<double> block(kBlockSamples * R * 2), paths(kBlockSamples * R);
  std::vector<MotionState> states(kBlockSamples);
  std::vector<Vec3> positions(kBlockSamples), velocities(kBlockSamples);
  for (std::size_t first = 0; first < N; first += kBlockSamples) {
    const std::size_t count = std::min(kBlockSamples, N - first);
    for (std::size_t j = 0; j < count; ++j) {
      states[j] = motion.at((first + j) / opt.sample_rate_hz);
      positions[j] = states[j].position_m;
      velocities[j] = states[j].velocity_mps;
    }
    synth.generate(positions.data(), count, block.data(), paths.data(), velocities.data());
    for (std::size_t j = 0; j < count; ++j) {
      const std::size_t n = first + j;
      if (n % opt.truth_decimation != 0) continue;
      truth.time_s.push_back(n / opt.sample_rate_hz);
      truth.position_m.push_back(states[j].position_m);
      truth.velocity_mps.push_back(states[j].velocity_mps);
      truth.path_m.insert(truth.path_m.end(), &paths[j * R], &paths[j * R] + R);
    }
    writer.append(block.data(), count);
  }

  // Events after the last sample did not happen in this recording: -1, as for "never".
  const double t_end = opt.duration_s;
  truth.release_time_s = opt.release_time_s;
  truth.contact_time_s = motion.contact_time_s() < t_end ? motion.contact_time_s() : -1;
  truth.stop_time_s = motion.stop_time_s() >= 0 && motion.stop_time_s() < t_end ? motion.stop_time_s() : -1;
  truth.impact_speed_mps = motion.impact_speed_mps();
  truth.z_max_m = motion.z_max_m();
  truth.gamma_kg_per_m = opt.gamma_kg_per_m;
  truth.kappa_n_per_m = opt.kappa_n_per_m;
  truth.geometry = opt.geometry;
  for (std::size_t k = 0; k < R; ++k) {
    const SimReceiver& r = synth.receiver(k);
    truth.gain.push_back(r.gain);
    truth.skew_rad.push_back(r.skew_deg * M_PI / 180);
    truth.phase0_rad.push_back(r.phase0_rad);
    truth.dc_i_v.push_back(r.dc_i * opt.amplitude_v);
    truth.dc_q_v.push_back(r.dc_q * opt.amplitude_v);
    truth.amplitude_v.push_back(opt.amplitude_v);
    truth.snr_db.push_back(opt.snr_db);
  }
  writer.write_truth(truth);
  writer.commit();
}

}  // namespace radar
