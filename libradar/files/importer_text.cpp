#include "libradar/files/importer_text.h"

#include <fmt/format.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "libradar/base/errors.h"

namespace radar {
namespace {

bool all_digits(const std::string& s) {
  if (s.empty() || s.size() > 9) return false;
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  return true;
}

}  // namespace

bool parse_channel_name(std::string_view name, int& receiver, int& component) {
  if (name.size() < 2 || name.size() > 6) return false;
  const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(name[0])));
  if (c != 'i' && c != 'q') return false;
  const auto r = std::from_chars(name.data() + 1, name.data() + name.size(), receiver);
  if (r.ec != std::errc() || r.ptr != name.data() + name.size() || !std::isdigit(static_cast<unsigned char>(name[1])))
    return false;
  component = c == 'i' ? 0 : 1;
  return true;
}

TextSource::TextSource(const std::string& path, const ImportOptions& opt, std::size_t receivers)
    : path_(path), lines_(path) {
  std::string_view line;
  bool found = false;
  while (!found && lines_.next(line)) found = !skippable(line);
  if (!found) throw DataError(path, "empty input: no data lines");
  if (lines_.line_number() == 1) line = without_bom(line);
  first_line_ = lines_.line_number();
  delim_ = opt.delimiter;
  if (!delim_)  // ';' before ',': files with a decimal comma separate fields with ';'.
    delim_ = line.find('\t') != line.npos ? '\t' : line.find(';') != line.npos ? ';' : line.find(',') != line.npos ? ',' : ' ';
  split(line, delim_, fields_);
  num_fields_ = fields_.size();
  bool numeric = true;
  double v;
  for (const auto& f : fields_) numeric = numeric && parse_double(f, v);
  has_header_ = opt.header == HeaderMode::Present || (opt.header == HeaderMode::Auto && !numeric);
  if (has_header_) {
    for (auto f : fields_) {
      if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
      names_.emplace_back(f);
    }
  } else {
    pending_ = std::string(line);
    has_pending_ = true;
  }
  map_columns(opt, receivers);
}

std::size_t TextSource::column(const std::string& token, const std::string& role) const {
  if (all_digits(token)) {
    const std::size_t idx = std::stoul(token);
    if (idx >= num_fields_)
      throw DataError(path_, fmt::format("line {}: {} column index {} is beyond the {} fields of the line (indices count "
                                         "from 0)", first_line_, role, idx, num_fields_));
    return idx;
  }
  if (!has_header_)
    throw DataError(path_, fmt::format("line {}: {} column '{}' is a name, but the file has no header (give 0-based "
                                       "indices)", first_line_, role, token));
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == token) return i;
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (iequal(names_[i], token)) return i;
  throw DataError(path_, fmt::format("line {}: unknown column name '{}' for {} (the header has: {})", first_line_, token,
                                     role, fmt::join(names_, ", ")));
}

void TextSource::map_columns(const ImportOptions& opt, std::size_t receivers) {
  if (!opt.time_column.empty()) time_col_ = static_cast<long>(column(opt.time_column, "time"));
  std::size_t R = 0;
  if (!opt.i_columns.empty()) {
    R = opt.i_columns.size();
    for (std::size_t k = 0; k < R; ++k) {
      cols_.push_back(column(opt.i_columns[k], fmt::format("I{}", k)));
      cols_.push_back(column(opt.q_columns[k], fmt::format("Q{}", k)));
    }
  } else if (has_header_) {
    // Receivers by name: I0/Q0... or I1/Q1... (labs number channels from 1 as often as from 0).
    std::map<int, std::size_t> found[2];
    for (std::size_t i = 0; i < names_.size(); ++i) {
      int k = 0, c = 0;
      if (static_cast<long>(i) == time_col_ || !parse_channel_name(names_[i], k, c)) continue;
      if (!found[c].emplace(k, i).second)
        throw DataError(path_, fmt::format("line {}: two columns are named {}{}", first_line_, c ? 'Q' : 'I', k));
    }
    if (found[0].empty() && found[1].empty())
      throw DataError(path_, fmt::format("line {}: no column of the header is named I0/Q0, I1/Q1, ... (it has: {}); map "
                                         "them with i_columns/q_columns (--columns)", first_line_, fmt::join(names_, ", ")));
    const int lo = std::min(found[0].empty() ? 1 << 20 : found[0].begin()->first,
                            found[1].empty() ? 1 << 20 : found[1].begin()->first);
    const int hi = std::max(found[0].empty() ? -1 : found[0].rbegin()->first, found[1].empty() ? -1 : found[1].rbegin()->first);
    if (lo > 1) throw DataError(path_, fmt::format("line {}: receiver numbers start at {}, expected 0 or 1", first_line_, lo));
    for (int k = lo; k <= hi; ++k)
      for (int c = 0; c < 2; ++c) {
        if (!found[c].count(k))
          throw DataError(path_, fmt::format("line {}: the header has no column {}{} (receivers are numbered {}..{})",
                                             first_line_, c ? 'Q' : 'I', k, lo, hi));
        cols_.push_back(found[c][k]);
      }
    R = static_cast<std::size_t>(hi - lo + 1);
  } else {
    for (std::size_t i = 0; i < num_fields_; ++i)
      if (static_cast<long>(i) != time_col_) cols_.push_back(i);
    if (cols_.size() % 2)
      throw DataError(path_, fmt::format("line {}: {} data columns{}: an odd count, expected I0,Q0,I1,Q1,...", first_line_,
                                         cols_.size(), time_col_ >= 0 ? " besides the time column" : ""));
    R = cols_.size() / 2;
  }
  for (std::size_t j = 0; j < cols_.size(); ++j) roles_.push_back(fmt::format("{}{}", j % 2 ? 'Q' : 'I', j / 2));
  if (R != receivers)
    throw DataError(path_, fmt::format("line {}: the data has {} receivers, but the setup geometry has {} rx", first_line_,
                                       R, receivers));
  std::vector<std::string> used(num_fields_);
  if (time_col_ >= 0) used[time_col_] = "time";
  for (std::size_t j = 0; j < cols_.size(); ++j) {
    if (!used[cols_[j]].empty())
      throw ConfigError(fmt::format("i_columns/q_columns/time_column: column {} is mapped to both {} and {}", cols_[j],
                                    used[cols_[j]], roles_[j]));
    used[cols_[j]] = roles_[j];
  }
  layout_ = fmt::format("text, {} delimited, {}", delimiter_name(delim_),
                        has_header_ ? fmt::format("header on line {}", first_line_) : std::string("no header"));
  if (time_col_ >= 0) layout_ += fmt::format(", time = column {}", time_col_);
  for (std::size_t j = 0; j < cols_.size(); ++j) layout_ += fmt::format("{}{}={}", j ? " " : ", ", roles_[j], cols_[j]);
}

