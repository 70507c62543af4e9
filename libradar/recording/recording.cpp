#include "libradar/recording/recording.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording_layout.h"
#include "libradar/base/version.h"

namespace radar {
using namespace detail;
namespace {

std::vector<Vec3> to_vec3(const std::vector<double>& v) {
  std::vector<Vec3> out(v.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  return out;
}

void read_receiver_constants(const h5::Node& scene, std::size_t receivers, Scene& sc) {
  const bool gain = h5::has_attr(scene, kConstantsGain), skew = h5::has_attr(scene, kConstantsSkew);
  if (!gain && !skew) return;
  if (gain != skew)
    h5::fail(scene.source, h5::attr_label(scene, gain ? kConstantsSkew : kConstantsGain),
             fmt::format("missing (needed with {})", gain ? kConstantsGain : kConstantsSkew));
  const auto g = h5::read_doubles_attr(scene, kConstantsGain, receivers);
  const auto s = h5::read_doubles_attr(scene, kConstantsSkew, receivers);
  sc.receiver_constants.assign(receivers, std::nullopt);
  for (std::size_t k = 0; k < receivers; ++k) {
    if (std::isnan(g[k]) != std::isnan(s[k]))
      h5::fail(scene.source, h5::attr_label(scene, std::isnan(g[k]) ? kConstantsGain : kConstantsSkew),
               fmt::format("receiver {}: NaN (estimate) in one of gain and skew only", k));
    if (!std::isnan(g[k])) sc.receiver_constants[k] = ReceiverConstants{g[k], s[k] * M_PI / 180};
  }
}

struct TruthField { const char* name; double Truth::*member; };
constexpr TruthField kTruthScalars[] = {
    {"release_time_s", &Truth::release_time_s}, {"contact_time_s", &Truth::contact_time_s},
    {"stop_time_s", &Truth::stop_time_s},       {"impact_speed_mps", &Truth::impact_speed_mps},
    {"z_max_m", &Truth::z_max_m},               {"gamma_kg_per_m", &Truth::gamma_kg_per_m},
    {"kappa_n_per_m", &Truth::kappa_n_per_m}};

struct TruthArray { const char* name; std::vector<double> Truth::*member; };
constexpr TruthArray kTruthPerReceiver[] = {
    {"gain", &Truth::gain},       {"skew_rad", &Truth::skew_rad},       {"dc_i_v", &Truth::dc_i_v},
    {"dc_q_v", &Truth::dc_q_v},   {"amplitude_v", &Truth::amplitude_v}, {"snr_db", &Truth::snr_db},
    {"phase0_rad", &Truth::phase0_rad}};

}  // namespace

Provenance Provenance::current(const std::string& command_line, const std::string& options_json) {
  return Provenance{toolkit_version_with_commit(), command_line, options_json};
}

std::uint64_t RecordingInfo::missing_samples() const {
  std::uint64_t n = 0;
  for (const auto& g : gaps) n += g.missing;
  return n;
}

void RecordingInfo::validate() const {
  Setup::validate("");
  if (sample_type == SampleType::Int16)
    require(std::isfinite(scale) && scale > 0, "scale", scale, "> 0 V/count for int16 samples");
  require(chunk_samples >= 1, "chunk_samples", static_cast<double>(chunk_samples), ">= 1");
}

// ---------------------------------------------------------------------------------------- reader

struct RecordingReader::Impl {
  std::string path;
  RecordingInfo info;
  h5::Node file, iq;
  h5::Handle file_space;
  std::vector<float> f32;  // scratch, sized to the largest request so far
  std::vector<std::int16_t> i16;
  bool bridging = false;  // bridge_non_finite_runs() was called
  std::size_t max_bridged = 0;
  std::set<BridgedRun> bridged;
};

namespace {

void read_iq_layout(const h5::Node& iq, RecordingInfo& info, std::size_t& receivers) {
  const auto dims = h5::dataset_shape(iq);
  if (dims.size() != 3 || dims[1] < 1 || dims[2] != 2)
    h5::fail(iq.source, iq.name, "shape " + h5::shape_string(dims) + ", expected [N, R, 2] with R >= 1");
  info.num_samples = dims[0];
  receivers = dims[1];

  const h5::Handle type(H5Dget_type(iq.id()), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type.id());
  const std::size_t size = H5Tget_size(type.id());
  if (cls == H5T_FLOAT && size == 4) {
    info.sample_type = SampleType::Float32;
  } else if (cls == H5T_INTEGER && size == 2 && H5Tget_sign(type.id()) == H5T_SGN_2) {
    info.sample_type = SampleType::Int16;
    info.scale = h5::read_double_attr(iq, "scale");
  } else {
    h5::fail(iq.source, iq.name,
             fmt::format("sample type {} of {} bytes is not supported (float32 or int16; in numpy: "
                         "astype(numpy.float32))", cls == H5T_FLOAT ? "float" : "non-float", size));
  }

  const h5::Handle dcpl(H5Dget_create_plist(iq.id()), H5Pclose);
  if (H5Pget_layout(dcpl.id()) == H5D_CHUNKED) {
    hsize_t chunk[3] = {0, 0, 0};
    if (H5Pget_chunk(dcpl.id(), 3, chunk) == 3 && chunk[0] > 0) info.chunk_samples = chunk[0];
  }
  // A missing filter would only fail at the first read, far from the cause; say it now.
  const int nfilters = H5Pget_nfilters(dcpl.id());
  for (int i = 0; i < nfilters; ++i) {
    unsigned flags = 0, cd[8];
    std::size_t ncd = 8;
    char name[64] = "";
    const H5Z_filter_t id = H5Pget_filter2(dcpl.id(), static_cast<unsigned>(i), &flags, &ncd, cd, sizeof name, name, nullptr);
    if (id >= 0 && H5Zfilter_avail(id) <= 0)
      h5::fail(iq.source, iq.name, fmt::format("compressed with filter {} '{}', which this HDF5 lacks "
                                               "(rewrite with gzip or no compression)", id, name));
  }
}

// What LiveRecordingWriter adds (docs/format.md); files without it are complete, gap-free.
void read_stream_state(const h5::Node& file, RecordingInfo& info) {
  if (h5::has_attr(file, kComplete)) info.complete = h5::read_int_attr(file, kComplete) != 0;
  info.incomplete_reason = h5::read_string_attr_or(file, kIncompleteReason, "");
  if (h5::has_attr(file, kStreamFirstIndex)) {
    const long long first = h5::read_int_attr(file, kStreamFirstIndex);
    if (first < 0) h5::fail(file.source, h5::attr_label(file, kStreamFirstIndex), fmt::format("{}, must be >= 0", first));
    info.stream_first_index = static_cast<std::uint64_t>(first);
  }
  if (!h5::exists(file, "gaps")) return;
  const auto g = h5::read_doubles(file, "gaps", {h5::kAnyDim, 2});
  double end = 0;  // of the previous gap
  for (std::size_t i = 0; i < g.size(); i += 2) {
    const double first = g[i], missing = g[i + 1];
    // Below 2^53 (exact in a double): an interrupted file's gaps are not bounded by /iq, and
    // casting 1e30 or inf to uint64 below was undefined behaviour (found by fuzz_recording).
    if (!(first >= end && missing >= 1 && std::floor(first) == first && std::floor(missing) == missing &&
          first + missing <= 9007199254740992.0))
      h5::fail(file.source, "/gaps", fmt::format("row {} ({}, {}): gaps are whole numbers below 2^53, in order, not "
                                                 "overlapping, each of >= 1 sample", i / 2, first, missing));
    // An interrupted writer may have recorded a gap before flushing the zeros that fill it.
    if (info.complete && first + missing > info.num_samples)
      h5::fail(file.source, "/gaps", fmt::format("row {} ({}, {}): beyond the {} samples of /iq", i / 2, first,
                                                 missing, info.num_samples));
    info.gaps.push_back({static_cast<std::uint64_t>(first), static_cast<std::uint64_t>(missing)});
    end = first + missing;
  }
}

}  // namespace

RecordingReader::RecordingReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.file = h5::open_file(path);
  RecordingInfo& info = m.info;

