#pragma once
// Delimited text shared by the readers of lab files (the I/Q importer, trajectory CSVs): lines
// through a fixed buffer, field splitting and locale-free numbers. Internal to libradar.
#include <cstddef>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace radar {

// Lines of a text file read through a fixed buffer: memory does not grow with the file.
class LineReader {
 public:
  explicit LineReader(const std::string& path);  // DataError naming the path if it cannot open
  // The next line without its terminator ("\n" or "\r\n"), valid until the next call.
  bool next(std::string_view& line);
  std::size_t line_number() const { return line_; }  // 1-based, of the line last returned

 private:
  void refill();
  std::string path_;
  std::ifstream in_;
  std::vector<char> buf_;
  std::size_t begin_ = 0, end_ = 0, line_ = 0;
  bool eof_ = false;
};

std::string_view trim(std::string_view s);  // without leading and trailing blanks (space, tab)
bool skippable(std::string_view line);      // blank, or a comment starting with '#'
// Fields of `line` split at `delim`, each trimmed; ' ' splits at runs of blanks.
void split(std::string_view line, char delim, std::vector<std::string_view>& out);
// A whole field as a finite double, "+1.5" and "1e-3" included; locale-free.
bool parse_double(std::string_view s, double& v);
bool iequal(std::string_view a, std::string_view b);  // ASCII case-insensitive
std::string delimiter_name(char d);                   // "tab", "whitespace", "','"
std::string shown(std::string_view field);            // a field cut to 40 characters for a message
// Spreadsheets often start a CSV export with a UTF-8 byte-order mark.
inline std::string_view without_bom(std::string_view line) {
  return line.substr(0, 3) == "\xEF\xBB\xBF" ? line.substr(3) : line;
}

}  // namespace radar
