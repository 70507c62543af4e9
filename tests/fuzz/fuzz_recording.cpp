// The radar-iq v1 reader (libradar/recording/recording.h), structure-aware.
//
// Why not raw bytes: a mutated HDF5 file mostly exercises libhdf5's own parser, and Debian's
// 1.10.8 has known crashes on malformed files that are not this project's to fix. Instead the
// input is decoded into a small recording *description* — which attributes and datasets
// exist, with which HDF5 types, shapes and values (NaN, negative, huge and raw-bit values
// included) — and a well-formed HDF5 file of it is built in memory (the core driver, no
// backing store). Its image is written to a scratch file on tmpfs, because the reader's normal
// API takes a path, and read back through RecordingReader: what is fuzzed is our validation
// of what HDF5 hands us. Not covered: corrupt HDF5 structures (docs/fuzzing.md).
//
// Properties: the reader either throws DataError or returns info that validates, whose sample
// count and receivers match the file, whose samples can be read at both ends (finite when
// int16 or with non-finite runs bridged), and read_truth()
// either throws DataError or returns arrays of consistent lengths.
#include <hdf5.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <vector>

#include "libradar/base/errors.h"
#include "libradar/recording/recording.h"
#include "tests/fuzz/fuzz_support.h"

using namespace radar;

namespace {

using fuzz::Bytes;

// A byte below kNominal keeps the field's nominal value, so that an exhausted or zeroed input
// describes a valid recording; the rest pick awkward values.
constexpr std::uint8_t kNominal = 160;
double value(Bytes& in, double nominal) {
  static const double palette[] = {0.0, -0.0, -1.0, 1.0, 2.0, 0.5, 1e-300, 5e-324, 1e308, -1e308,
                                   std::numeric_limits<double>::quiet_NaN(), INFINITY, -INFINITY,
                                   9007199254740993.0, 9.3e18, 1.9e19, -9.3e18, 4294967296.0, 65536.0, 1e6};
  const std::uint8_t b = in.u8();
  if (b < kNominal) return nominal;
  const std::size_t i = b - kNominal;
  if (i < std::size(palette)) return palette[i];
  if (i < std::size(palette) + 8) return -nominal * (i - std::size(palette));
  const std::uint64_t bits = in.u64();
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

std::uint64_t dim(Bytes& in, std::uint64_t nominal) {
  static const std::uint64_t big[] = {0, 1, 2, 3, 4, 7, 1u << 16, 1ull << 31, 1ull << 40, 1ull << 62};
  const std::uint8_t b = in.u8();
  if (b < kNominal) return nominal;
  return b - kNominal < std::size(big) ? big[b - kNominal] : b % 16;
}

hid_t space_of(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return H5Screate(H5S_SCALAR);
  return H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
}

// A number as an attribute of a type and shape the input chooses (the nominal: float64
// scalar, or int64 for integers); kind 1 leaves it out.
void num_attr(Bytes& in, hid_t obj, const char* name, double nominal, bool integer = false) {
  const std::uint8_t kind = in.u8() % 24;
  if (kind == 1) return;
  const double v = value(in, nominal);
  hid_t ftype = integer ? H5T_STD_I64LE : H5T_IEEE_F64LE;
  std::vector<hsize_t> dims;
  switch (kind) {
    case 2: ftype = H5T_IEEE_F32LE; break;
    case 3: ftype = H5T_STD_I32LE; break;
    case 4: ftype = H5T_STD_U8LE; break;
    case 5: ftype = H5T_STD_U64LE; break;
    case 6: ftype = H5T_STD_I64LE; break;
    case 7: ftype = H5T_IEEE_F64LE; break;
    case 8: dims = {1}; break;
    case 9: dims = {2}; break;
    case 10: dims = {0}; break;
    case 11: {  // a string where a number belongs
      const hid_t t = H5Tcopy(H5T_C_S1);
      H5Tset_size(t, 4);
      const hid_t s = H5Screate(H5S_SCALAR);
      const hid_t a = H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
      H5Awrite(a, t, "12\0\0");
      H5Aclose(a), H5Sclose(s), H5Tclose(t);
      return;
    }
    default: break;
  }
  const hid_t s = space_of(dims);
  const hid_t a = H5Acreate2(obj, name, ftype, s, H5P_DEFAULT, H5P_DEFAULT);
  const double vals[2] = {v, v};
  // HDF5 converts (and clips out-of-range values to integer types) as h5py's writers would.
  if (a >= 0) H5Awrite(a, H5T_NATIVE_DOUBLE, vals);
  H5Aclose(a), H5Sclose(s);
}

void doubles_attr(Bytes& in, hid_t obj, const char* name, std::size_t n, double nominal) {
  if (in.u8() % 16 == 1) return;
  const hsize_t count = in.u8() % 16 == 2 ? n + 1 : n;
  std::vector<double> v(count);
  for (double& x : v) x = value(in, nominal);
  const hid_t s = H5Screate_simple(1, &count, nullptr);
  const hid_t a = H5Acreate2(obj, name, H5T_IEEE_F64LE, s, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) H5Awrite(a, H5T_NATIVE_DOUBLE, v.data());
  H5Aclose(a), H5Sclose(s);
}

void string_attr(Bytes& in, hid_t obj, const char* name, const std::string& nominal) {
  const std::uint8_t kind = in.u8() % 16;
  if (kind == 1) return;
  const std::string v = in.u8() < kNominal ? nominal : in.take(in.u8() % 24);
  const hid_t t = H5Tcopy(H5T_C_S1);
  if (kind == 2) {  // fixed length, NUL-padded as MATLAB and older writers store them
    H5Tset_size(t, v.size() + 1);
  } else if (kind == 3) {  // fixed length, space-padded
    H5Tset_size(t, v.size() ? v.size() : 1);
    H5Tset_strpad(t, H5T_STR_SPACEPAD);
  } else {
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, kind == 4 ? H5T_CSET_ASCII : H5T_CSET_UTF8);
  }
  const hsize_t two = 2;
  const hid_t s = kind == 5 ? H5Screate_simple(1, &two, nullptr) : H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    if (kind == 2 || kind == 3) {
      std::string buf = v;
      buf.resize(H5Tget_size(t) * (kind == 5 ? 2 : 1), kind == 3 ? ' ' : '\0');
      H5Awrite(a, t, buf.data());
    } else {
      const char* p[2] = {v.c_str(), v.c_str()};
      H5Awrite(a, t, p);
    }
  }
  H5Aclose(a), H5Sclose(s), H5Tclose(t);
}

