#include "libradar/recording/hdf5_io.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "libradar/base/errors.h"

namespace radar::h5 {
namespace {

// Called on every entry point: the setting is per thread in thread-safe HDF5 builds.
void quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

herr_t innermost(unsigned n, const H5E_error2_t* e, void* data) {
  if (n == 0 && e->desc) *static_cast<std::string*>(data) = e->desc;
  return 0;
}

std::string with_cause(const std::string& reason) {
  const std::string cause = hdf5_error();
  return cause.empty() ? reason : reason + " (HDF5: " + cause + ")";
}

const char* class_name(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER: return "an integer";
    case H5T_FLOAT: return "a float";
    case H5T_STRING: return "a string";
    case H5T_COMPOUND: return "a compound";
    case H5T_ARRAY: return "an array type";
    case H5T_ENUM: return "an enum";
    case H5T_VLEN: return "a variable-length sequence";
    default: return "an unsupported type";
  }
}

// An attribute or a whole dataset: the two read the same way apart from the call.
struct Value {
  hid_t id;
  bool is_attr;
  std::string source, label;
  Handle type() const { return Handle(is_attr ? H5Aget_type(id) : H5Dget_type(id), H5Tclose); }
  // The number of values, which the caller allocates for: DataError when a dataset declares
  // more than its file can hold. A few bytes of file declare 2^40 rows in chunks never
  // written (HDF5 reads them as fill values), and a bad_alloc followed (found by
  // fuzz_recording); gzip chunks inflate at most ~1030-fold. Attributes are stored whole.
  std::size_t count() const {
    Handle s(is_attr ? H5Aget_space(id) : H5Dget_space(id), H5Sclose);
    const hssize_t n = s.valid() ? H5Sget_simple_extent_npoints(s.id()) : -1;
    if (n < 0) fail(source, label, with_cause("cannot read its dataspace"));
    constexpr double kAnyBytes = 1 << 20, kMaxRatio = 1100;  // read whatever its storage
    const double bytes = 8.0 * static_cast<double>(n);         // as float64 (or char*) values
    if (!is_attr && bytes > kAnyBytes) {
      const double stored = static_cast<double>(H5Dget_storage_size(id));
      if (bytes > kMaxRatio * stored)
        fail(source, label, fmt::format("declares {} values but stores {} bytes (a corrupt file?)", n, stored));
    }
    return static_cast<std::size_t>(n);
  }
  void read(hid_t mem_type, void* buf) const {
    const herr_t st = is_attr ? H5Aread(id, mem_type, buf)
                              : H5Dread(id, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
    if (st < 0) fail(source, label, with_cause("cannot read"));
  }
};

std::vector<double> numbers(const Value& v, bool integers_only) {
  const Handle t = v.type();
  const H5T_class_t c = H5Tget_class(t.id());
  if (c != H5T_INTEGER && (integers_only || c != H5T_FLOAT))
    fail(v.source, v.label, std::string("expected ") + (integers_only ? "an integer" : "a number") +
                                ", found " + class_name(c));
  std::vector<double> out(v.count());
  if (!out.empty()) v.read(H5T_NATIVE_DOUBLE, out.data());  // HDF5 converts any width/order
  return out;
}

std::vector<std::string> strings(const Value& v) {
  const Handle t = v.type();
  const H5T_class_t c = H5Tget_class(t.id());
  if (c != H5T_STRING) fail(v.source, v.label, std::string("expected a string, found ") + class_name(c));
  const std::size_t n = v.count();
  std::vector<std::string> out(n);
  if (n == 0) return out;
  // HDF5 refuses to convert between character sets, so read in the file's own one.
  Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_cset(mem.id(), H5Tget_cset(t.id()));
  if (H5Tis_variable_str(t.id()) > 0) {
    H5Tset_size(mem.id(), H5T_VARIABLE);
    std::vector<char*> buf(n, nullptr);
    v.read(mem.id(), buf.data());
    for (std::size_t i = 0; i < n; ++i) out[i] = buf[i] ? buf[i] : "";
    hsize_t dims[1] = {n};
    Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
    H5Dvlen_reclaim(mem.id(), space.id(), H5P_DEFAULT, buf.data());
    return out;
  }
  const std::size_t size = H5Tget_size(t.id());
  const H5T_str_t pad = H5Tget_strpad(t.id());
  H5Tset_size(mem.id(), size);
  H5Tset_strpad(mem.id(), pad);
  std::vector<char> buf(size * n);
  v.read(mem.id(), buf.data());
  for (std::size_t i = 0; i < n; ++i) {
    std::string s(buf.data() + i * size, size);
    s.resize(std::strlen(s.c_str()));  // NUL-terminated or NUL-padded
    if (pad == H5T_STR_SPACEPAD) s.erase(s.find_last_not_of(' ') + 1);
    out[i] = s;
  }
  return out;
}

Handle open_attr(const Node& obj, const std::string& name) {
  quiet();
  const htri_t ex = H5Aexists(obj.id(), name.c_str());
  if (ex < 0) fail(obj.source, attr_label(obj, name), with_cause("cannot look it up"));
  if (ex == 0) return Handle();
  Handle a(H5Aopen(obj.id(), name.c_str(), H5P_DEFAULT), H5Aclose);
  if (!a.valid()) fail(obj.source, attr_label(obj, name), with_cause("cannot open"));
  return a;
}

Handle required_attr(const Node& obj, const std::string& name) {
  Handle a = open_attr(obj, name);
  if (!a.valid()) fail(obj.source, attr_label(obj, name), "missing");
  return a;
}

double one(const std::vector<double>& v, const Node& obj, const std::string& name) {
  if (v.size() != 1) fail(obj.source, attr_label(obj, name), fmt::format("expected one value, found {}", v.size()));
  return v[0];
}

// Replaces an attribute of the same name, so that writers may set a value twice.
Handle new_attr(const Node& obj, const std::string& name, hid_t type, hid_t space) {
  quiet();
  if (H5Aexists(obj.id(), name.c_str()) > 0) H5Adelete(obj.id(), name.c_str());
  Handle a(H5Acreate2(obj.id(), name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.valid()) fail(obj.source, attr_label(obj, name), with_cause("cannot create"));
  return a;
}

Handle utf8_vlen_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.id(), H5T_VARIABLE);
  H5Tset_cset(t.id(), H5T_CSET_UTF8);
  return t;
}

Handle simple_space(const std::vector<hsize_t>& dims) {
  return Handle(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
}

}  // namespace

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    close();
    id_ = o.id_;
    closer_ = o.closer_;
    o.id_ = -1;
  }
  return *this;
}

