#include "libradar/files/inspect.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iterator>

#include "libradar/base/errors.h"
#include "libradar/files/result_file.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording.h"

namespace radar {
namespace {

constexpr std::size_t kBlock = 4096;       // samples per read
constexpr std::size_t kMaxBlocks = 256;    // the SNR pass reads at most kBlock * kMaxBlocks samples
constexpr double kRestWindow_s = 0.02;     // assumed at rest from the first sample

template <typename... Args>
void line(std::string& s, const char* label, fmt::format_string<Args...> f, Args&&... args) {
  fmt::format_to(std::back_inserter(s), "{:<14}", label);
  fmt::format_to(std::back_inserter(s), f, std::forward<Args>(args)...);
  s += '\n';
}

std::string vec(const Vec3& v) { return fmt::format("({:.4f}, {:.4f}, {:.4f}) m", v.x(), v.y(), v.z()); }

// "" when every chunk of /iq was written. A dataset extended but not filled (a writer that
// died, a careless h5py script) reads back as zeros without any error: only the storage shows it.
std::string storage_problem(const std::string& path) {
  const h5::Node f = h5::open_file(path);
  const h5::Node iq = h5::open_dataset(f, "iq");
  const auto dims = h5::dataset_shape(iq);
  const h5::Handle dcpl(H5Dget_create_plist(iq.id()), H5Pclose);
  const h5::Handle type(H5Dget_type(iq.id()), H5Tclose);
  hsize_t points = 1;
  for (hsize_t d : dims) points *= d;
  if (points == 0) return "";
  if (H5Pget_layout(dcpl.id()) == H5D_CHUNKED) {
    hsize_t chunk[3] = {1, 1, 1}, expected = 1, found = 0;
    H5Pget_chunk(dcpl.id(), 3, chunk);
    for (int i = 0; i < 3; ++i) expected *= (dims[i] + chunk[i] - 1) / chunk[i];
    const h5::Handle space(H5Dget_space(iq.id()), H5Sclose);
    if (H5Dget_num_chunks(iq.id(), space.id(), &found) < 0) return "cannot count the chunks of /iq";
    if (found < expected) return fmt::format("{} of {} chunks of /iq were never written (they read as zeros)", expected - found, expected);
    return "";
  }
  const hsize_t bytes = H5Dget_storage_size(iq.id()), want = points * H5Tget_size(type.id());
  return bytes < want ? fmt::format("/iq holds {} of {} bytes", bytes, want) : "";
}

struct ReceiverStats {
  // Rest segment, relative to its first sample so that the sums do not cancel.
  double i0 = 0, q0 = 0, si = 0, sq = 0, pi = 0, pq = 0;
  double sdi = 0, sdi2 = 0, sdq = 0, sdq2 = 0;
  std::size_t n_rest = 0;
  // Kasa circle fit around the rest point: u^2 + v^2 = 2a u + 2b v + c.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atz = Eigen::Vector3d::Zero();
  double r2 = 0;
  std::size_t n_fit = 0;
};

std::string snr_report(RecordingReader& rd) {
  const RecordingInfo& info = rd.info();
  const std::size_t N = info.num_samples, R = info.num_receivers();
  const std::size_t n_rest = std::min<std::size_t>(N, static_cast<std::size_t>(std::lround(kRestWindow_s * info.sample_rate_hz)));
  if (n_rest < 16) return "              too short for an estimate (needs 16 samples in the first 20 ms)\n";
  std::vector<double> buf(kBlock * R * 2);
  std::vector<ReceiverStats> st(R);

  for (std::size_t first = 0; first < n_rest; first += kBlock) {
    const std::size_t count = std::min(kBlock, n_rest - first);
    rd.read(first, count, buf.data());
    for (std::size_t n = 0; n < count; ++n)
      for (std::size_t k = 0; k < R; ++k) {
        ReceiverStats& s = st[k];
        const double I = buf[(n * R + k) * 2], Q = buf[(n * R + k) * 2 + 1];
        if (first + n == 0) s.i0 = I, s.q0 = Q;
        if (first + n > 0) {
          const double di = I - s.pi, dq = Q - s.pq;
          s.sdi += di, s.sdi2 += di * di, s.sdq += dq, s.sdq2 += dq * dq;
        }
        s.si += I - s.i0, s.sq += Q - s.q0, s.pi = I, s.pq = Q;
      }
  }
  std::vector<double> rest_i(R), rest_q(R), sigma(R);
  for (std::size_t k = 0; k < R; ++k) {
    const ReceiverStats& s = st[k];
    const double m = static_cast<double>(n_rest - 1);
    const double vdi = s.sdi2 / m - (s.sdi / m) * (s.sdi / m), vdq = s.sdq2 / m - (s.sdq / m) * (s.sdq / m);
    rest_i[k] = s.i0 + s.si / n_rest;
    rest_q[k] = s.q0 + s.sq / n_rest;
    // A difference of two samples carries twice the per-component noise variance, and the
    // slow rest signal cancels in it; average over I and Q.
    sigma[k] = std::sqrt(std::max(0.0, (vdi + vdq) / 4.0));
  }

  // The amplitude is the radius of the I/Q circle traced while moving. A circle fit, not the
  // RMS radius around the mean: the rest clusters at both ends pull the mean off the centre.
  const std::size_t total_blocks = (N + kBlock - 1) / kBlock;
  const std::size_t use_blocks = std::min(total_blocks, kMaxBlocks);
  for (std::size_t j = 0; j < use_blocks; ++j) {
    const std::size_t first = (j * total_blocks / use_blocks) * kBlock, count = std::min(kBlock, N - first);
    rd.read(first, count, buf.data());
    for (std::size_t n = 0; n < count; ++n)
      for (std::size_t k = 0; k < R; ++k) {
        const double u = buf[(n * R + k) * 2] - rest_i[k], v = buf[(n * R + k) * 2 + 1] - rest_q[k];
        if (!std::isfinite(u) || !std::isfinite(v)) continue;
        const Eigen::Vector3d a(u, v, 1.0);
        ReceiverStats& s = st[k];
        s.ata += a * a.transpose();
        s.atz += a * (u * u + v * v);
        s.r2 += u * u + v * v;
        ++s.n_fit;
      }
  }
  std::string out;
  for (std::size_t k = 0; k < R; ++k) {
    const ReceiverStats& s = st[k];
    std::string amp = "no motion beyond the noise: amplitude unknown";
    const double spread = s.n_fit ? std::sqrt(s.r2 / s.n_fit) : 0.0;
    if (spread > 10 * sigma[k] && sigma[k] > 0) {
      // Normal equations are safe here: the data are centred on the rest point, which lies on
      // the circle, so all three unknowns are of the order of the amplitude.
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s.ata);
      const Eigen::Vector3d ev = eig.eigenvalues();  // ascending
      if (eig.info() == Eigen::Success && ev(0) > 1e-12 * ev(2)) {
        const Eigen::Matrix3d& V = eig.eigenvectors();
        const Eigen::Vector3d x = V * (V.transpose() * s.atz).cwiseQuotient(ev);
        const double a = x(0) / 2, b = x(1) / 2, radius = std::sqrt(std::max(0.0, x(2) + a * a + b * b));
        amp = fmt::format("amplitude ~{:.4g} V, SNR ~{:.1f} dB", radius, 10 * std::log10(radius * radius / (2 * sigma[k] * sigma[k])));
      }
    }
    fmt::format_to(std::back_inserter(out), "              rx{}: rest (I, Q) = ({:.5g}, {:.5g}) V, noise sigma {:.3g} V, {}\n",
                   k, rest_i[k], rest_q[k], sigma[k], amp);
  }
  return out;
}

// Samples that never arrived, written as zeros (docs/format.md /gaps): the count, then the
// first few, since a bad link may leave thousands.
std::string gaps_report(const RecordingInfo& info) {
  constexpr std::size_t kListed = 10;
  std::string s;
  line(s, "gaps", "{} ({} samples missing, stored as zeros)", info.gaps.size(), info.missing_samples());
  for (std::size_t i = 0; i < std::min(kListed, info.gaps.size()); ++i)
    line(s, "", "samples {} .. {} (t = {:.6f} s, {} missing)", info.gaps[i].file_index,
         info.gaps[i].file_index + info.gaps[i].missing - 1, info.gaps[i].file_index / info.sample_rate_hz,
         info.gaps[i].missing);
  if (info.gaps.size() > kListed) line(s, "", "... and {} more", info.gaps.size() - kListed);
  return s;
}

std::size_t count_non_finite(RecordingReader& rd, std::size_t first, std::size_t count) {
  const std::size_t R = rd.info().num_receivers();
  std::vector<double> buf(kBlock * R * 2);
  std::size_t bad = 0;
  for (std::size_t done = 0; done < count; done += kBlock) {
    const std::size_t c = std::min(kBlock, count - done);
    rd.read(first + done, c, buf.data());
    bad += static_cast<std::size_t>(std::count_if(buf.begin(), buf.begin() + c * R * 2, [](double x) { return !std::isfinite(x); }));
  }
  return bad;
}

std::string describe_recording(const std::string& path) {
  RecordingReader rd(path);
  const RecordingInfo& info = rd.info();
  const Scene& sc = info.scene;
  const std::size_t N = info.num_samples, R = info.num_receivers();
  std::string s;
  line(s, "recording", "{}", path);
  std::string problem = storage_problem(path);
  const std::size_t edge = std::min(N, info.chunk_samples);
  const std::size_t bad = count_non_finite(rd, 0, edge) + count_non_finite(rd, N - edge, edge);
  if (bad) problem += fmt::format("{}{} non-finite values in the first and last chunk", problem.empty() ? "" : "; ", bad);
  if (!info.complete && !info.incomplete_reason.empty())
    problem = fmt::format("the recording ended on an error: {} ({} samples){}{}", info.incomplete_reason, N,
                          problem.empty() ? "" : "; ", problem);
  else if (!info.complete)
    problem = fmt::format("the recording was interrupted or is still being written ({} samples up to the last flush){}{}",
                          N, problem.empty() ? "" : "; ", problem);
  line(s, "format", "radar-iq v1, {}", problem.empty() ? std::string("complete") : "INCOMPLETE: " + problem);
  line(s, "samples", "N = {}, {:.6g} s at {:.6g} Hz, R = {} receivers", N, info.duration_s(), info.sample_rate_hz, R);
  if (info.sample_type == SampleType::Int16)
    line(s, "sample type", "int16, scale {:.6g} V/count (full scale {:.4g} V)", info.scale, 32767 * info.scale);
  else
    line(s, "sample type", "float32");
  line(s, "carrier", "{:.6g} GHz, wavelength {:.4f} mm in air (n = {})", info.carrier_frequency_hz / 1e9,
       1e3 * wavelength_m(info.carrier_frequency_hz, sc), sc.refractive_index);
  line(s, "start time", "{}", info.start_time);
  if (info.stream_first_index) line(s, "stream", "file sample 0 is stream sample {}", info.stream_first_index);
  if (!info.gaps.empty()) s += gaps_report(info);
  if (!info.description.empty()) line(s, "description", "{}", info.description);
  line(s, "geometry", "tx  {}, {:.4f} m from the initial position", vec(info.geometry.tx),
       (info.geometry.tx - sc.initial_position_m).norm());
  for (std::size_t k = 0; k < R; ++k)
    line(s, "", "rx{} {}, {:.4f} m from the initial position", k, vec(info.geometry.rx[k]),
         (info.geometry.rx[k] - sc.initial_position_m).norm());
  line(s, "scene", "initial position {} (height +- {:.2g} mm), bed surface z = {:.4f} m", vec(sc.initial_position_m),
       1e3 * sc.initial_position_sigma_m, sc.bed_surface_z_m);
  line(s, "", "projectile radius {:.4g} m, mass {:.4g} kg{}, g = {:.4g} m/s^2", sc.projectile_radius_m,
       sc.mass_kg(), sc.projectile_mass_kg > 0 ? "" : " (steel sphere)", sc.gravity_mps2);
  line(s, "", "bed radius {:.4g} m, depth {:.4g} m, index {:.4g}{}, drag length {:.4g} m", sc.bed_radius_m,
       sc.bed_depth_m, sc.bed_refractive_index, sc.models_bed() ? "" : " (not modelled)", sc.drag_length_m);
  line(s, "provenance", "{}", info.writer_version.empty() ? "none (written by another tool)"
                                                           : "toolkit " + info.writer_version + ": " + info.writer_command_line);
  line(s, "truth", "{}", info.has_truth ? "present (simulated)" : "absent");
  line(s, "snr", "noise from the first 20 ms (assumed at rest), amplitude from a circle fit of {}",
       N <= kBlock * kMaxBlocks ? "all samples" : "evenly spaced blocks");
  s += snr_report(rd);
  return s;
}

std::string describe_result(const std::string& path) {
  const ProcessResult r = read_result(path);
  const h5::Node f = h5::open_file(path);
  std::string s;
  line(s, "result", "{}", path);
  line(s, "format", "radar-result v1, toolkit {}", h5::read_string_attr_or(f, "toolkit_version", "?"));
  line(s, "command", "{}", h5::read_string_attr_or(f, "command_line", ""));
  line(s, "input", "{}", h5::read_string_attr_or(f, "input_file", ""));
  line(s, "geometry", "{}", r.geometry_source == "recording" ? "the recording's" : "from " + r.geometry_source);
  line(s, "options", "{}", h5::read_string_attr_or(f, "options", ""));
  line(s, "receivers", "{} at {:.6g} Hz", r.num_receivers, r.sample_rate_hz);
  const Trajectory& t = r.trajectory;
  if (t.size())
    line(s, "trajectory", "{} points, t = {:.6g} .. {:.6g} s", t.size(), t.time_s.front(), t.time_s.back());
  else
    line(s, "trajectory", "empty");
  const ImpactResult& im = r.impact;
  if (im.found) {
    line(s, "impact", "{:.5g} +- {:.2g} m/s at t = {:.6g} s, position {}", im.speed_mps, im.speed_sigma_mps, im.time_s, vec(im.position_m));
    if (im.speed_source == "declared_height")
      line(s, "", "speed source declared_height: {}; not measured", im.method);
    else
      line(s, "", "speed source {}: {}: window {:.6g} .. {:.6g} s, {} samples, residual RMS {:.3g} m", im.speed_source,
           im.method, im.fit_start_s, im.fit_end_s, im.fit_samples, im.fit_residual_rms_m);
    line(s, "", "the declared release height's uncertainty alone: +- {:.2g} m/s{}", im.speed_sigma_from_height_mps,
         im.speed_source == "declared_height" ? "" : " (not in the fit's sigma)");
  } else {
    line(s, "impact", "not found{}", im.method.empty() ? "" : " (" + im.method + ")");
  }
  if (r.motion.found)
    line(s, "motion", "{:.6g} .. {:.6g} s, {} rest samples before it", r.motion.start_time_s, r.motion.stop_time_s, r.motion.rest_samples);
  else
    line(s, "motion", "not found");
  line(s, "locate", "{} motion, path residual RMS {:.3g} m, GDOP at rest {:.3g}", r.motion_model,
       r.locate_residual_rms_m, r.gdop_at_rest);
  line(s, "vertical fit", "reduced chi-square {:.3g}, path misfit {:.3g} um", r.vertical_reduced_chi2,
       1e6 * r.vertical_misfit_m);
  line(s, "bounds", "Cramer-Rao: height of one sample {:.3g} mm; impact speed {:.2g} m/s{}", 1e3 * r.crb_z_sigma_m,
       r.crb_speed_sigma_mps,
       r.crb_speed_sigma_mps > 0 && r.impact.speed_sigma_mps > 0
           ? fmt::format(" (efficiency bound / sigma = {:.2f})", r.crb_speed_sigma_mps / r.impact.speed_sigma_mps)
           : std::string());
  if (!r.iq.empty()) {
    line(s, "iq correction", "per receiver, 1-sigma after +-");
    line(s, "", "{:>3} {:>17} {:>17} {:>10} {:>10} {:>10} {:>10} {:>6}  method", "rx", "gain", "skew [deg]",
         "dc_i [V]", "dc_q [V]", "ampl [V]", "resid [V]", "turns");
    const double deg = 180.0 / M_PI;
    for (std::size_t k = 0; k < r.iq.size(); ++k) {
      const ReceiverCorrection& c = r.iq[k];
      line(s, "", "{:>3} {:>8.5f} +-{:<7.2g} {:>8.4f} +-{:<7.2g} {:>10.4g} {:>10.4g} {:>10.4g} {:>10.3g} {:>6.2f}  {}", k, c.gain,
           c.gain_sigma, c.skew_rad * deg, c.skew_sigma_rad * deg, c.dc_i_v, c.dc_q_v, c.amplitude_v, c.residual_rms_v,
           c.arc_turns, c.method);
    }
  }
  line(s, "diagnostics", "{}", r.diagnostics.empty() ? "none" : "");
  for (const auto& d : r.diagnostics) s += "  - " + d + "\n";
  return s;
}

}  // namespace

std::string describe_file(const std::string& path) {
  std::string format;
  {
    const h5::Node f = h5::open_file(path);
    format = h5::read_string_attr(f, "format");
  }
  if (format == "radar-iq") return describe_recording(path);
  if (format == "radar-result") return describe_result(path);
  h5::fail(path, "root attribute format", fmt::format("\"{}\" is neither radar-iq nor radar-result", format));
}

}  // namespace radar