// A dataset of `dims` (chunked and left unwritten when large: it then reads as fill values);
// small ones hold values from the input.
hid_t dataset(Bytes& in, hid_t parent, const char* name, hid_t ftype, std::vector<hsize_t> dims, double nominal) {
  const std::uint8_t mode = in.u8() % 8;  // 0, 1: contiguous written; 2: chunked; 3: gzip; 4: unwritten
  hsize_t points = 1;
  bool huge = false;
  for (hsize_t d : dims) huge = huge || d > (1u << 16) || (points *= d) > (1u << 16);
  const bool chunked = huge || mode == 2 || mode == 3 || mode == 4;
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  std::vector<hsize_t> maxdims = dims, chunk = dims;
  if (chunked && !dims.empty()) {
    maxdims[0] = H5S_UNLIMITED;
    for (hsize_t& c : chunk) c = std::max<hsize_t>(1, std::min<hsize_t>(c, 64));
    H5Pset_chunk(dcpl, static_cast<int>(dims.size()), chunk.data());
    if (mode == 3) H5Pset_deflate(dcpl, 1);
  }
  const hid_t s = dims.empty() ? H5Screate(H5S_SCALAR)
                               : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), chunked ? maxdims.data() : nullptr);
  const hid_t d = H5Dcreate2(parent, name, ftype, s, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (d >= 0 && !huge && mode != 4 && points > 0) {
    std::vector<double> v(points);
    for (double& x : v) x = in.left() ? value(in, nominal) : nominal;
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  }
  H5Sclose(s), H5Pclose(dcpl);
  return d;
}