double TextSource::number(std::string_view field, std::size_t line, std::size_t col, const std::string& role) const {
  double v;
  if (parse_double(field, v)) return v;
  const std::string name = has_header_ && names_[col] != role ? fmt::format(", '{}'", names_[col]) : "";
  const char* hint = field.find(',') != field.npos ? " (a decimal comma? write numbers with '.')" : "";
  throw DataError(path_, fmt::format("line {}, column {} ({}{}): \"{}\" is not a finite number{}", line, col, role, name,
                                     shown(field), hint));
}

std::size_t TextSource::read(double* iq, std::size_t max) {
  if (time_col_ >= 0 && times_.size() < max) times_.resize(max), line_of_.resize(max);
  const std::size_t width = cols_.size();
  std::size_t n = 0;
  while (n < max) {
    std::string_view line;
    std::size_t no = first_line_;
    if (has_pending_) {
      line = pending_;
      has_pending_ = false;
    } else {
      if (!lines_.next(line)) break;
      no = lines_.line_number();
      if (skippable(line)) continue;
    }
    split(line, delim_, fields_);
    if (fields_.size() != num_fields_)
      throw DataError(path_, fmt::format("line {}: {} fields, expected {} as on line {} ({} delimited)", no,
                                         fields_.size(), num_fields_, first_line_, delimiter_name(delim_)));
    for (std::size_t j = 0; j < width; ++j) {
      const double v = number(fields_[cols_[j]], no, cols_[j], roles_[j]);
      // The recording stores float32: 1e300 was written as inf (found by fuzz_import_csv).
      if (std::abs(v) > std::numeric_limits<float>::max())
        throw DataError(path_, fmt::format("line {}, column {} ({}): {} V is beyond float32's range, which the recording "
                                           "stores", no, cols_[j], roles_[j], shown(fields_[cols_[j]])));
      iq[n * width + j] = v;
    }
    if (time_col_ >= 0) {
      times_[n] = number(fields_[time_col_], no, time_col_, "time");
      line_of_[n] = no;
    }
    ++n;
  }
  block_n_ = n;
  return n;
}

double TextSource::rate_from_first_block() const {
  if (block_n_ < 2)
    throw DataError(path_, fmt::format("line {}: a single sample: the time column cannot give the sample rate (give "
                                       "sample_rate_hz)", line_of_[0]));
  const double span = times_[block_n_ - 1] - times_[0];
  if (!(span > 0))
    throw DataError(path_, fmt::format("lines {}..{}: the time column does not increase ({} s to {} s)", line_of_[0],
                                       line_of_[block_n_ - 1], times_[0], times_[block_n_ - 1]));
  return static_cast<double>(block_n_ - 1) / span;
}

void TextSource::check_times() {
  if (time_col_ < 0) return;
  for (std::size_t i = 0; i < block_n_; ++i) {
    const double step = times_[i] - prev_time_;
    // A missing or repeated line moves the step by 100 %, DAQ clock jitter stays far below
    // 1e-3: the tolerance separates them; time stamps printed too coarsely fail here too.
    if (have_prev_ && !(std::abs(step - dt_) <= 1e-3 * dt_))
      throw DataError(path_, fmt::format("line {}: time step {:.9g} s from line {} differs from 1/sample_rate_hz = {:.9g} s "
                                         "by more than 1e-3 relative (a gap, a repeated line, too few digits or the wrong rate?)",
                                         line_of_[i], step, prev_line_, dt_));
    prev_time_ = times_[i];
    prev_line_ = line_of_[i];
    have_prev_ = true;
  }
}

}  // namespace radar
