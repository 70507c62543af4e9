#pragma once
// Error tiers (DESIGN.md §5): programmer bugs assert; bad configuration throws ConfigError
// naming the field and value; bad external data throws DataError naming the file and the
// offset or object; valid data that cannot be processed throws ProcessingError.
#include <stdexcept>
#include <string>

namespace radar {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DataError : public std::runtime_error {
 public:
  DataError(const std::string& source, const std::string& what);
  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

class ProcessingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws ConfigError("<field> = <value>: must be <constraint>") when !ok.
void require(bool ok, const std::string& field, double value, const std::string& constraint);

}  // namespace radar