hid_t pick_type(Bytes& in, hid_t nominal) {
  static const hid_t* types[] = {&H5T_IEEE_F32LE_g, &H5T_STD_I16LE_g, &H5T_IEEE_F64LE_g, &H5T_STD_I32LE_g,
                                 &H5T_STD_U16LE_g,  &H5T_STD_I8LE_g,  &H5T_IEEE_F32BE_g, &H5T_STD_I16BE_g};
  const std::uint8_t b = in.u8();
  H5open();  // the type ids above are set by the library's initialisation
  return b < kNominal ? nominal : *types[b % std::size(types)];
}

std::vector<hsize_t> shape(Bytes& in, std::vector<hsize_t> nominal) {
  const std::uint8_t b = in.u8() % 32;
  if (b == 1) nominal.push_back(2);
  if (b == 2 && !nominal.empty()) nominal.pop_back();
  for (hsize_t& d : nominal) d = dim(in, d);
  return nominal;
}

// The description decoded into an HDF5 file image; empty if HDF5 refused the description.
std::vector<char> build_image(Bytes& in) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_core(fapl, 1 << 16, 0);  // in memory, never written to disk by HDF5
  const hid_t f = H5Fcreate("fuzz-recording.h5", H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  if (f < 0) return {};

  string_attr(in, f, "format", "radar-iq");
  num_attr(in, f, "format_version", 1, true);
  num_attr(in, f, "sample_rate_hz", 200e3);
  num_attr(in, f, "carrier_frequency_hz", 10e9);
  string_attr(in, f, "start_time", "2026-01-01T00:00:00Z");
  if (in.flag()) string_attr(in, f, "description", "fuzz");
  if (in.flag()) num_attr(in, f, "recording_complete", in.flag(), true);
  if (in.flag()) num_attr(in, f, "stream_first_index", 1000, true);

  const hsize_t n = in.u8() % 8, receivers = 1 + in.u8() % 4;
  const hid_t iq_type = pick_type(in, in.flag() ? H5T_STD_I16LE : H5T_IEEE_F32LE);
  const auto iq_dims = shape(in, {n, receivers, 2});
  const hid_t iq = dataset(in, f, "iq", iq_type, iq_dims, 0.25);
  if (iq >= 0) {
    num_attr(in, iq, "scale", 3e-5);
    H5Dclose(iq);
  }

  const hid_t geom = in.u8() % 16 == 1 ? -1 : H5Gcreate2(f, "geometry", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (geom >= 0) {
    H5Dclose(dataset(in, geom, "tx", pick_type(in, H5T_IEEE_F64LE), shape(in, {3}), 1.4));
    // rx [R, 3], R as /iq has it unless the input says otherwise; the rows apart so that the
    // nominal geometry validates.
    const hid_t rx = dataset(in, geom, "rx", pick_type(in, H5T_IEEE_F64LE),
                             shape(in, {iq_dims.size() > 1 ? iq_dims[1] : receivers, 3}), 0.5);
    if (rx >= 0 && !in.flag()) {
      hsize_t rows = 0;
      const hid_t s = H5Dget_space(rx);
      if (H5Sget_simple_extent_ndims(s) == 2) {
        hsize_t d[2];
        H5Sget_simple_extent_dims(s, d, nullptr);
        if (d[0] <= 64 && d[1] == 3) rows = d[0];
      }
      std::vector<double> v(rows * 3);
      for (hsize_t k = 0; k < rows; ++k) v[3 * k] = 1.0 + 0.1 * k, v[3 * k + 1] = 0.3, v[3 * k + 2] = 1.0;
      if (rows) H5Dwrite(rx, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
      H5Sclose(s);
    }
    H5Dclose(rx);
    H5Gclose(geom);
  }

  const hid_t scene = in.u8() % 16 == 1 ? -1 : H5Gcreate2(f, "scene", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (scene >= 0) {
    doubles_attr(in, scene, "initial_position_m", 3, 0.2);
    num_attr(in, scene, "bed_surface_z_m", 0.0);
    static const std::pair<const char*, double> optional[] = {
        {"projectile_radius_m", 0.005}, {"projectile_mass_kg", 0.004}, {"gravity_mps2", 9.81},
        {"drag_length_m", 0.15},        {"refractive_index", 1.0},     {"bed_radius_m", 0.15},
        {"bed_depth_m", 0.23},          {"bed_refractive_index", 1.03}, {"plane_azimuth_deg", 30.0}};
    for (const auto& [name, nominal] : optional)
      if (in.flag()) num_attr(in, scene, name, nominal);
    if (in.flag()) string_attr(in, scene, "motion_model", "vertical");
    if (in.flag()) string_attr(in, scene, "bed_index_model", "known");
    if (in.flag()) num_attr(in, scene, "lateral_drift", 1, true);
    if (in.flag()) doubles_attr(in, scene, "receiver_constants_gain", receivers, 1.1);
    if (in.flag()) doubles_attr(in, scene, "receiver_constants_skew_deg", receivers, 5.0);
    H5Gclose(scene);
  }

  if (in.flag()) H5Dclose(dataset(in, f, "gaps", pick_type(in, H5T_STD_I64LE), shape(in, {1 + in.u8() % 3u, 2}), 1));
  if (in.flag()) {
    const hid_t t = H5Gcreate2(f, "truth", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t rows = dim(in, 1 + in.u8() % 4);
    H5Dclose(dataset(in, t, "time_s", H5T_IEEE_F64LE, shape(in, {rows}), 0.01));
    H5Dclose(dataset(in, t, "position_m", H5T_IEEE_F64LE, shape(in, {rows, 3}), 0.1));
    H5Dclose(dataset(in, t, "velocity_mps", H5T_IEEE_F64LE, shape(in, {rows, 3}), -1.0));
    H5Dclose(dataset(in, t, "path_m", H5T_IEEE_F64LE, shape(in, {rows, receivers}), 2.0));
    if (in.flag()) H5Dclose(dataset(in, t, "gain", H5T_IEEE_F64LE, shape(in, {receivers}), 1.0));
    if (in.flag()) H5Dclose(dataset(in, t, "tx_m", H5T_IEEE_F64LE, shape(in, {3}), 1.4));
    if (in.flag()) H5Dclose(dataset(in, t, "rx_m", H5T_IEEE_F64LE, shape(in, {receivers, 3}), 1.0));
    num_attr(in, t, "impact_speed_mps", 1.98);
    H5Gclose(t);
  }

  H5Fflush(f, H5F_SCOPE_GLOBAL);
  std::vector<char> image;
  const ssize_t size = H5Fget_file_image(f, nullptr, 0);
  if (size > 0) {
    image.resize(static_cast<std::size_t>(size));
    if (H5Fget_file_image(f, image.data(), image.size()) != size) image.clear();
  }
  H5Fclose(f);
  return image;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // the builder's refusals are silent
  Bytes in(data, size);
  const std::vector<char> image = build_image(in);
  if (image.empty()) return 0;
  static const std::string path = fuzz::scratch_path("recording.h5");
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(image.data(), static_cast<std::streamsize>(image.size()));
  }
  try {
    RecordingReader r(path);
    const RecordingInfo& info = r.info();
    try {
      info.validate();
    } catch (const ConfigError& e) {
      FUZZ_CHECK(false, std::string("the reader returned an invalid recording: ") + e.what());
    }
    const std::size_t R = info.num_receivers(), N = info.num_samples, k = std::min<std::size_t>(N, 16);
    FUZZ_CHECK(R >= 1, "no receivers");
    // Half the inputs read with runs of non-finite samples bridged (as processing does): then
    // every sample read is finite, or the read threw DataError.
    const bool bridged = size % 2;
    if (bridged) r.bridge_non_finite_runs(size % 7);
    std::vector<double> buf(k * R * 2);
    for (std::size_t first : {std::size_t(0), N - k}) {
      r.read(first, k, buf.data());
      if (bridged || info.sample_type == SampleType::Int16)
        for (double v : buf) FUZZ_CHECK(std::isfinite(v), "a non-finite sample read (int16, or bridged)");
    }
    std::uint64_t end = 0;
    for (const RecordingGap& g : info.gaps) {
      FUZZ_CHECK(g.missing >= 1 && g.file_index >= end, "gaps out of order");
      end = g.file_index + g.missing;
    }
    if (info.has_truth) {
      const Truth t = r.read_truth();
      FUZZ_CHECK(t.position_m.size() == t.time_s.size() && t.path_m.size() == t.time_s.size() * R, "truth lengths");
    }
  } catch (const DataError& e) {
    fuzz::note(e);
  }
  return 0;
}
