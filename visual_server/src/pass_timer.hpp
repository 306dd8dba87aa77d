#pragma once
// GPU time per render pass from GL_TIME_ELAPSED timer queries (never glFinish): each frame
// opens one query per pass; results are collected without waiting, from queries a few frames
// old (or all of them once the caller has waited for the frame anyway), and the median of the
// last frames is reported per pass.

#include <array>
#include <chrono>
#include <deque>
#include <string>
#include <vector>

#include "gl_objects.hpp"

namespace roadlux::visual_server {

struct PassTime {
  std::string name;
  double median_ms = 0;
  size_t frames = 0;  // frames in the median
};

class PassTimer {
 public:
  // kQueries: GL_TIME_ELAPSED queries, read without waiting (a GPU). kFinish: glFinish at each
  // pass's end and the CPU clock; for llvmpipe, whose timer queries time the command setup,
  // not the deferred rasterisation, so they report a fraction of the real cost.
  enum class Mode { kQueries, kFinish };
  PassTimer(std::vector<std::string> pass_names, Mode mode);
  Mode mode() const { return mode_; }
  void set_mode(Mode m) { mode_ = m; }
  void reset();  // forget the history (a benchmark starting a new series)
  void begin_frame();
  void begin(size_t pass);  // passes are sequential: one query open at a time
  void end();
  // Collects every result that is ready (all of them after a glFinish).
  void collect();
  std::vector<PassTime> medians() const;  // passes that ran, in pipeline order
  const std::vector<std::string>& names() const { return names_; }

 private:
  static constexpr size_t kFramesInFlight = 4, kHistory = 60;
  struct Slot {
    gl::Query query;
    bool pending = false;
  };
  Mode mode_;
  size_t open_ = 0;
  std::chrono::steady_clock::time_point opened_at_;
  std::vector<std::string> names_;
  std::array<std::vector<Slot>, kFramesInFlight> slots_;  // [frame][pass]
  size_t frame_ = 0;
  std::vector<std::deque<double>> history_;
};

}  // namespace roadlux::visual_server