  const std::string format = h5::read_string_attr(m.file, "format");
  if (format != kFormat)
    h5::fail(path, h5::attr_label(m.file, "format"), fmt::format("\"{}\", expected \"{}\"", format, kFormat));
  const long long version = h5::read_int_attr(m.file, "format_version");
  if (version != kFormatVersion)
    h5::fail(path, h5::attr_label(m.file, "format_version"),
             fmt::format("unsupported format_version {} (this reader knows {})", version, kFormatVersion));
  info.sample_rate_hz = h5::read_double_attr(m.file, "sample_rate_hz");
  if (!(std::isfinite(info.sample_rate_hz) && info.sample_rate_hz > 0))
    h5::fail(path, h5::attr_label(m.file, "sample_rate_hz"), fmt::format("{} Hz, must be finite and > 0", info.sample_rate_hz));
  info.carrier_frequency_hz = h5::read_double_attr(m.file, "carrier_frequency_hz");
  info.start_time = h5::read_string_attr(m.file, "start_time");
  info.description = h5::read_string_attr_or(m.file, "description", "");
  info.writer_version = h5::read_string_attr_or(m.file, "toolkit_version", "");
  info.writer_command_line = h5::read_string_attr_or(m.file, "command_line", "");

  m.iq = h5::open_dataset(m.file, "iq");
  std::size_t receivers = 0;
  read_iq_layout(m.iq, info, receivers);
  m.file_space = h5::Handle(H5Dget_space(m.iq.id()), H5Sclose);

