#pragma once
// SIGINT and SIGTERM as a request to stop cleanly: construct before any thread starts (the
// signals are blocked in every thread and waited for on one of their own), then the
// callback runs on that thread, once.
#include <signal.h>

#include <atomic>
#include <functional>
#include <thread>

namespace radar::app {

class StopOnSignals {
 public:
  explicit StopOnSignals(std::function<void()> on_stop) {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
    thread_ = std::thread([this, on_stop = std::move(on_stop)] {
      const timespec poll{0, 200'000'000};  // looks at done_ five times a second
      while (!done_) {
        if (sigtimedwait(&set_, nullptr, &poll) > 0) {
          received_ = true;
          on_stop();
          return;
        }
      }
    });
  }
  ~StopOnSignals() {
    done_ = true;
    thread_.join();
    pthread_sigmask(SIG_UNBLOCK, &set_, nullptr);
  }
  bool received() const { return received_; }

 private:
  sigset_t set_;
  std::atomic<bool> done_{false}, received_{false};
  std::thread thread_;
};

}  // namespace radar::app
