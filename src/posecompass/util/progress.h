// A progress bar on stderr with rate and time left, shown only on a terminal.
#pragma once

#include <atomic>
#include <mutex>
#include <string>

#include "posecompass/util/stopwatch.h"

namespace posecompass {

class ProgressBar {
 public:
  // `label` is shown before the bar; `total` is the number of steps.
  ProgressBar(std::string label, long long total);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // Adds `steps` done; thread safe, redraws at most ten times a second.
  void Advance(long long steps = 1);
  // Text shown after the bar from the next redraw on (e.g. "loss 0.041");
  // thread safe.
  void SetStatus(std::string status);
  // Draws the final state and ends the line.
  void Finish();

  // True when stderr is a terminal (and POSECOMPASS_NO_PROGRESS is unset).
  static bool Enabled();

 private:
  void Draw(long long done, bool final);

  std::string label_;
  long long total_;
  bool enabled_;
  bool finished_ = false;
  std::atomic<long long> done_{0};
  Stopwatch elapsed_;     // since construction
  Stopwatch since_draw_;  // since the last redraw
  std::mutex mutex_;
  std::mutex status_mutex_;
  std::string status_;
};

}  // namespace posecompass
