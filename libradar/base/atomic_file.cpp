#include "libradar/base/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "libradar/base/errors.h"

namespace radar {
namespace fs = std::filesystem;

namespace {
std::atomic<unsigned> temp_counter{0};
}

bool same_file(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  struct stat sa {}, sb {};
  if (::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

void check_output_path(const std::string& path, bool overwrite, const std::string& protect) {
  if (path.empty()) throw DataError("(output)", "empty output path");
  // Checked before `overwrite`: --force must never make the input its own output.
  if (same_file(path, protect)) throw DataError(path, "would overwrite the input");
  std::error_code ec;
  if (fs::exists(fs::symlink_status(path, ec)) && !overwrite)
    throw DataError(path, "exists (use --force to overwrite)");
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) throw DataError(path, "directory " + dir.string() + " does not exist");
  // Asked before anything runs (a recorder would otherwise connect, wait for its first block
  // and only then fail); access() answers for this process's user, root included.
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw DataError(path, "cannot write in directory " + dir.string() + ": " + std::strerror(errno));
}

void sync_to_disk(const std::string& path, const std::string& source) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw DataError(source, "cannot reopen " + path + ": " + std::strerror(errno));
  const bool synced = ::fsync(fd) == 0;
  const int sync_errno = errno;
  ::close(fd);
  if (!synced) throw DataError(source, std::string("cannot flush to disk: ") + std::strerror(sync_errno));
}

AtomicFile::AtomicFile(const std::string& final_path, bool overwrite, const std::string& protect)
    : final_(final_path) {
  check_output_path(final_, overwrite, protect);
  const fs::path p(final_);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  // Same directory as the final name: rename() is atomic only within one file system. The
  // leading dot hides the temporary from globs such as *.h5 run over the directory.
  temp_ = (dir / ("." + p.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                  std::to_string(temp_counter++)))
              .string();
}

AtomicFile::~AtomicFile() {
  if (!committed_ && !temp_.empty()) std::remove(temp_.c_str());
}

void AtomicFile::commit() {
  if (committed_) return;
  // fsync before rename: after a power cut the final name holds either the old file or
  // the complete new one, never a renamed but unwritten one.
  sync_to_disk(temp_, final_);
  if (std::rename(temp_.c_str(), final_.c_str()) != 0)
    throw DataError(final_, "cannot rename " + temp_ + " into place: " + std::strerror(errno));
  committed_ = true;
}

}  // namespace radar
