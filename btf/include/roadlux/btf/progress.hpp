#pragma once
// Tool helpers: a progress bar with a time estimate on stderr (redrawn at most 10 times a
// second), and the process's peak memory for reports.

#include <chrono>
#include <cstdio>
#include <string>

#include <sys/resource.h>

namespace roadlux::btf {

class ProgressBar {
 public:
  explicit ProgressBar(std::string what, bool enabled = true) : what_(std::move(what)), enabled_(enabled) {}
  void update(double done, double total) {
    if (!enabled_ || total <= 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double frac = std::min(done / total, 1.0);
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
    const int width = 30, filled = static_cast<int>(frac * width);
    std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%%  %.0f s elapsed, %.0f s left ", what_.c_str(), filled,
                 "##############################", width - filled, "", 100 * frac, elapsed, eta);
    if (done >= total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  std::string what_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_{};
};

// Peak resident memory of this process so far, MB (Linux reports ru_maxrss in KiB).
inline double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

}  // namespace roadlux::btf
