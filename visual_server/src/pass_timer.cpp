#include "pass_timer.hpp"

#include <algorithm>

namespace roadlux::visual_server {

PassTimer::PassTimer(std::vector<std::string> pass_names, Mode mode)
    : mode_(mode), names_(std::move(pass_names)), history_(names_.size()) {
  for (auto& frame : slots_) {
    frame.resize(names_.size());
    for (auto& s : frame) s.query = gl::make_query(GL_TIME_ELAPSED);
  }
}

void PassTimer::collect() {
  for (auto& frame : slots_)
    for (size_t p = 0; p < frame.size(); ++p) {
      Slot& s = frame[p];
      if (!s.pending) continue;
      GLint ready = 0;
      glGetQueryObjectiv(s.query.id(), GL_QUERY_RESULT_AVAILABLE, &ready);
      if (!ready) continue;
      GLuint64 ns = 0;
      glGetQueryObjectui64v(s.query.id(), GL_QUERY_RESULT, &ns);
      s.pending = false;
      history_[p].push_back(static_cast<double>(ns) * 1e-6);
      if (history_[p].size() > kHistory) history_[p].pop_front();
    }
}

void PassTimer::begin_frame() {
  frame_ = (frame_ + 1) % kFramesInFlight;
  collect();
  // A query still pending after kFramesInFlight frames is dropped rather than waited for.
  for (auto& s : slots_[frame_]) s.pending = false;
}

void PassTimer::reset() {
  for (auto& h : history_) h.clear();
  for (auto& frame : slots_)
    for (auto& s : frame) s.pending = false;
}

void PassTimer::begin(size_t pass) {
  open_ = pass;
  if (mode_ == Mode::kFinish) {
    glFinish();  // what came before is not this pass's
    opened_at_ = std::chrono::steady_clock::now();
    return;
  }
  Slot& s = slots_[frame_][pass];
  glBeginQuery(GL_TIME_ELAPSED, s.query.id());
  s.pending = true;
}

void PassTimer::end() {
  if (mode_ == Mode::kFinish) {
    glFinish();
    history_[open_].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - opened_at_).count());
    if (history_[open_].size() > kHistory) history_[open_].pop_front();
    return;
  }
  glEndQuery(GL_TIME_ELAPSED);
}

std::vector<PassTime> PassTimer::medians() const {
  std::vector<PassTime> out;
  for (size_t p = 0; p < names_.size(); ++p) {
    if (history_[p].empty()) continue;
    std::vector<double> v(history_[p].begin(), history_[p].end());
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    out.push_back({names_[p], v[v.size() / 2], v.size()});
  }
  return out;
}

}  // namespace roadlux::visual_server
