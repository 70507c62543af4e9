#pragma once
// LIGGGHTS / LAMMPS `dump custom` text files (docs/dem.md, "Reading dumps"), streamed one
// frame at a time: memory holds one frame whatever the file's length. A file holds one frame
// or many; each frame is
//
//   [ITEM: TIME / t]  [ITEM: UNITS / u]  ITEM: TIMESTEP / n  ITEM: NUMBER OF ATOMS / N
//   ITEM: BOX BOUNDS ... / 3 lines (lo hi [tilt])  ITEM: ATOMS <names> / N lines
//
// with the ATOMS columns in any order, found by name: id, type, x|xu|xs, y|yu|ys, z|zu|zs,
// vx, vy, vz, radius, and optionally mass (others ignored). A frame's time is its ITEM: TIME
// where the dump has one, else TIMESTEP * timestep_s (LIGGGHTS writes no time). Bad input
// throws DataError "FILE:LINE: what" (a truncated frame, a missing column, a count that
// disagrees, a field that is not a finite number).
#include <array>
#include <cstddef>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "libradar/base/option_fields.h"
#include "libradar/base/text_lines.h"

namespace radar {

struct DumpReaderOptions {
  // The engine's step: a frame without ITEM: TIME is at TIMESTEP * timestep_s. NaN: not
  // given, and then a frame without ITEM: TIME is an error. (0, 1] s.
  double timestep_s = std::numeric_limits<double>::quiet_NaN();
  static const std::vector<Field<DumpReaderOptions>>& fields();
  void validate() const;
};

// One frame's particles, as arrays (i-th entry: the i-th ATOMS line). Reused from frame to
// frame: its arrays keep their capacity.
struct DumpFrame {
  long long timestep = 0;
  double time_s = 0;              // ITEM: TIME, or TIMESTEP * timestep_s
  bool time_from_dump = false;    // true: the dump's ITEM: TIME
  std::array<double, 6> box{};    // xlo xhi ylo yhi zlo zhi [m]
  std::vector<long long> id;
  std::vector<int> type;
  std::vector<double> x, y, z, vx, vy, vz, radius;  // [m], [m/s], [m]
  std::vector<double> mass;       // [kg]; empty when the dump has no mass column
  bool has_mass = false;          // the dump has a mass column
  std::string source;             // "FILE:LINE" of the frame's first line
  std::size_t size() const { return id.size(); }
};

class DumpReader {
 public:
  // DataError naming the path if it cannot be opened; ConfigError for bad options.
  DumpReader(const std::string& path, const DumpReaderOptions& opt = {});
  // The next frame into `frame` (its arrays reused); false at the end of the file.
  bool next(DumpFrame& frame);
  const std::string& path() const { return path_; }

 private:
  // The ATOMS columns this reader needs: where each is in a line.
  enum Column { Id, Type, X, Y, Z, Vx, Vy, Vz, Radius, Mass, kColumns };
  bool next_line(std::string_view& line);         // false at the end of the file
  [[noreturn]] void fail(const std::string& what) const;  // at the line last read
  std::string_view expect_line(const char* what);  // the next line, or a truncated-frame error
  double number(std::string_view field, const char* what) const;
  long long integer(std::string_view field, const char* what) const;
  void read_header_columns(std::string_view names);
  void read_atoms(DumpFrame& frame, std::size_t count);

  std::string path_;
  DumpReaderOptions opt_;
  LineReader lines_;
  std::string pending_;        // a line read ahead (the next frame's first ITEM), a copy
  bool has_pending_ = false;
  std::array<int, kColumns> col_{};
  std::array<bool, 3> scaled_{};  // xs/ys/zs: fractions of the box
  std::size_t ncols_ = 0;
  std::vector<std::string_view> fields_;
};

// Dump files in the order of their first frame's TIMESTEP (a shell's glob sorts dump.1000
// before dump.200); DataError naming a file that holds no frame.
std::vector<std::string> order_dump_files(const std::vector<std::string>& paths);

}  // namespace radar
