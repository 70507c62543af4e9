#include "libradar/dem/dump_reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>

#include "libradar/base/errors.h"

namespace radar {
namespace {

// The names a column may carry in a dump, per needed column (LAMMPS: x wrapped, xu unwrapped,
// xs scaled to the box).
struct ColumnNames {
  const char* names[3];
};
constexpr ColumnNames kNames[] = {{{"id"}},        {{"type"}},       {{"x", "xu", "xs"}}, {{"y", "yu", "ys"}},
                                  {{"z", "zu", "zs"}}, {{"vx"}},     {{"vy"}},            {{"vz"}},
                                  {{"radius"}},    {{"mass"}}};
constexpr const char* kLabel[] = {"id", "type", "x", "y", "z", "vx", "vy", "vz", "radius", "mass"};
constexpr const char* kField[] = {"column 'id'", "column 'type'", "column 'x'",  "column 'y'",      "column 'z'",
                                  "column 'vx'", "column 'vy'",   "column 'vz'", "column 'radius'", "column 'mass'"};

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

// "ITEM: NUMBER OF ATOMS" -> "NUMBER OF ATOMS"; "" when the line is not an ITEM.
std::string_view item(std::string_view line) {
  line = trim(line);
  return starts_with(line, "ITEM:") ? trim(line.substr(5)) : std::string_view{};
}

// A frame announcing more atoms than this is taken for corrupt before anything is allocated
// for it (the study's runs hold 2e5; memory grows only with the lines really read).
constexpr long long kMaxAtoms = 1LL << 31;

}  // namespace

const std::vector<Field<DumpReaderOptions>>& DumpReaderOptions::fields() {
  using O = DumpReaderOptions;
  static const std::vector<Field<O>> f = {
      number("timestep_s", &O::timestep_s, 0, 1, "s", "the engine's step, for dumps without ITEM: TIME (NaN: none)",
             Bounds::OpenLow, true)};
  return f;
}

void DumpReaderOptions::validate() const { validate_fields(*this, fields(), "dump"); }

DumpReader::DumpReader(const std::string& path, const DumpReaderOptions& opt) : path_(path), opt_(opt), lines_(path) {
  opt_.validate();
}

bool DumpReader::next_line(std::string_view& line) {
  if (has_pending_) {
    has_pending_ = false;
    line = pending_;
    return true;
  }
  return lines_.next(line);
}

void DumpReader::fail(const std::string& what) const {
  throw DataError(fmt::format("{}:{}", path_, lines_.line_number()), what);
}

std::string_view DumpReader::expect_line(const char* what) {
  std::string_view line;
  if (!next_line(line)) fail(fmt::format("truncated frame: the file ends where {} was due", what));
  return line;
}

double DumpReader::number(std::string_view field, const char* what) const {
  double v = 0;
  if (!parse_double(field, v)) fail(fmt::format("{}: '{}' is not a finite number", what, shown(field)));
  return v;
}

long long DumpReader::integer(std::string_view field, const char* what) const {
  long long v = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), v);
  if (r.ec != std::errc() || r.ptr != field.data() + field.size())
    fail(fmt::format("{}: '{}' is not an integer", what, shown(field)));
  return v;
}

void DumpReader::read_header_columns(std::string_view names) {
  split(names, ' ', fields_);
  ncols_ = fields_.size();
  col_.fill(-1);
  for (std::size_t k = 0; k < ncols_; ++k)
    for (int c = 0; c < kColumns; ++c)
      for (int n = 0; n < 3 && kNames[c].names[n]; ++n)
        if (fields_[k] == kNames[c].names[n]) {
          if (col_[c] >= 0) fail(fmt::format("ATOMS has two columns for '{}'", kLabel[c]));
          col_[c] = int(k);
          if (c >= X && c <= Z) scaled_[c - X] = n == 2;
        }
  for (int c = 0; c < Mass; ++c)
    if (col_[c] < 0)
      fail(fmt::format("ATOMS has no column '{}' (columns: {})", kLabel[c], trim(names)));
}

void DumpReader::read_atoms(DumpFrame& f, std::size_t count) {
  const bool mass = f.has_mass = col_[Mass] >= 0;
  std::vector<double>* real[] = {nullptr, nullptr, &f.x, &f.y, &f.z, &f.vx, &f.vy, &f.vz, &f.radius, &f.mass};
  f.id.clear(), f.type.clear(), f.mass.clear();
  for (int c = X; c <= Radius; ++c) real[c]->clear();
  std::string_view line;
  for (std::size_t i = 0; i < count; ++i) {
    if (!next_line(line)) fail(fmt::format("truncated frame: NUMBER OF ATOMS is {}, the file ends after {}", count, i));
    if (!item(line).empty())
      fail(fmt::format("count mismatch: NUMBER OF ATOMS is {}, the frame has {} atom lines", count, i));
    split(line, ' ', fields_);
    if (fields_.size() != ncols_)
      fail(fmt::format("{} fields where ATOMS names {} columns", fields_.size(), ncols_));
    f.id.push_back(integer(fields_[col_[Id]], kField[Id]));
    const long long t = integer(fields_[col_[Type]], kField[Type]);
    if (t < 0 || t > 1'000'000) fail(fmt::format("column 'type': {} is out of range", t));
    f.type.push_back(int(t));
    for (int c = X; c <= (mass ? Mass : Radius); ++c) real[c]->push_back(number(fields_[col_[c]], kField[c]));
    if (f.radius.back() <= 0) fail(fmt::format("column 'radius': {} is not positive", f.radius.back()));
    if (mass && f.mass.back() <= 0) fail(fmt::format("column 'mass': {} is not positive", f.mass.back()));
  }
  for (int d = 0; d < 3; ++d)
    if (scaled_[d])
      for (double& v : *real[X + d]) v = f.box[2 * d] + v * (f.box[2 * d + 1] - f.box[2 * d]);
}

