#include "libradar/base/text_lines.h"

#include <fmt/format.h>

#include <cerrno>
#include <charconv>
#include <cctype>
#include <cmath>
#include <cstring>

#include "libradar/base/errors.h"

namespace radar {

namespace {

// Lines are bounded so that a binary file read as text fails fast instead of filling memory.
constexpr std::size_t kBufferBytes = std::size_t{1} << 20;

bool is_blank(char c) { return c == ' ' || c == '\t'; }

}  // namespace

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
  return s;
}

bool skippable(std::string_view line) {
  line = trim(line);
  return line.empty() || line.front() == '#';
}

void split(std::string_view line, char delim, std::vector<std::string_view>& out) {
  out.clear();
  if (delim == ' ') {
    std::size_t i = 0;
    for (;;) {
      while (i < line.size() && is_blank(line[i])) ++i;
      if (i == line.size()) return;
      std::size_t j = i;
      while (j < line.size() && !is_blank(line[j])) ++j;
      out.push_back(line.substr(i, j - i));
      i = j;
    }
  }
  for (std::size_t i = 0;;) {
    const std::size_t j = line.find(delim, i);
    out.push_back(trim(line.substr(i, j == std::string_view::npos ? j : j - i)));
    if (j == std::string_view::npos) return;
    i = j + 1;
  }
}

// from_chars: locale-free (a German locale does not turn "1.5" into 1) and allocation-free.
bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

bool iequal(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

std::string delimiter_name(char d) {
  return d == '\t' ? "tab" : d == ' ' ? "whitespace" : fmt::format("'{}'", d);
}

std::string shown(std::string_view field) {
  return field.size() > 40 ? std::string(field.substr(0, 40)) + "..." : std::string(field);
}

LineReader::LineReader(const std::string& path) : path_(path), in_(path, std::ios::binary), buf_(kBufferBytes) {
  if (!in_) throw DataError(path, fmt::format("cannot open: {}", std::strerror(errno)));
}

bool LineReader::next(std::string_view& line) {
  for (;;) {
    const char* b = buf_.data() + begin_;
    const void* nl = std::memchr(b, '\n', end_ - begin_);
    if (nl || eof_) {
      if (!nl && begin_ == end_) return false;
      const std::size_t len = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - b) : end_ - begin_;
      line = std::string_view(b, len);
      begin_ += nl ? len + 1 : len;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      ++line_;
      return true;
    }
    refill();
  }
}

void LineReader::refill() {
  const std::size_t rest = end_ - begin_;
  if (rest == buf_.size())
    throw DataError(path_, fmt::format("line {}: longer than {} bytes (not a text file?)", line_ + 1, buf_.size()));
  std::memmove(buf_.data(), buf_.data() + begin_, rest);
  begin_ = 0;
  end_ = rest;
  in_.read(buf_.data() + end_, static_cast<std::streamsize>(buf_.size() - end_));
  if (in_.bad()) throw DataError(path_, fmt::format("line {}: read failed", line_ + 1));
  const auto got = static_cast<std::size_t>(in_.gcount());
  end_ += got;
  eof_ = got == 0;
}

}  // namespace radar