herr_t Handle::close() {
  herr_t st = 0;
  if (id_ >= 0 && closer_) st = closer_(id_);
  id_ = -1;
  return st;
}

void fail(const std::string& source, const std::string& object, const std::string& reason) {
  throw DataError(source, object.empty() ? reason : object + ": " + reason);
}

std::string attr_label(const Node& obj, const std::string& name) {
  return (obj.name == "/" ? std::string("root") : obj.name) + " attribute " + name;
}

std::string hdf5_error() {
  std::string msg;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost, &msg);
  H5Eclear2(H5E_DEFAULT);
  return msg;
}

std::string shape_string(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (std::size_t i = 0; i < dims.size(); ++i)
    s += (i ? ", " : "") + (dims[i] == kAnyDim ? std::string("*") : std::to_string(dims[i]));
  return s + "]";
}

void open_library() {
  H5open();
  quiet();
}

Node open_file(const std::string& path) {
  quiet();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    if (!std::filesystem::exists(path, ec)) fail(path, "", "cannot open: no such file");
    fail(path, "", "cannot open: not a regular file");
  }
  if (!std::ifstream(path, std::ios::binary)) fail(path, "", std::string("cannot open: ") + std::strerror(errno));
  // H5Fis_hdf5 looks for the signature only, so empty and foreign files stop here, while
  // a truncated HDF5 file is caught by H5Fopen comparing the stored end of file.
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    fail(path, "", std::filesystem::file_size(path, ec) == 0 ? "empty file, not HDF5" : "not an HDF5 file");
  }
  Node f{Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose), path, "/"};
  if (f.handle.valid()) return f;
  const std::string cause = hdf5_error();
  // A SWMR writer that is still writing, or was killed, leaves the superblock marked "open
  // for write": a plain open refuses the file, a SWMR read opens it. Only then, because a
  // SWMR read skips the end-of-file check that catches truncated files.
  if (cause.find("already open for write") != std::string::npos) {
    f.handle = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT), H5Fclose);
    if (f.handle.valid()) return f;
    H5Eclear2(H5E_DEFAULT);
  }
  fail(path, "", "cannot open as HDF5 (truncated or corrupt?)" + (cause.empty() ? "" : " (HDF5: " + cause + ")"));
}

