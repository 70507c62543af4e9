#pragma once
// A thin RAII layer over the HDF5 C API for the toolkit's file formats (docs/format.md).
// Readers accept what h5py writes (DESIGN.md §4): variable- or fixed-length strings, integers
// of any width and sign, float32 or float64, and a 1-element array where a scalar is meant.
// Every failure throws DataError(file, "<object>: <reason>"); HDF5's own error printing is
// switched off so that the library never writes to stderr.
#include <hdf5.h>

#include <cstddef>
#include <string>
#include <vector>

namespace radar::h5 {

// Owns one hid_t and releases it with the matching H5?close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Handle() { close(); }
  Handle(Handle&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  hid_t id() const { return id_; }
  bool valid() const { return id_ >= 0; }
  herr_t close();  // the close status (< 0: HDF5 failed, e.g. could not flush); leaves it empty
  // Forgets the id without closing it: for a file whose writes failed, which HDF5 must not
  // be asked to flush again (see LiveRecordingWriter).
  void release() { id_ = -1; }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// An open file, group or dataset, with what an error message needs to name it.
struct Node {
  Handle handle;
  std::string source;  // the file named in errors (the final path, never a temporary)
  std::string name;    // the object's path inside the file, "/" for the root group
  hid_t id() const { return handle.id(); }
  std::string child(const std::string& n) const { return name == "/" ? "/" + n : name + "/" + n; }
};

inline constexpr hsize_t kAnyDim = static_cast<hsize_t>(-1);  // shape wildcard

// Throws DataError(source, object + ": " + reason); object "" for the file as a whole.
[[noreturn]] void fail(const std::string& source, const std::string& object, const std::string& reason);
// "root attribute format" or "/scene attribute bed_surface_z_m".
std::string attr_label(const Node& obj, const std::string& name);
// The most specific message on HDF5's error stack ("" if none); clears the stack.
std::string hdf5_error();
std::string shape_string(const std::vector<hsize_t>& dims);  // "[N, R, 2]"

// Read-only; DataError if missing or not HDF5. A file a SWMR writer holds open (or held when
// it was killed) is opened for SWMR reading: it holds what the writer last flushed.
// HDF5 set up in the calling thread: call it from the main thread before worker threads use
// HDF5 (a thread-safe library first opened in a worker cannot close itself at exit: "HDF5:
// infinite loop closing library").
void open_library();
Node open_file(const std::string& path);
// Creates (truncates) `path`; errors name `source` (the final path of an AtomicFile).
// latest_format: HDF5 1.10's file format (libver bounds LATEST), which SWMR writing needs.
Node create_file(const std::string& path, const std::string& source, bool latest_format = false);
Node open_file_for_update(const std::string& path);  // read-write, not SWMR
void close_file(Node& file);  // closes everything under it; DataError if HDF5 cannot flush

bool exists(const Node& parent, const std::string& name);  // a link of that name
Node open_group(const Node& parent, const std::string& name);
Node create_group(const Node& parent, const std::string& name);
Node open_dataset(const Node& parent, const std::string& name);
std::vector<hsize_t> dataset_shape(const Node& dset);

bool has_attr(const Node& obj, const std::string& name);
std::string read_string_attr(const Node& obj, const std::string& name);
long long read_int_attr(const Node& obj, const std::string& name);
double read_double_attr(const Node& obj, const std::string& name);
std::vector<double> read_doubles_attr(const Node& obj, const std::string& name, std::size_t n);
// Optional attributes: the fallback when absent, still DataError when present but malformed.
std::string read_string_attr_or(const Node& obj, const std::string& name, const std::string& fallback);
double read_double_attr_or(const Node& obj, const std::string& name, double fallback);

// Writers store what h5py stores: variable-length UTF-8 strings, int64, float64.
void write_string_attr(const Node& obj, const std::string& name, const std::string& value);
void write_int_attr(const Node& obj, const std::string& name, long long value);
void write_double_attr(const Node& obj, const std::string& name, double value);
void write_doubles_attr(const Node& obj, const std::string& name, const double* values, std::size_t n);

// A whole numeric dataset as float64, row-major. DataError unless its shape matches
// `expected` (kAnyDim matches any length); the shape found goes to *found if given.
std::vector<double> read_doubles(const Node& parent, const std::string& name,
                                 const std::vector<hsize_t>& expected,
                                 std::vector<hsize_t>* found = nullptr);
void write_doubles(const Node& parent, const std::string& name, const double* data,
                   const std::vector<hsize_t>& dims);
std::vector<std::string> read_strings(const Node& parent, const std::string& name, std::size_t n);
void write_strings(const Node& parent, const std::string& name, const std::vector<std::string>& values);

}  // namespace radar::h5
