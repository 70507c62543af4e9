#pragma once
// A progress line on stderr with the time left, for long work (a long recording, a campaign,
// a calibration, the bench): drawn only when stderr is a terminal, so pipes, logs and CI
// stay quiet. At most 10 redraws a second; the fraction never goes back.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

#include <fmt/format.h>

namespace radar::app {

class Progress {
 public:
  explicit Progress(std::string what, bool wanted = true) : what_(std::move(what)), on_(wanted && ::isatty(2)) {}
  ~Progress() { done(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // fraction in [0, 1] of the work done; detail: what is being done now.
  void update(double fraction, const std::string& detail = "") {
    if (!on_ || fraction < fraction_) return;
    fraction_ = fraction;
    const auto now = std::chrono::steady_clock::now();
    if (now - drawn_ < std::chrono::milliseconds(100) && fraction < 1) return;
    drawn_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    // Before 2 % or 1 s the rate says nothing yet.
    const std::string left = fraction > 0.02 && elapsed > 1 ? fmt::format(", {} left", duration(elapsed * (1 - fraction) / fraction)) : "";
    const int width = 24, filled = int(width * fraction + 0.5);
    fmt::print(stderr, "\r{} [{}{}] {:3.0f}%{}{}{}\x1b[K", what_, std::string(std::size_t(filled), '#'),
               std::string(std::size_t(width - filled), '.'), 100 * fraction, left, detail.empty() ? "" : ": ", detail);
    shown_ = true;
  }
  // Ends the line (the next output starts on a fresh one).
  void done() {
    if (shown_) fmt::print(stderr, "\r\x1b[K");
    shown_ = false;
  }

 private:
  static std::string duration(double s) {
    return s < 90 ? fmt::format("{:.0f} s", s) : s < 5400 ? fmt::format("{:.0f} min", s / 60) : fmt::format("{:.1f} h", s / 3600);
  }
  std::string what_;
  bool on_, shown_ = false;
  double fraction_ = 0;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), drawn_{};
};

}  // namespace radar::app
