#include "libradar/dem/fields_file.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording_layout.h"

namespace radar {

namespace {
constexpr const char* kFieldNames[] = {"packing_fraction", "velocity_z_mps", "velocity_rho_mps", "kinetic_pressure_pa"};
}  // namespace

struct FieldsWriter::Impl {
  AtomicFile file;
  h5::Node root;
  std::vector<h5::Node> fields;  // the four [T, Nz, Nr], then time_s, bed_particles
  std::vector<h5::Node> intruder;  // time_s, position_m, velocity_mps
  h5::Node intruder_group;
  double intruder_radius = NAN;  // the first seen
  hsize_t rows = 0;
  Impl(const std::string& path, bool overwrite) : file(path, overwrite) {}
};

FieldsWriter::FieldsWriter(const std::string& path, const FieldsSetup& s, const Provenance& prov, bool overwrite)
    : impl_(std::make_unique<Impl>(path, overwrite)) {
  Impl& m = *impl_;
  m.root = h5::create_file(m.file.temp_path(), path);
  const FieldsOptions& o = s.options;
  h5::write_string_attr(m.root, "format", kFieldsFormat);
  h5::write_int_attr(m.root, "format_version", kFieldsFormatVersion);
  h5::write_double_attr(m.root, "width_m", o.width_m);
  h5::write_double_attr(m.root, "cell_rho_m", o.cell_rho_m);
  h5::write_double_attr(m.root, "cell_z_m", o.cell_z_m);
  const double axis[2] = {o.axis_x_m, o.axis_y_m};
  h5::write_doubles_attr(m.root, "axis_m", axis, 2);
  h5::write_double_attr(m.root, "particle_density_kg_m3", o.particle_density_kg_m3);
  h5::write_string_attr(m.root, "toolkit_version", prov.toolkit_version);
  h5::write_string_attr(m.root, "command_line", prov.command_line);
  h5::write_string_attr(m.root, "options", prov.options_json);
  const hsize_t nr = s.grid.rho_m.size(), nz = s.grid.z_m.size();
  h5::write_doubles(m.root, "rho_m", s.grid.rho_m.data(), {nr});
  h5::write_doubles(m.root, "z_m", s.grid.z_m.data(), {nz});
  for (const char* name : kFieldNames) m.fields.push_back(detail::create_extendable(m.root, name, H5T_IEEE_F64LE, {nz, nr}, 1));
  m.fields.push_back(detail::create_extendable(m.root, "time_s", H5T_IEEE_F64LE, {}, 256));
  m.fields.push_back(detail::create_extendable(m.root, "bed_particles", H5T_STD_I64LE, {}, 256));
  if (o.intruder_type > 0) {
    m.intruder_group = h5::create_group(m.root, "intruder");
    const h5::Node& g = m.intruder_group;
    h5::write_int_attr(g, "type", o.intruder_type);
    m.intruder.push_back(detail::create_extendable(g, "time_s", H5T_IEEE_F64LE, {}, 256));
    m.intruder.push_back(detail::create_extendable(g, "position_m", H5T_IEEE_F64LE, {3}, 256));
    m.intruder.push_back(detail::create_extendable(g, "velocity_mps", H5T_IEEE_F64LE, {3}, 256));
  }
}

FieldsWriter::~FieldsWriter() = default;

void FieldsWriter::append(const FieldFrame& f) {
  Impl& m = *impl_;
  const std::vector<double>* data[] = {&f.packing_fraction, &f.velocity_z_mps, &f.velocity_rho_mps, &f.kinetic_pressure_pa};
  for (int i = 0; i < 4; ++i) detail::append_rows(m.fields[i], m.rows, 1, H5T_NATIVE_DOUBLE, data[i]->data());
  detail::append_rows(m.fields[4], m.rows, 1, H5T_NATIVE_DOUBLE, &f.time_s);
  const long long n = static_cast<long long>(f.bed_particles);
  detail::append_rows(m.fields[5], m.rows, 1, H5T_NATIVE_LLONG, &n);
  if (!m.intruder.empty()) {
    detail::append_rows(m.intruder[0], m.rows, 1, H5T_NATIVE_DOUBLE, &f.time_s);
    detail::append_rows(m.intruder[1], m.rows, 1, H5T_NATIVE_DOUBLE, f.intruder_position_m.data());
    detail::append_rows(m.intruder[2], m.rows, 1, H5T_NATIVE_DOUBLE, f.intruder_velocity_mps.data());
    if (std::isnan(m.intruder_radius)) m.intruder_radius = f.intruder_radius_m;
  }
  ++m.rows;
}

void FieldsWriter::commit() {
  Impl& m = *impl_;
  if (m.intruder_group.handle.valid()) h5::write_double_attr(m.intruder_group, "radius_m", m.intruder_radius);
  m.fields.clear(), m.intruder.clear(), m.intruder_group = {};
  h5::close_file(m.root);
  m.file.commit();
}

FieldsFile read_fields_file(const std::string& path) {
  const h5::Node f = h5::open_file(path);
  const std::string format = h5::read_string_attr(f, "format");
  if (format != kFieldsFormat) h5::fail(path, "", fmt::format("format is '{}', not '{}'", format, kFieldsFormat));
  const long long version = h5::read_int_attr(f, "format_version");
  if (version != kFieldsFormatVersion) h5::fail(path, "", fmt::format("format_version {} is not 1", version));
  FieldsFile r;
  r.width_m = h5::read_double_attr(f, "width_m");
  r.particle_density_kg_m3 = h5::read_double_attr(f, "particle_density_kg_m3");
  std::vector<hsize_t> dims;
  r.time_s = h5::read_doubles(f, "time_s", {h5::kAnyDim}, &dims);
  const hsize_t t = dims[0];
  r.rho_m = h5::read_doubles(f, "rho_m", {h5::kAnyDim}, &dims);
  const hsize_t nr = dims[0];
  r.z_m = h5::read_doubles(f, "z_m", {h5::kAnyDim}, &dims);
  const hsize_t nz = dims[0];
  std::vector<double>* out[] = {&r.packing_fraction, &r.velocity_z_mps, &r.velocity_rho_mps, &r.kinetic_pressure_pa};
  for (int i = 0; i < 4; ++i) *out[i] = h5::read_doubles(f, kFieldNames[i], {t, nz, nr});
  if (h5::exists(f, "intruder")) {
    const h5::Node g = h5::open_group(f, "intruder");
    r.intruder_position_m = h5::read_doubles(g, "position_m", {t, 3});
    r.intruder_velocity_mps = h5::read_doubles(g, "velocity_mps", {t, 3});
    r.intruder_radius_m = h5::read_double_attr_or(g, "radius_m", NAN);
  }
  return r;
}

void add_fields_group(const std::string& path, const std::string& name, bool overwrite,
                      const std::function<void(const h5::Node&)>& fill) {
  {
    const h5::Node f = h5::open_file(path);
    if (h5::read_string_attr_or(f, "format", "") != kFieldsFormat)
      h5::fail(path, "", fmt::format("not a fields file (format '{}'; radar dem fields writes them)", kFieldsFormat));
    if (h5::exists(f, name) && !overwrite)
      throw DataError(path, fmt::format("/{} exists (an earlier analysis): --force to replace it", name));
  }
  AtomicFile out(path, true);
  std::filesystem::copy_file(path, out.temp_path(), std::filesystem::copy_options::overwrite_existing);
  {
    h5::Node f = h5::open_file_for_update(out.temp_path());
    if (h5::exists(f, name) && H5Ldelete(f.id(), name.c_str(), H5P_DEFAULT) < 0)
      throw DataError(path, fmt::format("/{}: cannot replace: {}", name, h5::hdf5_error()));
    fill(h5::create_group(f, name));
    h5::close_file(f);
  }
  out.commit();
}

FieldsSummary write_fields(const std::vector<std::string>& dumps, const std::string& out, const FieldsOptions& opt,
                           const DumpReaderOptions& dump_opt, const Provenance& prov, bool overwrite,
                           const FieldsProgress& progress) {
  opt.validate(), dump_opt.validate();
  if (dumps.empty()) throw ConfigError("fields: give at least one dump file");
  check_output_path(out, overwrite);
  const auto t0 = std::chrono::steady_clock::now();
  FieldsSummary sum;
  DumpFrame frame;
  FieldFrame fields;
  std::unique_ptr<CoarseGrainer> cg;
  std::unique_ptr<FieldsWriter> writer;
  double last = -INFINITY;
  for (const std::string& path : order_dump_files(dumps)) {
    DumpReader reader(path, dump_opt);
    ++sum.files;
    while (reader.next(frame)) {
      if (!cg) {
        sum.setup = setup_fields(opt, frame);
        cg = std::make_unique<CoarseGrainer>(sum.setup);
        Provenance p = prov;
        nlohmann::json j = options_json(sum.setup.options);
        j.update(options_json(dump_opt));
        p.options_json = j.dump();
        writer = std::make_unique<FieldsWriter>(out, sum.setup, p, overwrite);
      }
      if (frame.time_s < last)
        throw DataError(frame.source, fmt::format("a frame at t = {} s, before the one read before it ({} s)", frame.time_s, last));
      last = frame.time_s;
      cg->process(frame, fields);
      writer->append(fields);
      if (sum.frames++ == 0) sum.bed_particles = fields.bed_particles;
      if (progress) progress(sum.frames, double(sum.files - 1) / double(dumps.size()), frame.time_s);
    }
  }
  if (!writer) throw DataError(dumps.front(), "the dumps hold no frame");
  writer->commit();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace radar
