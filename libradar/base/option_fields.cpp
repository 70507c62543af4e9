#include "libradar/base/option_fields.h"

#include <fmt/format.h>

#include <charconv>

namespace radar {

int choice_index(const std::vector<std::string>& choices, const std::string& name, const std::string& what) {
  for (std::size_t i = 0; i < choices.size(); ++i)
    if (choices[i] == name) return int(i);
  throw ConfigError(fmt::format("{} = \"{}\": must be one of {}", what, name, fmt::join(choices, ", ")));
}

bool FieldInfo::valid(double v) const {
  if (std::isnan(v)) return nan_ok;
  if (kind == Kind::Flag || kind == Kind::Choice) return v >= lo && v <= hi && v == std::floor(v);
  return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
}

std::string FieldInfo::constraint() const {
  if (kind == Kind::Flag) return "true or false";
  if (kind == Kind::Choice) return fmt::format("one of {}", fmt::join(choices, ", "));
  const std::string range = fmt::format("in {}{:.13g}, {:.13g}{}{}", lo_open ? "(" : "[", lo, hi, hi_open ? ")" : "]",
                                        unit.empty() ? "" : " " + unit);
  return nan_ok ? "NaN or " + range : range;
}

std::string FieldInfo::text(double v) const {
  if (kind == Kind::Flag) return v != 0 ? "true" : "false";
  if (kind == Kind::Choice) return valid(v) ? choices[std::size_t(v)] : fmt::format("{}", v);
  return fmt::format("{}", v);  // the shortest text that reads back as v
}

double FieldInfo::parse(const std::string& s, const std::string& what) const {
  if (kind == Kind::Choice) return choice_index(choices, s, what);
  if (kind == Kind::Flag) {
    if (s == "true" || s == "1") return 1;
    if (s == "false" || s == "0") return 0;
    throw ConfigError(fmt::format("{} = \"{}\": must be true or false", what, s));
  }
  double v = 0;  // from_chars: locale-free, as every number the toolkit reads
  const auto [end, error] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || error != std::errc() || end != s.data() + s.size() || (kind == Kind::Integer && v != std::floor(v)))
    throw ConfigError(fmt::format("{} = \"{}\": must be {}", what, s, kind == Kind::Integer ? "an integer" : "a number"));
  return v;
}

}  // namespace radar
