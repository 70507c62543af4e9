#include "daq/dashboard_model.h"

#include <fmt/format.h>

#include <cmath>

#include "libradar/base/errors.h"
#include "libradar/process/online_recording.h"

namespace radar::daq {

using json = nlohmann::json;

void DashboardModelOptions::validate() const {
  require(trail_s >= 1e-3 && trail_s <= 10, "dashboard.trail_s", trail_s, "in [1e-3, 10] s");
  require(trail_points >= 16 && trail_points <= 4096, "dashboard.trail_points", double(trail_points), "in [16, 4096]");
  require(ellipse_points >= 8 && ellipse_points <= 1024, "dashboard.ellipse_points", double(ellipse_points), "in [8, 1024]");
  require(history_rate_hz >= 1 && history_rate_hz <= 1e5, "dashboard.history_rate_hz", history_rate_hz, "in [1, 1e5] Hz");
  require(history_s >= 0.1 && history_s <= 60, "dashboard.history_s", history_s, "in [0.1, 60] s");
  tracker.validate();
}

namespace {

std::size_t stride(double fs, double rate_hz) { return std::max<std::size_t>(1, std::size_t(std::llround(fs / rate_hz))); }

// Rounded for the wire: JSON prints the shortest decimal that reads back the same double, so
// 0.29247 takes 7 characters where the float 0.29247 widened to double takes 19. 10 uV is a
// thousandth of the noise of a typical receiver; 0.1 um a hundredth of the position's.
double volts_q(double v) { return std::round(v * 1e5) / 1e5; }
double mm_q(double v) { return std::round(v * 1e4) / 1e4; }

// The fitted ellipse in raw volts (DESIGN.md §3): I = I0 + A cos phi, Q = Q0 + g A sin(phi + psi).
json ellipse(const ReceiverCorrection& c, std::size_t n) {
  json pts = json::array();
  for (std::size_t j = 0; j <= n; ++j) {
    const double phi = 2 * M_PI * double(j) / double(n);
    pts.push_back(volts_q(c.dc_i_v + c.amplitude_v * std::cos(phi)));
    pts.push_back(volts_q(c.dc_q_v + c.gain * c.amplitude_v * std::sin(phi + c.skew_rad)));
  }
  return pts;
}

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

DashboardModel::DashboardModel(const DashboardModelOptions& opt, const StreamInfo& info, std::string peer)
    : opt_((opt.validate(), opt)),
      info_(info),
      peer_(std::move(peer)),
      R_(info.num_receivers()),
      fs_(info.recording.sample_rate_hz),
      tracker_(opt.tracker, info.recording),
      trail_stride_(stride(fs_, double(opt.trail_points) / opt.trail_s)),
      trail_(opt.trail_points * R_ * 2),
      history_stride_(stride(fs_, opt.history_rate_hz)),
      history_len_(std::size_t(std::ceil(opt.history_s * fs_ / double(history_stride_)))),
      history_cols_(4 + R_),
      history_(history_len_ * history_cols_),
      path_ref_(R_, 0.0) {
  volts_.reserve(info.block_samples * R_ * 2);
}

void DashboardModel::on_block(const Block& b) {
  if (ended_) return;
  if (!have_block_ || b.sequence != prev_sequence_ + 1 || b.first_index != next_first_) {
    if (have_block_) ++gaps_;  // unwrapping cannot cross lost samples: the tracker starts again
    tracker_.reset(b.first_index);
  }
  have_block_ = true;
  prev_sequence_ = b.sequence, next_first_ = b.first_index + b.num_samples;
  volts_.resize(std::size_t(b.num_samples) * R_ * 2);
  to_volts(info_, b, volts_.data());
  for (std::size_t n = 0; n < b.num_samples; ++n, ++trail_phase_) {
    if (trail_phase_ % trail_stride_) continue;
    for (std::size_t c = 0; c < 2 * R_; ++c) trail_[trail_next_ * 2 * R_ + c] = volts_[n * 2 * R_ + c];
    trail_next_ = (trail_next_ + 1) % opt_.trail_points;
    trail_count_ = std::min(trail_count_ + 1, opt_.trail_points);
  }
  tracker_.process(volts_.data(), b.num_samples, out_);
  newest_end_ns_ = b.timestamp_ns + std::llround(1e9 * b.num_samples / fs_);
  ++blocks_, samples_ += b.num_samples;
  take(out_);
}

void DashboardModel::on_end(const std::string& reason) {
  if (ended_) return;
  ended_ = true, end_reason_ = reason;
  tracker_.finish(out_);
  take(out_);
}

void DashboardModel::take(const OnlineOutput& out) {
  if (out_.drops != path_ref_drop_ && !out.positions.empty()) {
    path_ref_drop_ = out_.drops;  // a new drop's first position: at rest, the paths' reference
    for (std::size_t k = 0; k < R_; ++k) path_ref_[k] = out.paths_m[k];
  }
  for (std::size_t j = 0; j < out.positions.size(); ++j) {
    const OnlinePosition& p = out.positions[j];
    if (p.index % history_stride_) continue;
    double* row = &history_[(history_total_ % history_len_) * history_cols_];
    row[0] = p.time_s;
    for (int a = 0; a < 3; ++a) row[1 + a] = 1e3 * p.position_m[a];
    for (std::size_t k = 0; k < R_; ++k) row[4 + k] = 1e3 * (out.paths_m[j * R_ + k] - path_ref_[k]);
    ++history_total_;
  }
  for (const OnlineDrop& d : out.finished) {
    ++drops_finished_;
    tracked_ += d.tracked;
    if (d.tracked) last_iq_ = d.iq;
    last_drop_ = {{"number", d.number}, {"tracked", d.tracked}, {"text", describe(d, fs_)},
                  {"start_s", double(d.start_index) / fs_}, {"stop_s", double(d.stop_index) / fs_},
                  {"iq_fit", d.iq_fit}, {"impact_found", d.impact.found}};
    if (d.impact.found)
      last_drop_.update({{"impact_speed_mps", d.impact.speed_mps}, {"impact_speed_sigma_mps", d.impact.speed_sigma_mps},
                         {"impact_time_s", d.impact.time_s}});
  }
}

json DashboardModel::history(std::size_t from) const {
  const std::uint64_t first = history_total_ > history_len_ ? history_total_ - history_len_ : 0;
  json t = json::array(), x = json::array(), y = json::array(), z = json::array(), paths = json::array();
  for (std::size_t k = 0; k < R_; ++k) paths.push_back(json::array());
  for (std::uint64_t i = std::max<std::uint64_t>(from, first); i < history_total_; ++i) {
    const double* row = &history_[(i % history_len_) * history_cols_];
    t.push_back(std::round(row[0] * 1e6) / 1e6), x.push_back(mm_q(row[1])), y.push_back(mm_q(row[2])), z.push_back(mm_q(row[3]));
    for (std::size_t k = 0; k < R_; ++k) paths[k].push_back(mm_q(row[4 + k]));
  }
  return {{"t_s", t}, {"x_mm", x}, {"y_mm", y}, {"z_mm", z}, {"path_mm", paths}};
}

json DashboardModel::state(std::int64_t now_ns) const {
  const RecordingInfo& r = info_.recording;
  const bool int16 = r.sample_type == SampleType::Int16;
  const double full_scale = int16 ? 32768 * r.scale : 1.0;
  json receivers = json::array();
  for (std::size_t k = 0; k < R_; ++k) {
    const OnlineReceiver x = k < out_.receivers.size() ? out_.receivers[k] : OnlineReceiver{};
    json trail = json::array();
    for (std::size_t j = 0; j < trail_count_; ++j) {
      const std::size_t slot = (trail_next_ + opt_.trail_points - trail_count_ + j) % opt_.trail_points;
      trail.push_back(volts_q(trail_[(slot * R_ + k) * 2])), trail.push_back(volts_q(trail_[(slot * R_ + k) * 2 + 1]));
    }
    receivers.push_back({{"level_v", x.level_v},
                         {"level_db", finite_or_null(x.level_v > 0 ? 20 * std::log10(x.level_v / full_scale) : NAN)},
                         {"amplitude_v", x.amplitude_v},
                         {"fitted", x.fitted},
                         {"fit_residual", x.fit_residual},
                         {"arc_turns", x.arc_turns},
                         {"snr_db", x.snr_db},
                         {"path_change_mm", 1e3 * x.path_change_m},
                         {"trail", trail},
                         {"ellipse", k < last_iq_.size() ? ellipse(last_iq_[k], opt_.ellipse_points) : json(nullptr)}});
  }
  json tracker = {{"state", to_string(out_.state)},
                  {"message", out_.message},
                  {"motion_model", tracker_.motion_model()},
                  {"drops", out_.drops},
                  {"tracked", tracked_},
                  {"have_position", out_.have_position},
                  {"tracking_delay_ms", 1e3 * double(out_.max_tracking_delay_samples) / fs_}};
  if (out_.have_position)
    tracker.update({{"position_mm", {1e3 * out_.position_m.x(), 1e3 * out_.position_m.y(), 1e3 * out_.position_m.z()}},
                    {"speed_mps", out_.speed_mps}});
  json stream = {{"source", info_.source},
                 {"peer", peer_},
                 {"sample_rate_hz", fs_},
                 {"receivers", R_},
                 {"sample_type", int16 ? "int16" : "float32"},
                 {"blocks", blocks_},
                 {"samples", samples_},
                 {"gaps", gaps_},
                 {"server_dropped", server_dropped_},
                 {"latency_ms", have_block_ ? json(1e-6 * double(now_ns - newest_end_ns_)) : json(nullptr)},
                 {"ended", ended_},
                 {"end_reason", end_reason_}};
  return {{"stream", stream}, {"tracker", tracker}, {"receivers", receivers}, {"last_drop", last_drop_}};
}

json DashboardModel::tick(std::int64_t now_ns) {
  json j = state(now_ns);
  j["type"] = "tick";
  j["history"] = history(history_ticked_);
  history_ticked_ = history_total_;
  return j;
}

json DashboardModel::full(std::int64_t now_ns) const {
  json j = state(now_ns);
  j["type"] = "history";
  j["history"] = history(0);
  return j;
}

}  // namespace radar::daq
