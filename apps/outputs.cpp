#include "apps/outputs.h"

#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"

namespace radar::app {
namespace {
namespace fs = std::filesystem;

// A path resolved once: its canonical name and, when it exists, its device and inode.
struct FileKey {
  std::string name;
  bool exists = false;
  std::pair<dev_t, ino_t> inode{};
};

FileKey key_of(const std::string& p) {
  FileKey k;
  k.name = canonical_path(p);
  struct stat st {};
  k.exists = ::stat(p.c_str(), &st) == 0;
  k.inode = {st.st_dev, st.st_ino};
  return k;
}

// Paths by key, each resolved once: a campaign of thousands of runs is checked in milliseconds.
class Seen {
 public:
  const std::string* find(const FileKey& k) const {
    if (auto it = by_name_.find(k.name); it != by_name_.end()) return &it->second;
    if (auto it = by_inode_.find(k.inode); k.exists && it != by_inode_.end()) return &it->second;
    return nullptr;
  }
  void add(const FileKey& k, const std::string& p) {
    by_name_.emplace(k.name, p);
    if (k.exists) by_inode_.emplace(k.inode, p);
  }

 private:
  std::map<std::string, std::string> by_name_;
  std::map<std::pair<dev_t, ino_t>, std::string> by_inode_;
};

}  // namespace

std::string canonical_path(const std::string& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  return (ec ? fs::absolute(p).lexically_normal() : c).string();
}

void refuse_outputs_over_inputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
  Seen in, out;
  for (const std::string& p : inputs)
    if (!p.empty()) in.add(key_of(p), p);
  for (const std::string& p : outputs) {
    if (p.empty()) continue;
    const FileKey k = key_of(p);
    if (const std::string* i = in.find(k))
      throw DataError(p, "would overwrite the input " + *i + " (refused, --force or not)");
    if (const std::string* o = out.find(k))
      throw DataError(p, "is also the output " + *o + " (two outputs cannot be one file)");
    out.add(k, p);
  }
}

bool make_output_dir(const std::string& dir) {
  std::error_code ec;
  const bool made = fs::create_directories(dir, ec);
  if (ec) throw DataError(dir, "cannot create the folder: " + ec.message());
  if (!fs::is_directory(dir, ec)) throw DataError(dir, "exists and is not a folder");
  return made;
}

void write_text_atomically(const std::string& path, const std::string& text, bool overwrite) {
  AtomicFile f(path, overwrite);
  {
    std::ofstream out(f.temp_path(), std::ios::binary);
    out << text;
    if (!out.flush()) throw DataError(path, "cannot write");
  }
  f.commit();
}

}  // namespace radar::app
