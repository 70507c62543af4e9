#pragma once
// Shared by the libFuzzer targets (docs/fuzzing.md). A target returns normally for input the
// project rejects with its documented error types (DataError, ConfigError); anything else is
// a finding: a property broken here (FUZZ_CHECK aborts), a sanitizer report, a crash, an
// uncaught exception (libFuzzer reports it as a deadly signal: std::terminate aborts).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <unistd.h>

#define FUZZ_CHECK(cond, what)                                                                    \
  do {                                                                                            \
    if (!(cond)) {                                                                                \
      std::fprintf(stderr, "FUZZ_CHECK failed at %s:%d: %s: %s\n", __FILE__, __LINE__, #cond,     \
                   std::string(what).c_str());                                                    \
      std::abort();                                                                               \
    }                                                                                             \
  } while (0)

namespace fuzz {

// Reads fixed-size choices from the front of the input, zeros once it runs out: a
// structure-aware target decodes its description with it (the rest is raw payload).
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  std::uint8_t u8() { return n_ ? (--n_, *p_++) : 0; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(u8()) << (8 * i);
    return v;
  }
  std::uint64_t u64() { return u32() | (std::uint64_t(u32()) << 32); }
  bool flag() { return u8() & 1; }
  std::size_t left() const { return n_; }
  const std::uint8_t* rest() const { return p_; }
  std::string take(std::size_t max) {
    const std::size_t k = max < n_ ? max : n_;
    std::string s(reinterpret_cast<const char*>(p_), k);
    p_ += k, n_ -= k;
    return s;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

// FUZZ_VERBOSE=1: the error the project raised for a replayed input, on stderr (a finding's
// neighbours are easier to read with it).
inline void note(const std::exception& e) {
  static const bool verbose = std::getenv("FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "rejected: %s\n", e.what());
}

// A scratch file per process (libFuzzer -fork/-jobs run several): the readers under test
// take paths. /dev/shm when present, so that no disk is written per input.
inline std::string scratch_path(const char* name) {
  const char* dir = std::getenv("FUZZ_SCRATCH_DIR");
  const std::string d = dir ? dir : ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  return d + "/radar-fuzz-" + std::to_string(::getpid()) + "-" + name;
}

}  // namespace fuzz

#include <cmath>
#include <nlohmann/json.hpp>

namespace fuzz {

// Two JSON documents equal up to rounding of the unit conversions (degrees to radians and
// back move the last bits): the round-trip property of the writers.
inline bool near_json(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return x == y || std::abs(x - y) <= 1e-12 * std::max(std::abs(x), std::abs(y));
  }
  if (a.type() != b.type() || a.size() != b.size()) return false;
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it)
      if (!b.contains(it.key()) || !near_json(it.value(), b[it.key()])) return false;
    return true;
  }
  if (a.is_array()) {
    for (std::size_t i = 0; i < a.size(); ++i)
      if (!near_json(a[i], b[i])) return false;
    return true;
  }
  return a == b;
}

}  // namespace fuzz
