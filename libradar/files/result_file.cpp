#include "libradar/files/result_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/recording/hdf5_io.h"

namespace radar {
namespace {

constexpr const char* kFormat = "radar-result";
constexpr long long kFormatVersion = 1;

// /iq_correction datasets and where each lives in ReceiverCorrection.
struct CorrectionField { const char* name; double ReceiverCorrection::*member; };
constexpr CorrectionField kCorrection[] = {
    {"gain", &ReceiverCorrection::gain},
    {"skew_rad", &ReceiverCorrection::skew_rad},
    {"dc_i_v", &ReceiverCorrection::dc_i_v},
    {"dc_q_v", &ReceiverCorrection::dc_q_v},
    {"amplitude_v", &ReceiverCorrection::amplitude_v},
    {"residual_rms_v", &ReceiverCorrection::residual_rms_v},
    {"arc_turns", &ReceiverCorrection::arc_turns},
    {"gain_sigma", &ReceiverCorrection::gain_sigma},
    {"skew_sigma_rad", &ReceiverCorrection::skew_sigma_rad},
    {"dc_i_sigma_v", &ReceiverCorrection::dc_i_sigma_v},
    {"dc_q_sigma_v", &ReceiverCorrection::dc_q_sigma_v}};

// The offsets' drift (DcDrift), only where one was modelled: results without stay as they were.
constexpr std::size_t kDrift = DcDrift::kMaxDegree;
void write_dc_drift(const h5::Node& g, const std::vector<ReceiverCorrection>& iq) {
  if (std::none_of(iq.begin(), iq.end(), [](const ReceiverCorrection& c) { return c.dc_drift.degree > 0; })) return;
  const std::size_t k = iq.size();
  std::vector<double> degree, span, di, dq;
  for (const ReceiverCorrection& c : iq) {
    const DcDrift& d = c.dc_drift;
    degree.push_back(d.degree);
    span.insert(span.end(), {d.t0_s, d.t1_s});
    di.insert(di.end(), d.i_v, d.i_v + kDrift);
    dq.insert(dq.end(), d.q_v, d.q_v + kDrift);
  }
  h5::write_doubles(g, "dc_drift_degree", degree.data(), {k});
  h5::write_doubles(g, "dc_drift_span_s", span.data(), {k, 2});
  h5::write_doubles(g, "dc_drift_i_v", di.data(), {k, kDrift});
  h5::write_doubles(g, "dc_drift_q_v", dq.data(), {k, kDrift});
}

void read_dc_drift(const h5::Node& g, std::vector<ReceiverCorrection>& iq) {
  if (!h5::exists(g, "dc_drift_degree")) return;
  const std::size_t k = iq.size();
  const auto degree = h5::read_doubles(g, "dc_drift_degree", {k});
  const auto span = h5::read_doubles(g, "dc_drift_span_s", {k, 2});
  const auto di = h5::read_doubles(g, "dc_drift_i_v", {k, kDrift});
  const auto dq = h5::read_doubles(g, "dc_drift_q_v", {k, kDrift});
  for (std::size_t i = 0; i < k; ++i) {
    DcDrift& d = iq[i].dc_drift;
    d.degree = static_cast<int>(std::clamp(degree[i], 0.0, double(kDrift)));
    d.t0_s = span[2 * i], d.t1_s = span[2 * i + 1];
    std::copy(&di[i * kDrift], &di[i * kDrift] + kDrift, d.i_v);
    std::copy(&dq[i * kDrift], &dq[i * kDrift] + kDrift, d.q_v);
  }
}

std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out;
  out.reserve(3 * v.size());
  for (const auto& p : v) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

std::vector<Vec3> to_vec3(const std::vector<double>& v) {
  std::vector<Vec3> out(v.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  return out;
}

void check_sizes(const ProcessResult& r) {
  const std::size_t m = r.trajectory.size(), k = r.num_receivers;
  require(r.trajectory.position_m.size() == m, "trajectory.position_m size",
          static_cast<double>(r.trajectory.position_m.size()), "trajectory.time_s.size()");
  require(r.trajectory.velocity_mps.size() == m, "trajectory.velocity_mps size",
          static_cast<double>(r.trajectory.velocity_mps.size()), "trajectory.time_s.size()");
  require(r.trajectory.path_m.size() == m * k, "trajectory.path_m size",
          static_cast<double>(r.trajectory.path_m.size()), "trajectory.time_s.size() * num_receivers");
  require(r.iq.empty() || r.iq.size() == k, "iq size", static_cast<double>(r.iq.size()), "0 or num_receivers");
}

// FNV-1a, 64 bits: a few lines, no library; it detects a changed file, it is no defence
// against someone forging one.
std::uint64_t fnv1a(const char* data, std::size_t n, std::uint64_t h = 0xcbf29ce484222325ull) {
  for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * 0x100000001b3ull;
  return h;
}

// The first and the last MiB: a re-recorded run differs in its header and in its samples'
// ends, and hashing 2 MiB costs milliseconds where the whole file could be gigabytes.
std::uint64_t hash_ends(const std::string& path, std::uintmax_t size) {
  constexpr std::uintmax_t kChunk = 1 << 20;
  std::ifstream in(path, std::ios::binary);
  std::vector<char> buf(kChunk);
  std::uint64_t h = fnv1a(nullptr, 0);
  auto take = [&](std::uintmax_t from, std::uintmax_t n) {
    in.seekg(std::streamoff(from));
    in.read(buf.data(), std::streamsize(n));
    if (std::uintmax_t(in.gcount()) != n) throw DataError(path, "cannot read it to identify it: a short read");
    h = fnv1a(buf.data(), n, h);
  };
  take(0, std::min(size, kChunk));
  if (size > kChunk) take(std::max(kChunk, size - kChunk), std::min(kChunk, size - kChunk));
  return h;
}

// What made the result (DESIGN.md §5), and the input's identity: the report and the campaign
// tell the input from another file of its name by it. No identity without a file (a result
// written from memory).
void write_provenance(const h5::Node& f, const Provenance& prov, const std::string& input_path) {
  h5::write_string_attr(f, "toolkit_version", prov.toolkit_version);
  h5::write_string_attr(f, "command_line", prov.command_line);
  h5::write_string_attr(f, "options", prov.options_json.empty() ? "{}" : prov.options_json);
  h5::write_string_attr(f, "input_file", input_path);
  std::error_code ec;
  if (input_path.empty() || !std::filesystem::is_regular_file(input_path, ec)) return;
  const InputFingerprint input = input_fingerprint(input_path);
  h5::write_int_attr(f, "input_size_bytes", static_cast<long long>(input.size_bytes));
  h5::write_string_attr(f, "input_fnv1a64_ends", input.fnv1a64_ends);
}

std::size_t read_count(const h5::Node& obj, const std::string& name) {
  const long long v = h5::read_int_attr(obj, name);
  if (v < 0) h5::fail(obj.source, h5::attr_label(obj, name), fmt::format("{}, must be >= 0", v));
  return static_cast<std::size_t>(v);
}

// /trajectory/z_error_modes_m [modes, n] from output sample z_error_first_sample on.
void write_z_error_modes(const h5::Node& t, const Trajectory& tr) {
  if (tr.z_error_modes_m.empty()) return;
  const hsize_t n = tr.z_error_modes_m.front().size();
  std::vector<double> flat;
  for (const auto& mode : tr.z_error_modes_m) flat.insert(flat.end(), mode.begin(), mode.end());
  h5::write_doubles(t, "z_error_modes_m", flat.data(), {tr.z_error_modes_m.size(), n});
  h5::write_int_attr(t, "z_error_first_sample", static_cast<long long>(tr.z_error_first));
}

void read_z_error_modes(const h5::Node& t, const std::string& path, Trajectory& tr) {
  if (!h5::exists(t, "z_error_modes_m")) return;
  std::vector<hsize_t> dims;
  const std::vector<double> flat = h5::read_doubles(t, "z_error_modes_m", {h5::kAnyDim, h5::kAnyDim}, &dims);
  tr.z_error_first = read_count(t, "z_error_first_sample");
  if (tr.z_error_first + dims[1] > tr.size())
    throw DataError(path, fmt::format("/trajectory/z_error_modes_m: {} samples from sample {} run past the trajectory's {}",
                                      dims[1], tr.z_error_first, tr.size()));
  for (hsize_t j = 0; j < dims[0]; ++j)
    tr.z_error_modes_m.emplace_back(flat.begin() + std::ptrdiff_t(j * dims[1]), flat.begin() + std::ptrdiff_t((j + 1) * dims[1]));
}

}  // namespace

InputFingerprint input_fingerprint(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw DataError(path, "cannot read it to identify it: " + ec.message());
  return {size, fmt::format("{:016x}", hash_ends(path, size))};
}

void write_result(const std::string& path, const ProcessResult& r, const Provenance& prov,
                  const std::string& input_path, bool overwrite) {
  check_sizes(r);
  AtomicFile out(path, overwrite, input_path);
  {
    h5::Node f = h5::create_file(out.temp_path(), path);
    const std::size_t m = r.trajectory.size(), k = r.num_receivers;
    h5::write_string_attr(f, "format", kFormat);
    h5::write_int_attr(f, "format_version", kFormatVersion);
    write_provenance(f, prov, input_path);
    h5::write_int_attr(f, "num_receivers", static_cast<long long>(k));
    h5::write_double_attr(f, "sample_rate_hz", r.sample_rate_hz);
    h5::write_double_attr(f, "locate_residual_rms_m", r.locate_residual_rms_m);
    h5::write_double_attr(f, "gdop_at_rest", r.gdop_at_rest);
    h5::write_string_attr(f, "motion_model", r.motion_model);
    h5::write_string_attr(f, "geometry_source", r.geometry_source);
    h5::write_double_attr(f, "vertical_reduced_chi2", r.vertical_reduced_chi2);
    h5::write_double_attr(f, "vertical_misfit_m", r.vertical_misfit_m);
    h5::write_double_attr(f, "depth_scale_sigma", r.depth_scale_sigma);
    h5::write_double_attr(f, "crb_z_sigma_m", r.crb_z_sigma_m);
    h5::write_double_attr(f, "crb_speed_sigma_mps", r.crb_speed_sigma_mps);
    if (r.lateral_drift) {
      h5::write_doubles_attr(f, "lateral_drift_mps", r.lateral_drift_mps.data(), 2);
      h5::write_doubles_attr(f, "lateral_drift_sigma_mps", r.lateral_drift_sigma_mps.data(), 2);
    }
    if (r.carrier_drift_sigma_per_s > 0) {
      h5::write_double_attr(f, "carrier_drift_per_s", r.carrier_drift_per_s);
      h5::write_double_attr(f, "carrier_drift_sigma_per_s", r.carrier_drift_sigma_per_s);
      h5::write_int_attr(f, "carrier_drift_modelled", r.carrier_drift ? 1 : 0);
    }
    if (r.bed_index > 0) {
      h5::write_double_attr(f, "bed_index", r.bed_index);
      h5::write_double_attr(f, "bed_index_sigma", r.bed_index_sigma);
    }
    std::string diag;
    for (std::size_t i = 0; i < r.diagnostics.size(); ++i) diag += (i ? "\n" : "") + r.diagnostics[i];
    h5::write_string_attr(f, "diagnostics", diag);

    {
      const h5::Node t = h5::create_group(f, "trajectory");
      h5::write_doubles(t, "time_s", r.trajectory.time_s.data(), {m});
      h5::write_doubles(t, "position_m", flatten(r.trajectory.position_m).data(), {m, 3});
      h5::write_doubles(t, "velocity_mps", flatten(r.trajectory.velocity_mps).data(), {m, 3});
      h5::write_doubles(t, "path_m", r.trajectory.path_m.data(), {m, k});
      if (!r.trajectory.position_sigma_m.empty())
        h5::write_doubles(t, "position_sigma_m", flatten(r.trajectory.position_sigma_m).data(), {m, 3});
      write_z_error_modes(t, r.trajectory);
    }
    {
      const ImpactResult& im = r.impact;
      const h5::Node g = h5::create_group(f, "impact");
      h5::write_int_attr(g, "found", im.found ? 1 : 0);
      h5::write_double_attr(g, "speed_mps", im.speed_mps);
      h5::write_double_attr(g, "speed_sigma_mps", im.speed_sigma_mps);
      h5::write_double_attr(g, "time_s", im.time_s);
      h5::write_doubles_attr(g, "position_m", im.position_m.data(), 3);
      h5::write_double_attr(g, "fit_start_s", im.fit_start_s);
      h5::write_double_attr(g, "fit_end_s", im.fit_end_s);
      h5::write_int_attr(g, "fit_samples", static_cast<long long>(im.fit_samples));
      h5::write_double_attr(g, "fit_residual_rms_m", im.fit_residual_rms_m);
      h5::write_double_attr(g, "fit_end_velocity_mps", im.fit_end_velocity_mps);
      h5::write_double_attr(g, "fit_end_velocity_sigma_mps", im.fit_end_velocity_sigma_mps);
      h5::write_double_attr(g, "fitted_gravity_mps2", im.fitted_gravity_mps2);
      h5::write_double_attr(g, "fitted_gravity_sigma_mps2", im.fitted_gravity_sigma_mps2);
      h5::write_string_attr(g, "method", im.method);
      h5::write_string_attr(g, "speed_source", im.speed_source);
      h5::write_double_attr(g, "speed_sigma_from_height_mps", im.speed_sigma_from_height_mps);
      if (im.speed_sigma_fit_mps > 0) {
        h5::write_double_attr(g, "speed_sigma_fit_mps", im.speed_sigma_fit_mps);
        h5::write_double_attr(g, "speed_sigma_from_rest_mps", im.speed_sigma_from_rest_mps);
      }
    }
    if (!r.iq.empty()) {
      const h5::Node g = h5::create_group(f, "iq_correction");
      std::vector<double> column(k);
      for (const auto& c : kCorrection) {
        for (std::size_t i = 0; i < k; ++i) column[i] = r.iq[i].*c.member;
        h5::write_doubles(g, c.name, column.data(), {k});
      }
      std::vector<std::string> methods;
      for (const auto& c : r.iq) methods.push_back(c.method);
      h5::write_strings(g, "method", methods);
      write_dc_drift(g, r.iq);
      for (std::size_t i = 0; i < k; ++i) column[i] = r.iq[i].rest_path_sigma_m;
      if (std::any_of(column.begin(), column.end(), [](double x) { return x > 0; }))
        h5::write_doubles(g, "rest_path_sigma_m", column.data(), {k});
    }
    {
      const h5::Node g = h5::create_group(f, "motion");
      h5::write_int_attr(g, "found", r.motion.found ? 1 : 0);
      h5::write_double_attr(g, "start_time_s", r.motion.start_time_s);
      h5::write_double_attr(g, "stop_time_s", r.motion.stop_time_s);
      h5::write_int_attr(g, "rest_samples", static_cast<long long>(r.motion.rest_samples));
    }
    h5::close_file(f);
  }
  out.commit();
}

ProcessResult read_result(const std::string& path) {
  const h5::Node f = h5::open_file(path);
  const std::string format = h5::read_string_attr(f, "format");
  if (format != kFormat)
    h5::fail(path, h5::attr_label(f, "format"), fmt::format("\"{}\", expected \"{}\"", format, kFormat));
  const long long version = h5::read_int_attr(f, "format_version");
  if (version != kFormatVersion)
    h5::fail(path, h5::attr_label(f, "format_version"),
             fmt::format("unsupported format_version {} (this reader knows {})", version, kFormatVersion));

  ProcessResult r;
  r.num_receivers = read_count(f, "num_receivers");
  const hsize_t k = r.num_receivers;
  r.sample_rate_hz = h5::read_double_attr(f, "sample_rate_hz");
  r.locate_residual_rms_m = h5::read_double_attr(f, "locate_residual_rms_m");
  r.gdop_at_rest = h5::read_double_attr(f, "gdop_at_rest");
  r.motion_model = h5::read_string_attr_or(f, "motion_model", "");
  r.geometry_source = h5::read_string_attr_or(f, "geometry_source", "recording");  // older results used the recording's
  r.vertical_reduced_chi2 = h5::read_double_attr_or(f, "vertical_reduced_chi2", 0.0);
  r.vertical_misfit_m = h5::read_double_attr_or(f, "vertical_misfit_m", 0.0);
  r.depth_scale_sigma = h5::read_double_attr_or(f, "depth_scale_sigma", 0.0);
  r.crb_z_sigma_m = h5::read_double_attr_or(f, "crb_z_sigma_m", 0.0);
  r.crb_speed_sigma_mps = h5::read_double_attr_or(f, "crb_speed_sigma_mps", 0.0);
  r.bed_index = h5::read_double_attr_or(f, "bed_index", 0.0);
  r.bed_index_sigma = h5::read_double_attr_or(f, "bed_index_sigma", 0.0);
  r.carrier_drift_per_s = h5::read_double_attr_or(f, "carrier_drift_per_s", 0.0);
  r.carrier_drift_sigma_per_s = h5::read_double_attr_or(f, "carrier_drift_sigma_per_s", 0.0);
  r.carrier_drift = h5::read_double_attr_or(f, "carrier_drift_modelled", 0.0) != 0;
  r.lateral_drift = h5::has_attr(f, "lateral_drift_mps");
  if (r.lateral_drift) {
    const auto v = h5::read_doubles_attr(f, "lateral_drift_mps", 2);
    const auto sd = h5::read_doubles_attr(f, "lateral_drift_sigma_mps", 2);
    r.lateral_drift_mps = Eigen::Vector2d(v[0], v[1]), r.lateral_drift_sigma_mps = Eigen::Vector2d(sd[0], sd[1]);
  }
  std::istringstream diag(h5::read_string_attr(f, "diagnostics"));
  for (std::string line; std::getline(diag, line);) r.diagnostics.push_back(line);

  const h5::Node t = h5::open_group(f, "trajectory");
  std::vector<hsize_t> dims;
  r.trajectory.time_s = h5::read_doubles(t, "time_s", {h5::kAnyDim}, &dims);
  const hsize_t m = dims[0];
  r.trajectory.position_m = to_vec3(h5::read_doubles(t, "position_m", {m, 3}));
  r.trajectory.velocity_mps = to_vec3(h5::read_doubles(t, "velocity_mps", {m, 3}));
  r.trajectory.path_m = h5::read_doubles(t, "path_m", {m, k});
  if (h5::exists(t, "position_sigma_m")) r.trajectory.position_sigma_m = to_vec3(h5::read_doubles(t, "position_sigma_m", {m, 3}));
  read_z_error_modes(t, path, r.trajectory);

  const h5::Node g = h5::open_group(f, "impact");
  ImpactResult& im = r.impact;
  im.found = h5::read_int_attr(g, "found") != 0;
  im.speed_mps = h5::read_double_attr(g, "speed_mps");
  im.speed_sigma_mps = h5::read_double_attr(g, "speed_sigma_mps");
  im.time_s = h5::read_double_attr(g, "time_s");
  const auto p = h5::read_doubles_attr(g, "position_m", 3);
  im.position_m = Vec3(p[0], p[1], p[2]);
  im.fit_start_s = h5::read_double_attr(g, "fit_start_s");
  im.fit_end_s = h5::read_double_attr(g, "fit_end_s");
  im.fit_samples = read_count(g, "fit_samples");
  im.fit_residual_rms_m = h5::read_double_attr(g, "fit_residual_rms_m");
  im.fit_end_velocity_mps = h5::read_double_attr_or(g, "fit_end_velocity_mps", 0.0);
  im.fit_end_velocity_sigma_mps = h5::read_double_attr_or(g, "fit_end_velocity_sigma_mps", 0.0);
  im.fitted_gravity_mps2 = h5::read_double_attr_or(g, "fitted_gravity_mps2", 0.0);
  im.fitted_gravity_sigma_mps2 = h5::read_double_attr_or(g, "fitted_gravity_sigma_mps2", 0.0);
  im.method = h5::read_string_attr(g, "method");
  // Results written before the source was recorded: their method said it.
  const bool from_rest = im.method.rfind("from rest", 0) == 0;
  im.speed_source = h5::read_string_attr_or(g, "speed_source", !im.found ? "" : from_rest ? "declared_height" : "fit");
  im.speed_sigma_from_height_mps = h5::read_double_attr_or(g, "speed_sigma_from_height_mps", 0.0);
  im.speed_sigma_fit_mps = h5::read_double_attr_or(g, "speed_sigma_fit_mps", 0.0);
  im.speed_sigma_from_rest_mps = h5::read_double_attr_or(g, "speed_sigma_from_rest_mps", 0.0);

  if (h5::exists(f, "iq_correction")) {
    const h5::Node c = h5::open_group(f, "iq_correction");
    r.iq.resize(k);
    for (const auto& field : kCorrection) {
      const auto column = h5::read_doubles(c, field.name, {k});
      for (std::size_t i = 0; i < k; ++i) r.iq[i].*field.member = column[i];
    }
    const auto methods = h5::read_strings(c, "method", k);
    for (std::size_t i = 0; i < k; ++i) r.iq[i].method = methods[i];
    read_dc_drift(c, r.iq);
    if (h5::exists(c, "rest_path_sigma_m")) {
      const auto column = h5::read_doubles(c, "rest_path_sigma_m", {k});
      for (std::size_t i = 0; i < k; ++i) r.iq[i].rest_path_sigma_m = column[i];
    }
  }

  const h5::Node mo = h5::open_group(f, "motion");
  r.motion.found = h5::read_int_attr(mo, "found") != 0;
  r.motion.start_time_s = h5::read_double_attr(mo, "start_time_s");
  r.motion.stop_time_s = h5::read_double_attr(mo, "stop_time_s");
  r.motion.rest_samples = read_count(mo, "rest_samples");
  return r;
}

void write_trajectory_csv(const std::string& path, const ProcessResult& r, const std::string& input_path,
                          bool overwrite) {
  check_sizes(r);
  AtomicFile out(path, overwrite, input_path);
  std::FILE* fp = std::fopen(out.temp_path().c_str(), "w");
  if (!fp) throw DataError(path, std::string("cannot create ") + out.temp_path() + ": " + std::strerror(errno));
  const std::size_t k = r.num_receivers;
  fmt::memory_buffer buf;
  fmt::format_to(std::back_inserter(buf), "time_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps");
  for (std::size_t i = 0; i < k; ++i) fmt::format_to(std::back_inserter(buf), ",path{}_m", i);
  buf.push_back('\n');
  bool ok = true;
  const auto& tr = r.trajectory;
  for (std::size_t n = 0; n < tr.size() && ok; ++n) {
    // Time to 12 digits: an hour at 200 kHz still resolves single samples (5 us in 3600 s);
    // 9 digits keep lengths to a nanometre per metre, below any radar's resolution.
    const Vec3& p = tr.position_m[n];
    const Vec3& v = tr.velocity_mps[n];
    fmt::format_to(std::back_inserter(buf), "{:.12g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}", tr.time_s[n],
                   p.x(), p.y(), p.z(), v.x(), v.y(), v.z());
    for (std::size_t i = 0; i < k; ++i) fmt::format_to(std::back_inserter(buf), ",{:.9g}", tr.path_m[n * k + i]);
    buf.push_back('\n');
    if (buf.size() > (1u << 16)) {  // bounded buffer: trajectories may have millions of rows
      ok = std::fwrite(buf.data(), 1, buf.size(), fp) == buf.size();
      buf.clear();
    }
  }
  ok = ok && std::fwrite(buf.data(), 1, buf.size(), fp) == buf.size();
  const int saved = errno;
  ok = (std::fclose(fp) == 0) && ok;
  if (!ok) throw DataError(path, std::string("cannot write (disk full?): ") + std::strerror(saved));
  out.commit();
}

std::vector<ReceiverCorrection> read_iq_corrections(const std::string& path) {
  ProcessResult r = read_result(path);
  if (r.iq.empty()) throw DataError(path, "/iq_correction: no IQ corrections in this result");
  return std::move(r.iq);
}

}  // namespace radar
