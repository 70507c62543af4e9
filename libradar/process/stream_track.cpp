#include "libradar/process/stream_track.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <complex>
#include <deque>
#include <numeric>

#include "libradar/base/errors.h"
#include "libradar/base/optics.h"
#include "libradar/fit/impact_fit.h"
#include "libradar/iq/iq_decimator.h"
#include "libradar/phase/doppler.h"
#include "libradar/phase/phase_tracker.h"
#include "libradar/phase/smoothing.h"
#include "libradar/process/block_reader.h"

namespace radar {
namespace {

// Doppler: the run unwrapped in pieces, so that memory stays bounded: the segment whole, the
// rests on either side in pieces of kDopplerPiece. Each piece continues the phase where the
// last ended: the pieces meet in rest, where the nearest 2 pi k between the means of
// kDopplerJoin phases either side joins them (their noise, ~1/8 rad at 0 dB, cannot slip it).
constexpr std::size_t kDopplerPiece = std::size_t(1) << 18, kDopplerJoin = 64;

// Pass 2's chain of each receiver, fed its share of every read block: correction, low-pass
// (iq_decimation > 1), unwrapping (the tracker, or Doppler pieces), smoothing into t's paths
// at the output samples; on the way, the rest's phase sum (the reference) and, in batch mode,
// the raw phases over the motion.
struct StreamTrack {
  StreamTrack(const RecordingInfo& info, const std::vector<ReceiverCorrection>& iq, const MotionSummary& motion,
              const ProcessOptions& opt);
  void block(std::size_t k, const double* buf, std::size_t first, std::size_t count);  // buf: read block from sample `first`, all receivers
  void finish(std::size_t k);  // the recording's end: receiver k's last phases, then its absolute paths

  void rates(std::size_t rest_samples);
  void build_stages(const std::vector<ReceiverCorrection>& iq);
  void held_segment(const MotionSummary& motion);
  void take(std::size_t k, const double* ph, std::size_t count);
  void smoothed(std::size_t k, std::size_t m);
  void feed(std::size_t k, const double* ph, std::size_t count);
  template <class TrackInto>
  void track_in_place(std::size_t k, std::size_t count, TrackInto&& track_into);
  std::size_t piece_end(std::size_t n) const;
  void doppler_piece(std::size_t k);
  void unwrap(std::size_t k, const std::complex<double>* zk, std::size_t count);

