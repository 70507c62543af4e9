#include "libradar/files/trajectory_csv.h"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <optional>

#include "libradar/base/errors.h"
#include "libradar/base/text_lines.h"

namespace radar {

void TrajectoryCsvOptions::validate() const {
  require(std::isnan(contact_z_m) || (contact_z_m >= -100 && contact_z_m <= 100), "trajectory_csv.contact_z_m",
          contact_z_m, "in [-100, 100] m, or NaN (not given)");
}

namespace {

enum Role { kTime, kDepth, kZ, kX, kY, kVz, kSpeedDown, kRoles };
enum class Kind { Time, Length, Speed };

struct RoleName {
  const char* name;
  Role role;
};
// No name holds an underscore: in `name_unit` the unit is what follows the last one.
constexpr std::array<RoleName, 12> kNames{{{"time", kTime}, {"t", kTime}, {"depth", kDepth}, {"penetration", kDepth},
                                           {"z", kZ}, {"height", kZ}, {"x", kX}, {"y", kY}, {"vz", kVz},
                                           {"v", kSpeedDown}, {"velocity", kSpeedDown}, {"speed", kSpeedDown}}};
constexpr const char* kRoleLabel[kRoles] = {"time", "depth", "z", "x", "y", "vz", "v"};

Kind kind_of(Role r) { return r == kTime ? Kind::Time : r == kVz || r == kSpeedDown ? Kind::Speed : Kind::Length; }

std::optional<Role> role_of(std::string_view name) {
  for (const auto& n : kNames)
    if (iequal(name, n.name)) return n.role;
  return std::nullopt;
}

// The factor to SI, or 0 for a unit this kind does not accept. Units are exact: SI prefixes
// differ by case (ms, Ms), so "MS" is not read as milliseconds.
double unit_factor(Kind k, std::string_view u) {
  switch (k) {
    case Kind::Time: return u == "s" ? 1.0 : u == "ms" ? 1e-3 : 0.0;
    case Kind::Length: return u == "m" ? 1.0 : u == "mm" ? 1e-3 : 0.0;
    case Kind::Speed: return u == "m/s" || u == "mps" ? 1.0 : u == "mm/s" || u == "mmps" ? 1e-3 : 0.0;
  }
  return 0.0;
}

const char* accepted_units(Kind k) {
  return k == Kind::Time ? "s or ms" : k == Kind::Length ? "m or mm" : "m/s or mm/s (also written mps, mmps)";
}

const char* si_unit(Kind k) { return k == Kind::Time ? "s" : k == Kind::Length ? "m" : "mps"; }

struct Column {
  std::string text;  // the header field as written, for messages
  std::optional<Role> role;
  double factor = 1.0;
};

// One header field: `name [unit]`, `name (unit)`, `name_unit`, or a bare name. Returns the
// column; a recognised name with no unit or an unknown one is a DataError.
Column parse_header_field(std::string_view f, const std::string& path, std::size_t line, std::size_t col) {
  f = trim(f);
  if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = trim(f.substr(1, f.size() - 2));
  Column c;
  c.text = std::string(f);
  std::string_view name = f, unit;
  bool has_unit = false;
  const char close = f.empty() ? '\0' : f.back();
  if (close == ']' || close == ')') {
    const std::size_t open = f.rfind(close == ']' ? '[' : '(');
    if (open != f.npos) {
      name = trim(f.substr(0, open));
      unit = trim(f.substr(open + 1, f.size() - open - 2));
      has_unit = true;
    }
  } else if (const std::size_t us = f.rfind('_'); us != f.npos && role_of(f.substr(0, us))) {
    name = f.substr(0, us);
    unit = f.substr(us + 1);
    has_unit = true;
  }
  c.role = role_of(name);
  if (!c.role) return c;
  const Kind k = kind_of(*c.role);
  const std::string where = fmt::format("line {}, column {} '{}'", line, col, c.text);
  if (!has_unit)
    throw DataError(path, fmt::format("{}: {} has no unit (write {}_{} or {} [{}]; units: {})", where,
                                      kRoleLabel[*c.role], std::string(name), si_unit(k), std::string(name),
                                      si_unit(k), accepted_units(k)));
  c.factor = unit_factor(k, unit);
  if (c.factor == 0.0)
    throw DataError(path, fmt::format("{}: unknown unit '{}' for {} (accepted: {})", where, std::string(unit),
                                      kRoleLabel[*c.role], accepted_units(k)));
  return c;
}

}  // namespace

IntruderTrajectory read_trajectory_csv(const std::string& path, const TrajectoryCsvOptions& opt) {
  opt.validate();
  LineReader lines(path);
  std::string_view line;
  bool found = false;
  while (!found && lines.next(line)) found = !skippable(line);
  if (!found) throw DataError(path, "empty: no header line (expected e.g. time_s,depth_m)");
  if (lines.line_number() == 1) line = without_bom(line);
  const std::size_t header_line = lines.line_number();
  // ';' before ',': a file with a decimal comma separates fields with ';'.
  const char delim = line.find('\t') != line.npos ? '\t' : line.find(';') != line.npos ? ';' : ',';
  std::vector<std::string_view> fields;
  split(line, delim, fields);

  std::vector<Column> cols;
  std::array<long, kRoles> at;
  at.fill(-1);
  IntruderTrajectory t;
  t.path = path;
  for (std::size_t j = 0; j < fields.size(); ++j) {
    cols.push_back(parse_header_field(fields[j], path, header_line, j + 1));
    const Column& c = cols.back();
    if (!c.role) {
      t.columns.push_back(fmt::format("'{}': ignored", c.text));
      continue;
    }
    if (at[*c.role] >= 0)
      throw DataError(path, fmt::format("line {}, column {} '{}': a second {} column (the first is column {} '{}')",
                                        header_line, j + 1, c.text, kRoleLabel[*c.role], at[*c.role] + 1,
                                        cols[at[*c.role]].text));
    at[*c.role] = long(j);
    t.columns.push_back(fmt::format("'{}': {} x {}", c.text, kRoleLabel[*c.role], c.factor));
  }
  const std::string header_where = fmt::format("line {} (the header '{}')", header_line, shown(line));
  if (at[kTime] < 0) throw DataError(path, header_where + ": no time column (time_s, t [ms], ...)");
  if (at[kDepth] < 0 && at[kZ] < 0)
    throw DataError(path, header_where + ": no depth or z column (depth_m, depth [mm], z_m, ...)");
  if (at[kDepth] >= 0 && at[kZ] >= 0)
    throw DataError(path, header_where + ": both a depth and a z column: give one (they could disagree)");
  if (at[kVz] >= 0 && at[kSpeedDown] >= 0)
    throw DataError(path, header_where + ": both a vz and a v column: give one (they could disagree)");
  if (at[kZ] >= 0 && std::isnan(opt.contact_z_m))
    throw ConfigError(fmt::format("trajectory_csv.contact_z_m = nan: must be given for {}, whose heights (column {} "
                                  "'{}') need the contact z to become depths", path, at[kZ] + 1, cols[at[kZ]].text));

  std::array<std::vector<double>*, kRoles> out{&t.time_s, &t.depth_m, &t.z_m, &t.x_m, &t.y_m, &t.speed_down_mps,
                                               &t.speed_down_mps};
  std::size_t prev_line = 0;
  while (lines.next(line)) {
    if (skippable(line)) continue;
    const std::size_t no = lines.line_number();
    split(line, delim, fields);
    if (fields.size() != cols.size())
      throw DataError(path, fmt::format("line {}: {} fields, expected {} as in the header on line {} ({} delimited)",
                                        no, fields.size(), cols.size(), header_line, delimiter_name(delim)));
    for (int r = 0; r < kRoles; ++r) {
      if (at[r] < 0) continue;
      const Column& c = cols[at[r]];
      double v;
      if (!parse_double(fields[at[r]], v)) {
        const char* hint = fields[at[r]].find(',') != std::string_view::npos ? " (a decimal comma? write '.')" : "";
        throw DataError(path, fmt::format("line {}, column {} '{}': \"{}\" is not a finite number{}", no, at[r] + 1,
                                          c.text, shown(fields[at[r]]), hint));
      }
      out[r]->push_back(v * c.factor * (r == kVz ? -1.0 : 1.0));  // vz is up positive: negated to downward
    }
    if (t.time_s.size() > 1 && !(t.time_s.back() > t.time_s[t.time_s.size() - 2]))
      throw DataError(path, fmt::format("line {}, column {} '{}': time {} s does not increase from {} s on line {}", no,
                                        at[kTime] + 1, cols[at[kTime]].text, t.time_s.back(),
                                        t.time_s[t.time_s.size() - 2], prev_line));
    prev_line = no;
  }
  if (t.size() < 2)
    throw DataError(path, fmt::format("{} data line{} after the header on line {}: a trajectory needs at least 2",
                                      t.size(), t.size() == 1 ? "" : "s", header_line));
  // From heights: contact is where the centre reaches contact z, and depth grows downward.
  if (at[kZ] >= 0)
    for (double z : t.z_m) t.depth_m.push_back(opt.contact_z_m - z);
  t.contact_index = t.size();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t.depth_m[i] >= 0) {
      t.contact_index = i;
      break;
    }
  return t;
}

}  // namespace radar
