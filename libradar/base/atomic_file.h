#pragma once
// Output files appear complete or not at all: written under a temporary name in the same
// directory, renamed over the final name on commit, removed otherwise.
#include <string>

namespace radar {

class AtomicFile {
 public:
  // Throws DataError if `final_path` exists and !overwrite, or if it names `protect` (the
  // input file: never write over the input).
  AtomicFile(const std::string& final_path, bool overwrite, const std::string& protect = "");
  ~AtomicFile();  // removes the temporary unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& temp_path() const { return temp_; }
  const std::string& final_path() const { return final_; }
  void commit();  // rename(temp, final); DataError on failure

 private:
  std::string final_, temp_;
  bool committed_ = false;
};

// What AtomicFile checks before writing: DataError if `path` exists and !overwrite, names
// `protect`, or lies in a directory that does not exist. For writers that write in place.
void check_output_path(const std::string& path, bool overwrite, const std::string& protect = "");

// fsync(path): written data survive a power cut. DataError naming `source` on failure.
void sync_to_disk(const std::string& path, const std::string& source);

// True when both paths name the same existing file (after links and ./ are resolved).
bool same_file(const std::string& a, const std::string& b);

}  // namespace radar