  const RecordingInfo& info;
  const ProcessOptions& opt;
  Tracked t;
  std::size_t R, N, B;
  double fs;
  BedModel bed;
  double lambda;
  std::size_t Q;   // the IQ low-pass's decimation
  double fq;       // the phase rate, fs / Q
  std::size_t Dq = 1, Nq = 0, M = 0, nref = 0;  // smoother decimation, phase-rate samples, outputs, rest samples
  std::vector<IqCorrector> correctors;
  std::vector<DcDrift> drifts;
  std::vector<double> undrifted;  // one receiver's block less its offsets' drift
  std::deque<PhaseTracker> trackers;  // deques: the stages own buffers and FFTW plans, built in place
  std::deque<DecimatingSmoother> smoothers;
  std::deque<IqDecimator> lowpass;
  bool split = false;
  std::vector<double> ref, dec, re, im;
  std::vector<std::complex<double>> z, zq;
  std::vector<std::size_t> filled, seen;
  std::size_t seg0 = 0, seg1 = 0, raw_end = 0;
  std::vector<std::vector<std::complex<double>>> piece;
  std::vector<std::size_t> given;  // phase-rate samples given to unwrap
  std::vector<double> tail;        // mean of the last kDopplerJoin phases fed
  std::vector<bool> joined;        // a piece was fed: the next one joins it
  std::size_t d0 = 0, d1 = 0;
  DopplerOptions dop;
};

StreamTrack::StreamTrack(const RecordingInfo& info, const std::vector<ReceiverCorrection>& iq,
                         const MotionSummary& motion, const ProcessOptions& opt)
    : info(info), opt(opt), R(info.num_receivers()), N(info.num_samples), B(opt.read_samples),
      fs(info.sample_rate_hz), bed(BedModel::from_scene(info.scene)),
      lambda(wavelength_m(info.carrier_frequency_hz, info.scene)),
      // With an IQ low-pass the phases stream at fs / Q; the smoothing and the output follow.
      Q(opt.iq_decimation), fq(fs / double(Q)) {
  rates(motion.rest_samples);
  build_stages(iq);
  // Corrected I/Q: split into real and imaginary arrays, the phase tracker's own layout, on
  // the direct path; interleaved for the low-pass and the Doppler rung.
  split = Q == 1 && !opt.doppler;
  ref.assign(R, 0.0), dec.assign(B / Dq + 2, 0.0), re.assign(split ? B : 0, 0.0), im.assign(split ? B : 0, 0.0);
  z.resize(split ? 0 : B);
  zq.resize(Q > 1 ? std::max(lowpass[0].max_output(B), lowpass[0].max_flush()) : 0);
  filled.assign(R, 0), seen.assign(R, 0);
  t.traj.path_m.resize(M * R);
  held_segment(motion);
  piece.resize(opt.doppler ? R : 0);
  given.assign(R, 0), tail.assign(R, 0.0), joined.assign(R, false);
  // The segment takes in rests too short to be pieces of their own, and a rest's last piece
  // takes in a remainder under half a piece (a Doppler frame must fit in every piece).
  d0 = seg0 < kDopplerPiece / 2 ? 0 : seg0, d1 = Nq - seg1 < kDopplerPiece / 2 ? Nq : seg1;
  dop.sample_rate_hz = fq, dop.wavelength_m = lambda;
}

// The smoothing window, the decimations and the output count; the rest in phase-rate samples.
void StreamTrack::rates(std::size_t rest_samples) {
  t.half = std::size_t(std::lround(opt.smoothing.window_s * fq / 2));
  Dq = std::max<std::size_t>(1, opt.decimation(fs) / Q), Nq = (N + Q - 1) / Q;
  M = (Nq + Dq - 1) / Dq;
  t.decimation = Dq * Q;
  t.half *= Q;  // in full-rate samples, as the rest of the pipeline counts
  nref = std::max<std::size_t>(1, std::min(Nq, rest_samples / Q));
}

void StreamTrack::build_stages(const std::vector<ReceiverCorrection>& iq) {
  IqDecimatorOptions qo;
  qo.sample_rate_hz = fs, qo.factor = int(Q), qo.cutoff_hz = 0.2 * fq, qo.transition_hz = 0.2 * fq;
  // One filter for every receiver: its weights cost as much as smoothing a second of one receiver.
  const SavitzkyGolay sg(t.half / Q, opt.smoothing.degree);
  for (std::size_t k = 0; k < R; ++k) {
    correctors.emplace_back(iq[k]);
    drifts.push_back(iq[k].dc_drift);
    if (iq[k].dc_drift.degree > 0) undrifted.resize(2 * B);
    trackers.emplace_back(opt.phase);
    smoothers.emplace_back(sg, Dq, B);
    if (Q > 1) lowpass.emplace_back(qo);
  }
}

// The motion and kBatchRest_s of rest each side, in phase-rate samples: the batch fit's
// unsmoothed paths and the Doppler rung's I/Q, both held in memory, span it only.
void StreamTrack::held_segment(const MotionSummary& motion) {
  seg0 = std::size_t(std::max(0.0, (motion.start_time_s - kBatchRest_s) * fq));
  seg1 = std::min(Nq, std::size_t((motion.stop_time_s + kBatchRest_s) * fq) + 1);
  if (opt.batch) {
    t.raw_first = seg0, raw_end = seg1;
    t.raw.resize((raw_end - std::min(raw_end, t.raw_first)) * R), t.raw_rate_hz = fq;
  }
}

void StreamTrack::take(std::size_t k, const double* ph, std::size_t count) {  // what the phases serve besides the smoothing
  for (std::size_t n = seen[k]; n < std::min(seen[k] + count, nref); ++n) ref[k] += ph[n - seen[k]];
  if (opt.batch)
    for (std::size_t n = std::max(seen[k], t.raw_first); n < std::min(seen[k] + count, raw_end); ++n)
      t.raw[(n - t.raw_first) * R + k] = ph[n - seen[k]];
  seen[k] += count;
}

void StreamTrack::smoothed(std::size_t k, std::size_t m) {  // dec[j], j < m: receiver k's next smoothed phases
  std::vector<double>& paths = t.traj.path_m;
  for (std::size_t j = 0; j < m; ++j) paths[(filled[k] + j) * R + k] = dec[j];
  filled[k] += m;
}

void StreamTrack::feed(std::size_t k, const double* ph, std::size_t count) {
  take(k, ph, count);
  smoothed(k, smoothers[k].process(ph, count, 1, dec.data()));
}

// The tracker writes its phases straight into the smoother's buffer: no phase array, no copy.
template <class TrackInto>
void StreamTrack::track_in_place(std::size_t k, std::size_t count, TrackInto&& track_into) {
  double* ph = smoothers[k].input(count);
  track_into(ph);
  take(k, ph, count);
  smoothed(k, smoothers[k].commit(count, dec.data()));
}

std::size_t StreamTrack::piece_end(std::size_t n) const {
  if (n >= d0 && n < d1) return d1;
  const std::size_t from = n < d0 ? 0 : d1, to = n < d0 ? d0 : Nq;
  const std::size_t end = from + ((n - from) / kDopplerPiece + 1) * kDopplerPiece;
  return to - std::min(to, end) < kDopplerPiece / 2 ? to : end;
}

void StreamTrack::doppler_piece(std::size_t k) {  // the short-time spectrum's frequency picks each sample's cycle
  std::vector<double> ph(piece[k].size());
  const DopplerUnwrapSummary ds = doppler_unwrap(piece[k].data(), piece[k].size(), dop, ph.data());
  if (!ds.ok) throw ProcessingError("Doppler unwrapping: " + ds.message);
  const std::size_t J = std::min(kDopplerJoin, ph.size());
  const double head = std::accumulate(ph.begin(), ph.begin() + std::ptrdiff_t(J), 0.0) / double(J);
  const double off = joined[k] ? 2 * M_PI * std::round((tail[k] - head) / (2 * M_PI)) : 0.0;
  joined[k] = true;
  for (double& v : ph) v += off;
  for (std::size_t i = 0; i < ph.size(); i += B) feed(k, &ph[i], std::min(B, ph.size() - i));
  tail[k] = std::accumulate(ph.end() - std::ptrdiff_t(J), ph.end(), 0.0) / double(J);
  piece[k].clear();
}

void StreamTrack::unwrap(std::size_t k, const std::complex<double>* zk, std::size_t count) {
  if (!opt.doppler) {
    return track_in_place(k, count, [&](double* ph) { trackers[k].process(zk, count, 1, ph, 1); });
  }
  for (std::size_t i = 0; i < count;) {
    const std::size_t n = given[k] + i, end = std::min(count, i + (piece_end(n) - n));
    piece[k].insert(piece[k].end(), zk + i, zk + end);
    i = end;
    if (given[k] + i == piece_end(given[k] + i - 1)) doppler_piece(k);
  }
  given[k] += count;
}

void StreamTrack::block(std::size_t k, const double* buf, std::size_t first, std::size_t count) {
  std::size_t stride = 2 * R;
  const double* iq = buf + 2 * k;
  if (drifts[k].degree > 0) {  // the offsets' drift taken off first: the correctors' arithmetic stays the constant one's
    for (std::size_t n = 0; n < count; ++n) {
      double di, dq;
      drifts[k].at(double(first + n) / fs, di, dq);
      undrifted[2 * n] = iq[n * stride] - di, undrifted[2 * n + 1] = iq[n * stride + 1] - dq;
    }
    iq = undrifted.data(), stride = 2;
  }
  if (split) {
    correctors[k].apply(iq, stride, count, re.data(), im.data());
    track_in_place(k, count, [&](double* ph) { trackers[k].process(re.data(), im.data(), count, ph); });
    return;
  }
  for (std::size_t n = 0; n < count; ++n) z[n] = correctors[k](iq[n * stride], iq[n * stride + 1]);
  if (Q == 1) unwrap(k, z.data(), count);
  else unwrap(k, zq.data(), lowpass[k].process(z.data(), count, zq.data()));
}

void StreamTrack::finish(std::size_t k) {
  if (Q > 1) unwrap(k, zq.data(), lowpass[k].flush(zq.data()));
  if (opt.doppler && !piece[k].empty()) doppler_piece(k);  // a piece up to the end
  smoothed(k, smoothers[k].finish(dec.data()));
  assert(filled[k] == M);
  std::vector<double>& paths = t.traj.path_m;
  // Absolute paths: the rest phase belongs to the known initial position.
  const double rest_path = bistatic_path(info.scene.initial_position_m, info.geometry.tx, info.geometry.rx[k], bed);
  const double rk = ref[k] / double(nref);
  for (std::size_t j = 0; j < M; ++j) paths[j * R + k] = rest_path + lambda / (2 * M_PI) * (paths[j * R + k] - rk);
  for (std::size_t n = 0; n < t.raw.size() / R; ++n)
    t.raw[n * R + k] = rest_path + lambda / (2 * M_PI) * (t.raw[n * R + k] - rk);
}

// Every block of the recording through every receiver's chain of every correction set; returns
// the seconds spent waiting for the file (with a second thread, what reading ahead did not hide).
double read_all(RecordingReader& rd, std::deque<StreamTrack>& sets) {
  const StreamTrack& first = sets.front();
  BlockReader blocks(rd, 0, first.N, first.B, first.opt.threads() > 1);
  double read_s = 0;
  auto next = [&] {
    const auto t0 = std::chrono::steady_clock::now();
    const BlockReader::Block b = blocks.next();
    read_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return b;
  };
  for (BlockReader::Block blk; (blk = next()).count;) {
    if (first.opt.progress) first.opt.progress(0.4 + 0.6 * double(blk.first + blk.count) / double(first.N));
    for (StreamTrack& st : sets)
      for (std::size_t k = 0; k < st.R; ++k) st.block(k, blk.data, blk.first, blk.count);
  }
  return read_s;
}

}  // namespace

std::vector<Tracked> stream_paths(RecordingReader& rd, const RecordingInfo& info,
                                  const std::vector<std::vector<ReceiverCorrection>>& iq_sets,
                                  const MotionSummary& motion, const ProcessOptions& opt, Laps& lap) {
  std::deque<StreamTrack> sets;  // in place: each owns its stages' buffers and FFTW plans
  for (const auto& iq : iq_sets) sets.emplace_back(info, iq, motion, opt);
  const double read_s = read_all(rd, sets);
  std::vector<Tracked> out;
  for (StreamTrack& st : sets) {
    for (std::size_t k = 0; k < st.R; ++k) st.finish(k);
    Tracked t = std::move(st.t);
    t.traj.time_s.resize(st.M);
    for (std::size_t j = 0; j < st.M; ++j) t.traj.time_s[j] = double(j * t.decimation) / info.sample_rate_hz;
    t.traj.position_m.resize(st.M);
    // The rest phase's middle, where the paths are referred to the nominal wavelength.
    const double ref_time_s = 0.5 * double(st.nref * st.Q) / info.sample_rate_hz;
    t.carrier = fit_carrier_drift(t.traj, st.R, motion, ref_time_s, t.independent(), opt.carrier);
    remove_carrier_drift(t.carrier, st.R, t.traj, t.raw, t.raw_first, t.raw_rate_hz);
    out.push_back(std::move(t));
  }
  lap("phase and smoothing", "pass 2 read", read_s);
  return out;
}

void locate_paths(Tracked& t, const RecordingInfo& info, bool vertical, const ProcessOptions& opt, Laps& lap) {
  LocateOptions lo = opt.locate;
  lo.vertical = vertical;
  const Locator locator(info.geometry, BedModel::from_scene(info.scene), lo);
  t.locate = locator.locate_all(t.traj.path_m.data(), t.traj.size(), info.scene.initial_position_m,
                                t.traj.position_m.data());
  lap("locate");
}

void relocate(Tracked& t, const RecordingInfo& info, const BedModel& bed, const LocateOptions& lo,
              const LateralDrift* drift) {
  Trajectory& tr = t.traj;
  const Locator locator(info.geometry, bed, lo);
  if (!drift) {
    t.locate = locator.locate_all(tr.path_m.data(), tr.size(), info.scene.initial_position_m, tr.position_m.data());
    return;
  }
  const std::size_t R = info.num_receivers();
  LocateSummary& s = t.locate;
  s = LocateSummary{};
  s.samples = tr.size();
  double sum2 = 0;
  Vec3 p = info.scene.initial_position_m;
  for (std::size_t i = 0; i < tr.size(); ++i) {  // one sample at a time: each its own x, y
    p.head<2>() = drift->at(tr.time_s[i]);
    const LocateSummary one = locator.locate_all(&tr.path_m[i * R], 1, p, &tr.position_m[i]);
    p = tr.position_m[i];
    s.not_converged += one.not_converged, s.rank_deficient += one.rank_deficient;
    s.max_residual_m = std::max(s.max_residual_m, one.max_residual_m);
    sum2 += one.residual_rms_m * one.residual_rms_m;
  }
  s.residual_rms_m = tr.size() ? std::sqrt(sum2 / double(tr.size())) : 0.0;
}

std::vector<double> smoothed_path_sigma(const Tracked& t, const std::vector<double>& snr, double lambda, int degree) {
  const double gain = SavitzkyGolay(t.half, degree).noise_gain();
  std::vector<double> sigma;
  for (double s : snr) sigma.push_back(lambda / (2 * M_PI) / std::sqrt(2 * s) * gain);
  return sigma;
}

LateralDrift locate_on_lateral_drift(Tracked& t, const RecordingInfo& info, const std::vector<double>& snr, double lambda,
                                     const ProcessOptions& opt, double start_s, double stop_s) {
  const Trajectory& tr = t.traj;
  const std::vector<double> sigma = smoothed_path_sigma(t, snr, lambda, opt.smoothing.degree);
  const std::size_t independent = t.independent();
  // The detected start lags the release by milliseconds (a fall from rest moves slowly at
  // first) and the drift runs from the release: the free fall's vertex gives it to microseconds.
  double start = start_s;
  const ImpactResult fall = fit_impact(tr, start, info.scene, independent, opt.impact);
  const double g = fall.fitted_gravity_mps2 > 0 ? fall.fitted_gravity_mps2 : info.scene.gravity_mps2;
  if (fall.fit_samples > 0) start = std::clamp(fall.fit_end_s + fall.fit_end_velocity_mps / g, 0.0, start);
  const LateralDrift drift = fit_lateral_drift(info.geometry, tr.time_s.data(), tr.position_m.data(), tr.size(),
                                               info.scene.initial_position_m, start, stop_s, sigma.data(), independent,
                                               opt.drift, BedModel::from_scene(info.scene));
  if (!drift.ok) return drift;
  LocateOptions lo = opt.locate;
  lo.vertical = true;
  relocate(t, info, BedModel::from_scene(info.scene), lo, &drift);
  return drift;
}

}  // namespace radar