  const h5::Node geom = h5::open_group(m.file, "geometry");
  info.geometry.tx = to_vec3(h5::read_doubles(geom, "tx", {3}))[0];
  std::vector<hsize_t> rx_dims;
  info.geometry.rx = to_vec3(h5::read_doubles(geom, "rx", {h5::kAnyDim, 3}, &rx_dims));
  if (rx_dims[0] != receivers)
    h5::fail(path, geom.child("rx"), fmt::format("{} receivers, but /iq has {}", rx_dims[0], receivers));

  const h5::Node scene = h5::open_group(m.file, "scene");
  const auto p0 = h5::read_doubles_attr(scene, "initial_position_m", 3);
  info.scene.initial_position_m = Vec3(p0[0], p0[1], p0[2]);
  info.scene.bed_surface_z_m = h5::read_double_attr(scene, "bed_surface_z_m");
  info.scene.initial_position_sigma_m =
      h5::read_double_attr_or(scene, "initial_position_sigma_m", Scene::kDefaultInitialPositionSigma_m);
  for (const auto& f : kOptionalScene)
    info.scene.*f.member = h5::read_double_attr_or(scene, f.name, info.scene.*f.member);
  info.scene.motion_model = h5::read_string_attr_or(scene, "motion_model", "auto");
  info.scene.bed_index_model = h5::read_string_attr_or(scene, "bed_index_model", "known");
  if (h5::has_attr(scene, "lateral_drift")) {
    const long long drift = h5::read_int_attr(scene, "lateral_drift");
    if (drift != 0 && drift != 1)
      h5::fail(path, h5::attr_label(scene, "lateral_drift"), fmt::format("{}, must be 0 or 1", drift));
    info.scene.lateral_drift = drift == 1;
  }
  read_receiver_constants(scene, receivers, info.scene);

  info.has_truth = h5::exists(m.file, "truth");
  read_stream_state(m.file, info);
  try {
    info.validate();
  } catch (const ConfigError& e) {
    throw DataError(path, e.what());
  }
}

RecordingReader::~RecordingReader() = default;
const RecordingInfo& RecordingReader::info() const { return impl_->info; }
const std::string& RecordingReader::path() const { return impl_->path; }

namespace {
// A float is not finite when its exponent bits are all set. Without an early exit the loop
// vectorises: read() of a 2.5 s file took 28 M instructions with std::all_of over
// std::isfinite, 12 M with this.
bool all_finite(const float* x, std::size_t n) {
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, &x[i], sizeof bits);
    bad |= std::uint32_t((bits & 0x7f800000u) == 0x7f800000u);
  }
  return !bad;
}
}  // namespace

