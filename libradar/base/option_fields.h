#pragma once
// Options fields declared once (DESIGN.md §4: a default, a unit and a valid range on every
// field). A stage lists its Options' fields (key, kind, range, unit, help, the member); its
// validate() is built from that list, and so is the process option table
// (process/option_table.h) from which the command line, the Python keywords and the
// provenance come. Values pass as doubles: a flag as 0 or 1, an enum as its index, a count
// exactly up to 2^53.
#include <cmath>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "libradar/base/errors.h"

namespace radar {

// An enum's names, in its order: one to_string and one parse per enum (specialise
// EnumNames<E> beside the enum with `static constexpr const char* names[] = {...}`).
template <class E>
struct EnumNames;

template <class E>
std::string to_string(E e) {
  return EnumNames<E>::names[static_cast<int>(e)];
}

// The index of `name` among `choices`; ConfigError "<what> = "<name>": must be one of a, b"
// otherwise.
int choice_index(const std::vector<std::string>& choices, const std::string& name, const std::string& what);

template <class E>
std::vector<std::string> enum_choices() {
  std::vector<std::string> out;
  for (const char* n : EnumNames<E>::names) out.emplace_back(n);
  return out;
}

template <class E>
E parse_enum(const std::string& name, const std::string& what) {
  return static_cast<E>(choice_index(enum_choices<E>(), name, what));
}

struct FieldInfo {
  enum class Kind { Flag, Integer, Real, Choice };
  std::string key;  // the member's name, as errors name it: "window_s"
  Kind kind = Kind::Real;
  double lo = 0, hi = 0;               // Integer, Real: the valid range
  bool lo_open = false, hi_open = false;
  bool nan_ok = false;                 // NaN allowed: "not given" (e.g. the scene's value)
  std::vector<std::string> choices;    // Choice: the names, in the enum's order
  std::string unit;                    // "s", "m", "deg", "samples", ... ("" = none)
  std::string help;                    // what it does, one line
  bool valid(double v) const;
  std::string constraint() const;      // "in [0, 1] s", "NaN or in [-180, 180] deg", "one of a, b"
  std::string text(double v) const;    // the value as a user writes it: "true", "hyper", "0.002"
  double parse(const std::string& text, const std::string& what) const;  // ConfigError naming `what`
};

template <class O>
struct Field : FieldInfo {
  std::function<double(const O&)> get;
  std::function<void(O&, double)> set;
};

enum class Bounds { Closed, OpenLow, OpenHigh, Open };

template <class O, class T>
Field<O> number(const char* key, T O::*member, double lo, double hi, const char* unit, const char* help,
                Bounds bounds = Bounds::Closed, bool nan_ok = false) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>, "number(): an arithmetic member");
  Field<O> f;
  f.key = key, f.kind = std::is_integral_v<T> ? FieldInfo::Kind::Integer : FieldInfo::Kind::Real;
  f.lo = lo, f.hi = hi, f.unit = unit, f.help = help, f.nan_ok = nan_ok;
  f.lo_open = bounds == Bounds::OpenLow || bounds == Bounds::Open;
  f.hi_open = bounds == Bounds::OpenHigh || bounds == Bounds::Open;
  f.get = [member](const O& o) { return static_cast<double>(o.*member); };
  f.set = [member](O& o, double v) { o.*member = static_cast<T>(v); };
  return f;
}

template <class O>
Field<O> flag(const char* key, bool O::*member, const char* help) {
  Field<O> f;
  f.key = key, f.kind = FieldInfo::Kind::Flag, f.lo = 0, f.hi = 1, f.help = help;
  f.get = [member](const O& o) { return o.*member ? 1.0 : 0.0; };
  f.set = [member](O& o, double v) { o.*member = v != 0; };
  return f;
}

// An enum member; `names` in the enum's order (default: its EnumNames).
template <class O, class E>
Field<O> choice(const char* key, E O::*member, const char* help, std::vector<std::string> names = enum_choices<E>()) {
  Field<O> f;
  f.key = key, f.kind = FieldInfo::Kind::Choice, f.choices = std::move(names), f.help = help;
  f.lo = 0, f.hi = double(f.choices.size() - 1);
  f.get = [member](const O& o) { return static_cast<double>(static_cast<int>(o.*member)); };
  f.set = [member](O& o, double v) { o.*member = static_cast<E>(static_cast<int>(v)); };
  return f;
}

// ConfigError "<prefix>.<key> = <value>: must be <constraint>" for the first field out of range.
template <class O>
void validate_fields(const O& o, const std::vector<Field<O>>& fields, const std::string& prefix) {
  for (const Field<O>& f : fields) {
    const double v = f.get(o);
    require(f.valid(v), prefix.empty() ? f.key : prefix + "." + f.key, v, f.constraint());
  }
}

}  // namespace radar