// The items of one frame in the order LAMMPS writes them; TIME and UNITS optional.
bool DumpReader::next(DumpFrame& f) {
  std::string_view line;
  do
    if (!next_line(line)) return false;
  while (trim(line).empty());
  f.source = fmt::format("{}:{}", path_, lines_.line_number());
  f.time_from_dump = false;
  bool have_step = false;
  long long count = -1;
  for (;;) {
    const std::string_view it = item(line);
    if (it.empty()) fail(fmt::format("expected an ITEM: line, found '{}' (more atom lines than NUMBER OF ATOMS?)", shown(line)));
    if (it == "TIME") {
      f.time_s = number(trim(expect_line("the time")), "TIME"), f.time_from_dump = true;
    } else if (it == "UNITS") {
      expect_line("the units");
    } else if (it == "TIMESTEP") {
      f.timestep = integer(trim(expect_line("the timestep")), "TIMESTEP"), have_step = true;
    } else if (it == "NUMBER OF ATOMS") {
      count = integer(trim(expect_line("the number of atoms")), "NUMBER OF ATOMS");
      if (count < 0 || count > kMaxAtoms) fail(fmt::format("NUMBER OF ATOMS: {} is out of range", count));
    } else if (starts_with(it, "BOX BOUNDS")) {
      for (int d = 0; d < 3; ++d) {
        split(expect_line("the box bounds"), ' ', fields_);
        if (fields_.size() < 2 || fields_.size() > 3) fail("a box bound is 2 or 3 numbers");
        f.box[2 * d] = number(fields_[0], "BOX BOUNDS"), f.box[2 * d + 1] = number(fields_[1], "BOX BOUNDS");
      }
    } else if (starts_with(it, "ATOMS")) {
      if (!have_step || count < 0) fail("ITEM: ATOMS before the frame's TIMESTEP and NUMBER OF ATOMS");
      read_header_columns(it.substr(5));
      read_atoms(f, std::size_t(count));
      break;
    } else {
      fail(fmt::format("unknown item 'ITEM: {}'", shown(it)));
    }
    line = expect_line("the next ITEM");
  }
  if (!f.time_from_dump) {
    if (std::isnan(opt_.timestep_s))
      throw DataError(f.source, "the frame has no ITEM: TIME: give the engine's step (--timestep DT)");
    f.time_s = double(f.timestep) * opt_.timestep_s;
  }
  // The next non-blank line must start a frame: read it ahead to tell a count mismatch (more
  // atom lines than announced) at its own line.
  while (next_line(line))
    if (!trim(line).empty()) {
      if (item(line).empty())
        fail(fmt::format("count mismatch: more atom lines than NUMBER OF ATOMS ({})", count));
      pending_.assign(line), has_pending_ = true;
      break;
    }
  return true;
}

// Only a file's first lines are read: its first frame's header (ITEM: TIME and UNITS may come
// first), not its atoms.
std::vector<std::string> order_dump_files(const std::vector<std::string>& paths) {
  std::vector<std::pair<long long, std::string>> first;
  for (const std::string& p : paths) {
    LineReader lines(p);
    std::string_view line;
    long long step = 0;
    bool found = false;
    for (int n = 0; !found && n < 8 && lines.next(line);) {
      if (trim(line).empty()) continue;
      ++n;
      if (item(line) != "TIMESTEP") continue;
      const std::string_view v = lines.next(line) ? trim(line) : std::string_view{};
      const auto r = std::from_chars(v.data(), v.data() + v.size(), step);
      if (v.empty() || r.ec != std::errc() || r.ptr != v.data() + v.size())
        throw DataError(fmt::format("{}:{}", p, lines.line_number()), "TIMESTEP: not followed by an integer step");
      found = true;
    }
    if (!found) throw DataError(p, "holds no dump frame (no ITEM: TIMESTEP among its first lines)");
    first.emplace_back(step, p);
  }
  std::stable_sort(first.begin(), first.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (auto& [step, p] : first) out.push_back(std::move(p));
  return out;
}

}  // namespace radar