void RecordingReader::read(std::size_t first, std::size_t count, double* out) {
  Impl& m = *impl_;
  read_stored(first, count, out);
  if (!m.bridging || m.info.sample_type != SampleType::Float32) return;  // int16 is always finite
  const std::size_t n = count * m.info.num_receivers() * 2;
  // The float32 scratch still holds this read: half the bytes of `out` to scan.
  if (all_finite(m.f32.data(), n)) return;
  bridge_non_finite(out, first, count, m.info.num_receivers(), m.info.num_samples, m.max_bridged,
                    [this](std::size_t f, std::size_t c, double* o) { read_stored(f, c, o); }, m.path, m.bridged);
}

void RecordingReader::bridge_non_finite_runs(std::size_t max_run) {
  impl_->bridging = true;
  impl_->max_bridged = max_run;
}

const std::set<BridgedRun>& RecordingReader::bridged() const { return impl_->bridged; }

void RecordingReader::read_stored(std::size_t first, std::size_t count, double* out) {
  Impl& m = *impl_;
  const std::size_t n_total = m.info.num_samples, receivers = m.info.num_receivers();
  if (first > n_total || count > n_total - first)
    throw std::out_of_range(fmt::format("{}: read of samples [{}, {}) beyond N = {}", m.path, first, first + count, n_total));
  if (count == 0) return;
  // HDF5's error printing is per thread: a reader used from another thread than it was opened
  // on (a replay's acquisition thread) printed the library's whole stack on a failed read.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hsize_t start[3] = {first, 0, 0}, extent[3] = {count, receivers, 2};
  const h5::Handle mem(H5Screate_simple(3, extent, nullptr), H5Sclose);
  H5Sselect_hyperslab(m.file_space.id(), H5S_SELECT_SET, start, nullptr, extent, nullptr);
  const std::size_t n = count * receivers * 2;
  herr_t st;
  if (m.info.sample_type == SampleType::Float32) {
    if (m.f32.size() < n) m.f32.resize(n);
    st = H5Dread(m.iq.id(), H5T_NATIVE_FLOAT, mem.id(), m.file_space.id(), H5P_DEFAULT, m.f32.data());
    if (st >= 0) std::copy(m.f32.begin(), m.f32.begin() + n, out);
  } else {
    if (m.i16.size() < n) m.i16.resize(n);
    st = H5Dread(m.iq.id(), H5T_NATIVE_INT16, mem.id(), m.file_space.id(), H5P_DEFAULT, m.i16.data());
    if (st >= 0)
      for (std::size_t i = 0; i < n; ++i) out[i] = m.i16[i] * m.info.scale;
  }
  if (st < 0)
    h5::fail(m.path, "/iq", fmt::format("cannot read samples [{}, {}): {}", first, first + count, h5::hdf5_error()));
}

Truth RecordingReader::read_truth() {
  const Impl& m = *impl_;
  if (!m.info.has_truth) throw DataError(m.path, "/truth: missing (not a simulated recording)");
  const h5::Node g = h5::open_group(m.file, "truth");
  const std::size_t receivers = m.info.num_receivers();
  Truth t;
  std::vector<hsize_t> dims;
  t.time_s = h5::read_doubles(g, "time_s", {h5::kAnyDim}, &dims);
  const hsize_t rows = dims[0];
  t.position_m = to_vec3(h5::read_doubles(g, "position_m", {rows, 3}));
  t.velocity_mps = to_vec3(h5::read_doubles(g, "velocity_mps", {rows, 3}));
  t.path_m = h5::read_doubles(g, "path_m", {rows, receivers});
  for (const auto& f : kTruthScalars) t.*f.member = h5::read_double_attr_or(g, f.name, t.*f.member);
  for (const auto& f : kTruthPerReceiver)
    if (h5::exists(g, f.name)) t.*f.member = h5::read_doubles(g, f.name, {receivers});
  const bool tx = h5::exists(g, "tx_m"), rx = h5::exists(g, "rx_m");
  if (tx != rx) h5::fail(m.path, g.child(tx ? "rx_m" : "tx_m"), fmt::format("missing (needed with {})", tx ? "tx_m" : "rx_m"));
  if (tx) {
    Geometry geom;
    geom.tx = to_vec3(h5::read_doubles(g, "tx_m", {3}))[0];
    geom.rx = to_vec3(h5::read_doubles(g, "rx_m", {receivers, 3}));
    t.geometry = geom;
  }
  return t;
}

