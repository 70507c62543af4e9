#pragma once
// Private to the importer (importer.cpp): the delimited-text reader. Not part of the API.
#include <cstddef>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "libradar/base/text_lines.h"
#include "libradar/files/importer.h"

namespace radar {

// "I0" -> (0, 0), "q12" -> (12, 1); false for anything else.
bool parse_channel_name(std::string_view name, int& receiver, int& component);

class TextSource {
 public:
  // Reads up to the first data line: delimiter, header, column map (DataError naming the line).
  TextSource(const std::string& path, const ImportOptions& opt, std::size_t receivers);
  const std::string& layout() const { return layout_; }
  bool has_time() const { return time_col_ >= 0; }
  // Up to `max` samples into iq[(n * R + k) * 2 + c] (volts); 0 at the end of the file.
  std::size_t read(double* iq, std::size_t max);
  // From the time column of the block just read (the first): (n - 1) / (t_last - t_first).
  double rate_from_first_block() const;
  void set_sample_rate(double hz) { dt_ = 1.0 / hz; }
  // Every time step of the block just read equals 1 / rate to 1e-3 relative.
  void check_times();

 private:
  std::size_t column(const std::string& token, const std::string& role) const;
  double number(std::string_view field, std::size_t line, std::size_t col, const std::string& role) const;
  void map_columns(const ImportOptions& opt, std::size_t receivers);

  std::string path_;
  LineReader lines_;
  char delim_ = ',';
  bool has_header_ = false;
  std::size_t first_line_ = 0, num_fields_ = 0;  // first_line_: the header or the first data line
  std::vector<std::string> names_;               // header names, if any
  std::vector<std::size_t> cols_;                // column of each output slot k * 2 + c
  std::vector<std::string> roles_;               // "I0", "Q0", ... per slot, for messages
  long time_col_ = -1;
  std::string pending_;                          // the first data line, when it was peeked
  bool has_pending_ = false;
  std::vector<std::string_view> fields_;
  std::vector<double> times_;
  std::vector<std::size_t> line_of_;
  std::size_t block_n_ = 0;
  double dt_ = 0, prev_time_ = 0;
  std::size_t prev_line_ = 0;
  bool have_prev_ = false;
  std::string layout_;
};

}  // namespace radar
