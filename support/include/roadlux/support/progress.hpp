#pragma once
// Tool helpers: a progress bar with a time estimate on stderr (redrawn at most 10 times a
// second), and the process's peak memory for reports.

#include <chrono>
#include <string>

namespace roadlux::support {

class ProgressBar {
 public:
  explicit ProgressBar(std::string what, bool enabled = true) : what_(std::move(what)), enabled_(enabled) {}
  // `done` of `total` units; `note` is printed after the bar (for example the current file).
  void update(double done, double total, const std::string& note = {});

 private:
  std::string what_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_{};
};

// Peak resident memory of this process so far, MB.
double peak_rss_mb();

}  // namespace roadlux::support
