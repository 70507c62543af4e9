#include "libradar/recording/recording_layout.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar::detail {
namespace {

void write_receiver_constants(const h5::Node& scene, const Scene& sc) {
  if (sc.receiver_constants.empty()) return;
  std::vector<double> g, s;
  for (const auto& c : sc.receiver_constants) {
    g.push_back(c ? c->gain : NAN);
    s.push_back(c ? c->skew_rad * 180 / M_PI : NAN);
  }
  h5::write_doubles_attr(scene, kConstantsGain, g.data(), g.size());
  h5::write_doubles_attr(scene, kConstantsSkew, s.data(), s.size());
}

}  // namespace

std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out;
  out.reserve(3 * v.size());
  for (const auto& p : v) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

void validate_for_writing(const RecordingInfo& info) {
  info.validate();
  // HDF5 caps a chunk at 4 GiB; far smaller chunks already stream at full speed.
  require(info.chunk_samples * info.num_receivers() * 2 * 4 <= (std::size_t{1} << 30), "chunk_samples",
          static_cast<double>(info.chunk_samples), "small enough for a chunk of <= 1 GiB");
}

hid_t file_sample_type(SampleType type) { return type == SampleType::Int16 ? H5T_STD_I16LE : H5T_IEEE_F32LE; }

h5::Node create_extendable(const h5::Node& parent, const std::string& name, hid_t type,
                           const std::vector<hsize_t>& row, hsize_t chunk_rows) {
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{chunk_rows};
  for (hsize_t d : row) dims.push_back(d), maxdims.push_back(d), chunk.push_back(d);
  const int rank = static_cast<int>(dims.size());
  const h5::Handle space(H5Screate_simple(rank, dims.data(), maxdims.data()), H5Sclose);
  const h5::Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_chunk(dcpl.id(), rank, chunk.data());
  h5::Node d{h5::Handle(H5Dcreate2(parent.id(), name.c_str(), type, space.id(), H5P_DEFAULT, dcpl.id(), H5P_DEFAULT),
                        H5Dclose),
             parent.source, parent.child(name)};
  if (!d.handle.valid()) h5::fail(d.source, d.name, "cannot create dataset: " + h5::hdf5_error());
  return d;
}

h5::Node write_layout(const h5::Node& file, const RecordingInfo& info, const Provenance& prov, bool live) {
  h5::write_string_attr(file, "format", kFormat);
  h5::write_int_attr(file, "format_version", kFormatVersion);
  h5::write_double_attr(file, "sample_rate_hz", info.sample_rate_hz);
  h5::write_double_attr(file, "carrier_frequency_hz", info.carrier_frequency_hz);
  h5::write_string_attr(file, "start_time", info.start_time);
  if (!info.description.empty()) h5::write_string_attr(file, "description", info.description);
  h5::write_string_attr(file, "toolkit_version", prov.toolkit_version);
  h5::write_string_attr(file, "command_line", prov.command_line);
  if (!prov.options_json.empty()) h5::write_string_attr(file, "options", prov.options_json);
  // int64 on disk: stream indices stay far below 2^63 (at 200 kHz, for a million years).
  if (live || info.stream_first_index != 0)
    h5::write_int_attr(file, kStreamFirstIndex, static_cast<long long>(info.stream_first_index));
  if (live) h5::write_int_attr(file, kComplete, 0);

  const std::size_t receivers = info.num_receivers();
  h5::Node iq = create_extendable(file, "iq", file_sample_type(info.sample_type), {receivers, 2}, info.chunk_samples);
  if (info.sample_type == SampleType::Int16) h5::write_double_attr(iq, "scale", info.scale);

  const h5::Node geom = h5::create_group(file, "geometry");
  h5::write_doubles(geom, "tx", info.geometry.tx.data(), {3});
  h5::write_doubles(geom, "rx", flatten(info.geometry.rx).data(), {receivers, 3});

  const h5::Node scene = h5::create_group(file, "scene");
  h5::write_doubles_attr(scene, "initial_position_m", info.scene.initial_position_m.data(), 3);
  h5::write_double_attr(scene, "bed_surface_z_m", info.scene.bed_surface_z_m);
  // Only when not the default, as the string keys below: files written before it existed
  // read as the default, and so do files that leave it out.
  if (info.scene.initial_position_sigma_m != Scene::kDefaultInitialPositionSigma_m)
    h5::write_double_attr(scene, "initial_position_sigma_m", info.scene.initial_position_sigma_m);
  for (const auto& f : kOptionalScene)
    // A negative mass means "the steel sphere of the radius": leave it to the default.
    if (f.member != &Scene::projectile_mass_kg || info.scene.projectile_mass_kg > 0)
      h5::write_double_attr(scene, f.name, info.scene.*f.member);
  if (info.scene.motion_model != "auto") h5::write_string_attr(scene, "motion_model", info.scene.motion_model);
  if (info.scene.bed_index_model != "known") h5::write_string_attr(scene, "bed_index_model", info.scene.bed_index_model);
  if (info.scene.lateral_drift) h5::write_int_attr(scene, "lateral_drift", 1);
  write_receiver_constants(scene, info.scene);
  return iq;
}

void append_rows(const h5::Node& dset, hsize_t rows, hsize_t count, hid_t mem_type, const void* buf) {
  std::vector<hsize_t> dims = h5::dataset_shape(dset);
  std::vector<hsize_t> start(dims.size(), 0), extent = dims;
  dims[0] = rows + count, start[0] = rows, extent[0] = count;
  if (H5Dset_extent(dset.id(), dims.data()) < 0) h5::fail(dset.source, dset.name, "cannot extend: " + h5::hdf5_error());
  const int rank = static_cast<int>(dims.size());
  const h5::Handle fspace(H5Dget_space(dset.id()), H5Sclose);
  const h5::Handle mspace(H5Screate_simple(rank, extent.data(), nullptr), H5Sclose);
  H5Sselect_hyperslab(fspace.id(), H5S_SELECT_SET, start.data(), nullptr, extent.data(), nullptr);
  if (H5Dwrite(dset.id(), mem_type, mspace.id(), fspace.id(), H5P_DEFAULT, buf) < 0)
    h5::fail(dset.source, dset.name, "cannot write (disk full?): " + h5::hdf5_error());
}

SampleEncoder::Encoded SampleEncoder::encode(const RecordingInfo& info, const double* volts, std::size_t count,
                                             std::size_t first, const std::string& source) {
  const std::size_t receivers = info.num_receivers(), n = count * receivers * 2;
  if (info.sample_type == SampleType::Float32) {
    if (f32_.size() < n) f32_.resize(n);
    for (std::size_t i = 0; i < n; ++i) f32_[i] = static_cast<float>(volts[i]);
    return {f32_.data(), H5T_NATIVE_FLOAT};
  }
  if (i16_.size() < n) i16_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double q = volts[i] / info.scale;
    if (std::isnan(q))
      throw DataError(source, fmt::format("/iq: sample {} is NaN, which int16 cannot store", first + i / (2 * receivers)));
    i16_[i] = static_cast<std::int16_t>(std::lround(std::clamp(q, -32768.0, 32767.0)));
  }
  return {i16_.data(), H5T_NATIVE_INT16};
}

}  // namespace radar::detail
