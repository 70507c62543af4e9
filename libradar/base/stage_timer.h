#pragma once
// Wall time per stage, for `radar process --timings` and the benchmark.
#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace radar {

class Laps {
 public:
  explicit Laps(std::vector<std::pair<std::string, double>>& out) : out_(out) {}
  // The time since the last lap; `part_s` of it, spent in `part`, is recorded apart.
  void operator()(const std::string& stage, const std::string& part = "", double part_s = 0) {
    const auto now = std::chrono::steady_clock::now();
    if (!part.empty()) out_.emplace_back(part, part_s);
    out_.emplace_back(stage, std::chrono::duration<double>(now - last_).count() - part_s);
    last_ = now;
  }

 private:
  std::vector<std::pair<std::string, double>>& out_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace radar
