#include "apps/outputs.h"

#include <filesystem>
#include <fstream>

#include "libradar/base/atomic_file.h"
#include "libradar/base/errors.h"

namespace radar::app {
namespace {
namespace fs = std::filesystem;

bool one_file(const std::string& a, const std::string& b) {
  return canonical_path(a) == canonical_path(b) || same_file(a, b);
}

}  // namespace

std::string canonical_path(const std::string& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  return (ec ? fs::absolute(p).lexically_normal() : c).string();
}

void refuse_outputs_over_inputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const std::string& out = outputs[i];
    if (out.empty()) continue;
    for (const std::string& in : inputs)
      if (!in.empty() && one_file(out, in))
        throw DataError(out, "would overwrite the input " + in + " (refused, --force or not)");
    for (std::size_t j = 0; j < i; ++j)
      if (!outputs[j].empty() && one_file(out, outputs[j]))
        throw DataError(out, "is also the output " + outputs[j] + " (two outputs cannot be one file)");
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
