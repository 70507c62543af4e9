#include "libradar/recording/recording_live.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <stdexcept>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"
#include "libradar/recording/hdf5_io.h"
#include "libradar/recording/recording_layout.h"

namespace radar {
using namespace detail;

struct LiveRecordingWriter::Impl {
  std::string path;
  RecordingInfo info;
  h5::Node file, iq, gaps;
  std::size_t written = 0;
  std::uint64_t gaps_end = 0;  // end of the last gap recorded
  hsize_t num_gaps = 0;
  SampleEncoder encoder;
  std::vector<std::uint8_t> zeros;  // one chunk of zero samples, for append_zeros
  bool finished = false;
  bool failed = false;  // a write or flush failed (disk full): the file is left as last flushed
  int fd = -1;          // the same file, for posix_fallocate (HDF5's own descriptor is its business)

  // Space for what HDF5 may write before the next call is taken from the file system first:
  // a full disk (or a file size limit) then fails here, before HDF5 has written half a flush
  // (a superblock whose end-of-file lies past the data, which no reader can open). Each
  // flush truncates the file back to HDF5's end of allocation, so this is asked every time.
  void ensure_room(std::uint64_t bytes) {
    haddr_t eoa = 0;
    if (H5Fget_eoa(file.id(), &eoa) < 0) h5::fail(path, "", "cannot read the end of allocation: " + h5::hdf5_error());
    const std::uint64_t chunk_bytes = std::uint64_t(info.chunk_samples) * info.num_receivers() * 2 * 4;
    const auto want = static_cast<off_t>(eoa + bytes + 2 * chunk_bytes + kMetadataSlack);
    struct stat st {};
    if (::fstat(fd, &st) == 0 && st.st_size >= want) return;
    int err = ::posix_fallocate(fd, 0, want + kAhead);
    if (err) err = ::posix_fallocate(fd, 0, want);
    if (err == EINVAL || err == EOPNOTSUPP) return;  // a file system without it: HDF5's write will tell
    if (err) {
      errno = err;  // for the caller's message (the recorder names ENOSPC, EDQUOT, EFBIG)
      throw DataError(path, std::string("cannot write: ") + std::strerror(err));
    }
  }
  // HDF5 allocates a chunk's space only when it leaves the chunk cache (1 MiB) or at a
  // flush: the cache, the chunk index, object headers and /gaps, with room to spare.
  static constexpr std::uint64_t kMetadataSlack = 4 << 20;
  static constexpr off_t kAhead = 8 << 20;                  // fewer fallocate calls