namespace {
Handle file_access(bool latest_format) {
  // STRONG: closing the file closes whatever is still open under it, so a close really
  // flushes before the temporary is renamed into place.
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fclose_degree(fapl.id(), H5F_CLOSE_STRONG);
  if (latest_format) H5Pset_libver_bounds(fapl.id(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  return fapl;
}
}  // namespace

Node create_file(const std::string& path, const std::string& source, bool latest_format) {
  quiet();
  const Handle fapl = file_access(latest_format);
  Node f{Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.id()), H5Fclose), source, "/"};
  if (!f.handle.valid()) fail(source, "", with_cause("cannot create " + path));
  return f;
}

Node open_file_for_update(const std::string& path) {
  quiet();
  const Handle fapl = file_access(false);
  Node f{Handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.id()), H5Fclose), path, "/"};
  if (!f.handle.valid()) fail(path, "", with_cause("cannot open for writing"));
  return f;
}

void close_file(Node& file) {
  if (file.handle.close() < 0) fail(file.source, "", with_cause("cannot close (disk full?)"));
}

bool exists(const Node& parent, const std::string& name) {
  quiet();
  const htri_t ex = H5Lexists(parent.id(), name.c_str(), H5P_DEFAULT);
  if (ex < 0) fail(parent.source, parent.child(name), with_cause("cannot look it up"));
  return ex > 0;
}

Node open_group(const Node& parent, const std::string& name) {
  if (!exists(parent, name)) fail(parent.source, parent.child(name), "missing");
  Node g{Handle(H5Gopen2(parent.id(), name.c_str(), H5P_DEFAULT), H5Gclose), parent.source, parent.child(name)};
  if (!g.handle.valid()) fail(parent.source, g.name, with_cause("cannot open as a group"));
  return g;
}

