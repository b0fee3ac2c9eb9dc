#include "posecompass/util/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace posecompass {

bool ProgressBar::Enabled() {
  return ::isatty(STDERR_FILENO) != 0 && std::getenv("POSECOMPASS_NO_PROGRESS") == nullptr;
}

ProgressBar::ProgressBar(std::string label, long long total)
    : label_(std::move(label)), total_(total), enabled_(Enabled()) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Advance(long long steps) {
  const long long done = done_.fetch_add(steps) + steps;
  if (!enabled_) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || since_draw_.Seconds() < 0.1) return;
  since_draw_.Lap();
  Draw(done, false);
}

void ProgressBar::SetStatus(std::string status) {
  std::lock_guard lock(status_mutex_);
  status_ = std::move(status);
}

void ProgressBar::Finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) Draw(done_.load(), true);
}

void ProgressBar::Draw(long long done, bool final) {
  constexpr int kWidth = 30;
  const double seconds = elapsed_.Seconds();
  const double fraction =
      total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  const int filled = static_cast<int>(fraction * kWidth);
  const double rate = seconds > 0 ? static_cast<double>(done) / seconds : 0.0;
  const double left = rate > 0 ? static_cast<double>(total_ - done) / rate : 0.0;
  std::string status;
  {
    std::lock_guard lock(status_mutex_);
    status = status_;
  }
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(kWidth, '.');
  fmt::print(stderr,
             "\r{} [{}] {}/{} {:.1f}/s {}{:.0f}s {}  {}",
             label_,
             bar,
             done,
             total_,
             rate,
             final ? "took " : "left ",
             final ? seconds : left,
             status,
             final ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace posecompass