  void check_open(const char* what) const {
    if (finished) throw std::logic_error(std::string("LiveRecordingWriter::") + what + " after finish()");
  }
  void append(const void* buf, hid_t mem_type, std::size_t count) {
    ensure_room(std::uint64_t(count) * info.num_receivers() * 2 * 4);
    guard([&] { append_rows(iq, written, count, mem_type, buf); });
    written += count;
  }
  template <typename F>
  void guard(const F& fn) {
    try {
      fn();
    } catch (...) {
      failed = true;
      throw;
    }
  }
};

LiveRecordingWriter::LiveRecordingWriter(const std::string& path, const RecordingInfo& info, const Provenance& prov,
                                         bool overwrite)
    : impl_(std::make_unique<Impl>()) {
  validate_for_writing(info);
  check_output_path(path, overwrite);
  Impl& m = *impl_;
  m.path = path;
  m.info = info;
  // Made under a hidden name and renamed once SWMR writing has started: until then the file
  // is an ordinary HDF5 file being written, which a kill leaves unreadable. From the rename
  // on, the final name always holds a file that opens.
  const std::filesystem::path final_path(path);
  const std::string making =
      (final_path.parent_path() / ("." + final_path.filename().string() + ".making-" + std::to_string(::getpid()))).string();
  m.file = h5::create_file(making, path, true);
  try {
    // Every object and attribute exists before SWMR writing starts, which forbids adding any.
    m.iq = write_layout(m.file, info, prov, true);
    m.gaps = create_extendable(m.file, "gaps", H5T_STD_I64LE, {2}, 64);
    if (H5Fstart_swmr_write(m.file.id()) < 0) h5::fail(path, "", "cannot start SWMR writing: " + h5::hdf5_error());
    m.fd = ::open(making.c_str(), O_RDWR | O_CLOEXEC);
    if (m.fd < 0) h5::fail(path, "", std::string("cannot open: ") + std::strerror(errno));
    if (std::rename(making.c_str(), path.c_str()) != 0) h5::fail(path, "", std::string("cannot create: ") + std::strerror(errno));
  } catch (...) {
    // Nothing recorded yet: a half-made file would only be in the way.
    if (m.fd >= 0) ::close(m.fd);
    m.gaps.handle.close(), m.iq.handle.close(), m.file.handle.close();
    std::remove(making.c_str());
    throw;
  }
}

LiveRecordingWriter::~LiveRecordingWriter() {
  Impl& m = *impl_;
  if (m.fd >= 0) ::close(m.fd);
  if (!m.failed) {
    // Closed cleanly, recording_complete = 0. A plain open and close trims what
    // ensure_room allocated beyond HDF5's end (the SWMR close leaves it).
    m.gaps.handle.close(), m.iq.handle.close(), m.file.handle.close();
    if (!m.finished) {
      const hid_t f = H5Fopen(m.path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      if (f >= 0) H5Fclose(f);
      H5Eclear2(H5E_DEFAULT);
    }
    return;
  }
  // After a failed write HDF5's close would write metadata that points at chunks it could
  // not write, and in 1.10 a failed close crashes the library's exit handler: the file is
  // left exactly as its last flush made it, as a crash would leave it.
  m.gaps.handle.release(), m.iq.handle.release(), m.file.handle.release();
}

void LiveRecordingWriter::append_raw(const void* samples, std::size_t count) {
  Impl& m = *impl_;
  m.check_open("append_raw");
  // The file's own (little-endian) type as the memory type: HDF5 copies without converting.
  if (count) m.append(samples, file_sample_type(m.info.sample_type), count);
}

void LiveRecordingWriter::append_volts(const double* volts, std::size_t count) {
  Impl& m = *impl_;
  m.check_open("append_volts");
  if (count == 0) return;
  const auto enc = m.encoder.encode(m.info, volts, count, m.written, m.path);
  m.append(enc.data, enc.mem_type, count);
}

void LiveRecordingWriter::append_zeros(std::size_t count) {
  Impl& m = *impl_;
  m.check_open("append_zeros");
  // All-zero bytes are 0 in int16 and 0.0 in float32.
  const std::size_t chunk = m.info.chunk_samples, bytes_per_sample = m.info.num_receivers() * 2 * 4;
  if (m.zeros.empty()) m.zeros.assign(chunk * bytes_per_sample, 0);
  for (std::size_t done = 0; done < count; done += chunk)
    m.append(m.zeros.data(), file_sample_type(m.info.sample_type), std::min(chunk, count - done));
}

void LiveRecordingWriter::add_gap(std::uint64_t file_index, std::uint64_t missing) {
  Impl& m = *impl_;
  m.check_open("add_gap");
  if (missing < 1 || file_index < m.gaps_end)
    throw std::invalid_argument("LiveRecordingWriter::add_gap: gaps in order, not overlapping, of >= 1 sample");
  const std::int64_t row[2] = {static_cast<std::int64_t>(file_index), static_cast<std::int64_t>(missing)};
  m.ensure_room(16);
  m.guard([&] { append_rows(m.gaps, m.num_gaps, 1, H5T_NATIVE_INT64, row); });
  ++m.num_gaps;
  m.gaps_end = file_index + missing;
}

void LiveRecordingWriter::flush() {
  Impl& m = *impl_;
  m.check_open("flush");
  m.ensure_room(0);
  if (H5Fflush(m.file.id(), H5F_SCOPE_LOCAL) < 0) {
    m.failed = true;
    h5::fail(m.path, "", "cannot flush (disk full?): " + h5::hdf5_error());
  }
}

std::size_t LiveRecordingWriter::samples_written() const { return impl_->written; }
const std::string& LiveRecordingWriter::path() const { return impl_->path; }

void LiveRecordingWriter::finish(const std::string& incomplete_reason) {
  Impl& m = *impl_;
  if (m.finished) return;
  flush();
  m.finished = true;
  m.gaps.handle.close(), m.iq.handle.close();
  h5::close_file(m.file);
  // Attributes cannot change under SWMR: mark the file complete in a plain read-write open.
  h5::Node f = h5::open_file_for_update(m.path);
  if (incomplete_reason.empty()) h5::write_int_attr(f, kComplete, 1);
  else h5::write_string_attr(f, kIncompleteReason, incomplete_reason);
  h5::close_file(f);
  sync_to_disk(m.path, m.path);
}

}  // namespace radar