// ---------------------------------------------------------------------------------------- writer

struct RecordingWriter::Impl {
  // Declared first so that it is destroyed last: HDF5 handles close before the temporary
  // file is removed.
  AtomicFile out;
  RecordingInfo info;
  h5::Node file, iq;
  std::size_t written = 0;
  SampleEncoder encoder;
  bool committed = false;
  Impl(const std::string& path, const RecordingInfo& i, bool overwrite) : out(path, overwrite), info(i) {}
};

RecordingWriter::RecordingWriter(const std::string& path, const RecordingInfo& info, const Provenance& prov,
                                 bool overwrite) {
  validate_for_writing(info);
  impl_ = std::make_unique<Impl>(path, info, overwrite);
  Impl& m = *impl_;
  m.file = h5::create_file(m.out.temp_path(), path);
  m.iq = write_layout(m.file, info, prov);
}

RecordingWriter::~RecordingWriter() = default;

void RecordingWriter::append(const double* volts, std::size_t count) {
  Impl& m = *impl_;
  if (m.committed) throw std::logic_error("RecordingWriter::append after commit()");
  if (count == 0) return;
  const auto enc = m.encoder.encode(m.info, volts, count, m.written, m.out.final_path());
  append_rows(m.iq, m.written, count, enc.mem_type, enc.data);
  m.written += count;
}

void RecordingWriter::write_truth(const Truth& t) {
  Impl& m = *impl_;
  const std::size_t rows = t.time_s.size(), receivers = m.info.num_receivers();
  require(t.position_m.size() == rows, "truth.position_m size", static_cast<double>(t.position_m.size()), "time_s.size()");
  require(t.velocity_mps.size() == rows, "truth.velocity_mps size", static_cast<double>(t.velocity_mps.size()), "time_s.size()");
  require(t.path_m.size() == rows * receivers, "truth.path_m size", static_cast<double>(t.path_m.size()), "time_s.size() * R");
  for (const auto& f : kTruthPerReceiver)
    require((t.*f.member).empty() || (t.*f.member).size() == receivers, std::string("truth.") + f.name + " size",
            static_cast<double>((t.*f.member).size()), "0 or R");
  if (t.geometry)
    require(t.geometry->rx.size() == receivers, "truth.geometry.rx count", static_cast<double>(t.geometry->rx.size()), "R");

  const h5::Node g = h5::create_group(m.file, "truth");
  h5::write_doubles(g, "time_s", t.time_s.data(), {rows});
  h5::write_doubles(g, "position_m", flatten(t.position_m).data(), {rows, 3});
  h5::write_doubles(g, "velocity_mps", flatten(t.velocity_mps).data(), {rows, 3});
  h5::write_doubles(g, "path_m", t.path_m.data(), {rows, receivers});
  for (const auto& f : kTruthScalars) h5::write_double_attr(g, f.name, t.*f.member);
  for (const auto& f : kTruthPerReceiver)
    if (!(t.*f.member).empty()) h5::write_doubles(g, f.name, (t.*f.member).data(), {receivers});
  if (t.geometry) {
    h5::write_doubles(g, "tx_m", t.geometry->tx.data(), {3});
    h5::write_doubles(g, "rx_m", flatten(t.geometry->rx).data(), {receivers, 3});
  }
}

void RecordingWriter::commit() {
  Impl& m = *impl_;
  if (m.committed) return;
  m.iq.handle.close();
  h5::close_file(m.file);
  m.out.commit();
  m.committed = true;
}

}  // namespace radar