Node create_group(const Node& parent, const std::string& name) {
  quiet();
  Node g{Handle(H5Gcreate2(parent.id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose),
         parent.source, parent.child(name)};
  if (!g.handle.valid()) fail(parent.source, g.name, with_cause("cannot create group"));
  return g;
}

Node open_dataset(const Node& parent, const std::string& name) {
  if (!exists(parent, name)) fail(parent.source, parent.child(name), "missing");
  // No chunk cache: the readers stream through each dataset once, and whole chunks then go
  // straight into the caller's buffer instead of through a cached copy.
  const Handle dapl(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose);
  H5Pset_chunk_cache(dapl.id(), H5D_CHUNK_CACHE_NSLOTS_DEFAULT, 0, H5D_CHUNK_CACHE_W0_DEFAULT);
  Node d{Handle(H5Dopen2(parent.id(), name.c_str(), dapl.id()), H5Dclose), parent.source, parent.child(name)};
  if (!d.handle.valid()) fail(parent.source, d.name, with_cause("cannot open as a dataset"));
  return d;
}

std::vector<hsize_t> dataset_shape(const Node& dset) {
  Handle s(H5Dget_space(dset.id()), H5Sclose);
  const int rank = s.valid() ? H5Sget_simple_extent_ndims(s.id()) : -1;
  if (rank < 0) fail(dset.source, dset.name, with_cause("cannot read its dataspace"));
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(s.id(), dims.data(), nullptr);
  return dims;
}

bool has_attr(const Node& obj, const std::string& name) { return open_attr(obj, name).valid(); }

std::string read_string_attr(const Node& obj, const std::string& name) {
  const Handle a = required_attr(obj, name);
  const auto v = strings(Value{a.id(), true, obj.source, attr_label(obj, name)});
  if (v.size() != 1) fail(obj.source, attr_label(obj, name), fmt::format("expected one string, found {}", v.size()));
  return v[0];
}

long long read_int_attr(const Node& obj, const std::string& name) {
  const Handle a = required_attr(obj, name);
  // Integers up to 2^53 survive the trip through double, far beyond any count stored here.
  const double v = one(numbers(Value{a.id(), true, obj.source, attr_label(obj, name)}, true), obj, name);
  // A uint64 of 2^64 - 1 reads as 1.8e19, which no long long holds: casting it was undefined
  // behaviour (found by fuzz_recording).
  if (!(v >= -9223372036854775808.0 && v < 9223372036854775808.0))
    fail(obj.source, attr_label(obj, name), fmt::format("{} is beyond the range of a 64-bit integer", v));
  return static_cast<long long>(v);
}

double read_double_attr(const Node& obj, const std::string& name) {
  const Handle a = required_attr(obj, name);
  return one(numbers(Value{a.id(), true, obj.source, attr_label(obj, name)}, false), obj, name);
}

std::vector<double> read_doubles_attr(const Node& obj, const std::string& name, std::size_t n) {
  const Handle a = required_attr(obj, name);
  auto v = numbers(Value{a.id(), true, obj.source, attr_label(obj, name)}, false);
  if (v.size() != n) fail(obj.source, attr_label(obj, name), fmt::format("expected {} values, found {}", n, v.size()));
  return v;
}

std::string read_string_attr_or(const Node& obj, const std::string& name, const std::string& fallback) {
  return has_attr(obj, name) ? read_string_attr(obj, name) : fallback;
}

double read_double_attr_or(const Node& obj, const std::string& name, double fallback) {
  return has_attr(obj, name) ? read_double_attr(obj, name) : fallback;
}

void write_string_attr(const Node& obj, const std::string& name, const std::string& value) {
  const Handle t = utf8_vlen_type();
  const Handle s(H5Screate(H5S_SCALAR), H5Sclose);
  const Handle a = new_attr(obj, name, t.id(), s.id());
  const char* p = value.c_str();
  if (H5Awrite(a.id(), t.id(), &p) < 0) fail(obj.source, attr_label(obj, name), with_cause("cannot write"));
}

void write_int_attr(const Node& obj, const std::string& name, long long value) {
  const Handle s(H5Screate(H5S_SCALAR), H5Sclose);
  const Handle a = new_attr(obj, name, H5T_STD_I64LE, s.id());
  if (H5Awrite(a.id(), H5T_NATIVE_LLONG, &value) < 0) fail(obj.source, attr_label(obj, name), with_cause("cannot write"));
}

void write_double_attr(const Node& obj, const std::string& name, double value) {
  const Handle s(H5Screate(H5S_SCALAR), H5Sclose);
  const Handle a = new_attr(obj, name, H5T_IEEE_F64LE, s.id());
  if (H5Awrite(a.id(), H5T_NATIVE_DOUBLE, &value) < 0) fail(obj.source, attr_label(obj, name), with_cause("cannot write"));
}

void write_doubles_attr(const Node& obj, const std::string& name, const double* values, std::size_t n) {
  const Handle s = simple_space({n});
  const Handle a = new_attr(obj, name, H5T_IEEE_F64LE, s.id());
  if (H5Awrite(a.id(), H5T_NATIVE_DOUBLE, values) < 0) fail(obj.source, attr_label(obj, name), with_cause("cannot write"));
}

std::vector<double> read_doubles(const Node& parent, const std::string& name,
                                 const std::vector<hsize_t>& expected, std::vector<hsize_t>* found) {
  const Node d = open_dataset(parent, name);
  const auto dims = dataset_shape(d);
  bool ok = dims.size() == expected.size();
  for (std::size_t i = 0; ok && i < dims.size(); ++i) ok = expected[i] == kAnyDim || expected[i] == dims[i];
  if (!ok) fail(d.source, d.name, "shape " + shape_string(dims) + ", expected " + shape_string(expected));
  if (found) *found = dims;
  return numbers(Value{d.id(), false, d.source, d.name}, false);
}

void write_doubles(const Node& parent, const std::string& name, const double* data, const std::vector<hsize_t>& dims) {
  quiet();
  const Handle s = simple_space(dims);
  const Handle d(H5Dcreate2(parent.id(), name.c_str(), H5T_IEEE_F64LE, s.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!d.valid()) fail(parent.source, parent.child(name), with_cause("cannot create dataset"));
  if (H5Sget_simple_extent_npoints(s.id()) > 0 &&
      H5Dwrite(d.id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(parent.source, parent.child(name), with_cause("cannot write"));
}

std::vector<std::string> read_strings(const Node& parent, const std::string& name, std::size_t n) {
  const Node d = open_dataset(parent, name);
  auto v = strings(Value{d.id(), false, d.source, d.name});
  if (v.size() != n) fail(d.source, d.name, fmt::format("expected {} strings, found {}", n, v.size()));
  return v;
}

void write_strings(const Node& parent, const std::string& name, const std::vector<std::string>& values) {
  quiet();
  const Handle t = utf8_vlen_type();
  const Handle s = simple_space({values.size()});
  const Handle d(H5Dcreate2(parent.id(), name.c_str(), t.id(), s.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!d.valid()) fail(parent.source, parent.child(name), with_cause("cannot create dataset"));
  std::vector<const char*> p;
  for (const auto& v : values) p.push_back(v.c_str());
  if (!p.empty() && H5Dwrite(d.id(), t.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0)
    fail(parent.source, parent.child(name), with_cause("cannot write"));
}

}  // namespace radar::h5
