#include "roadlux/support/progress.hpp"

#include <algorithm>
#include <cstdio>

#include <sys/resource.h>

namespace roadlux::support {

void ProgressBar::update(double done, double total, const std::string& note) {
  if (!enabled_ || total <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  const double frac = std::clamp(done / total, 0.0, 1.0);
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
  const int width = 30, filled = static_cast<int>(frac * width);
  std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%%  %.0f s elapsed, %.0f s left %s", what_.c_str(), filled,
               "##############################", width - filled, "", 100 * frac, elapsed, eta, note.c_str());
  if (done >= total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux reports ru_maxrss in KiB
}

}  // namespace roadlux::support
