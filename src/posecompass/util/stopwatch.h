// Wall-clock timing for the seconds that summaries report.
#pragma once

#include <chrono>

namespace posecompass {

// Seconds since construction (or the last Lap) on the steady clock.
class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}

  // Seconds since the start.
  double Seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  // Seconds since the start, which then moves to now (for consecutive phases).
  double Lap() {
    const Clock::time_point now = Clock::now();
    const double seconds = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return seconds;
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

}  // namespace posecompass
