#pragma once
// An OpenGL 4.5 core context: headless through EGL, or in a GLFW window.
//
// Headless order of preference: the EGL device platform with a hardware device (NVIDIA),
// then Mesa's surfaceless platform (llvmpipe on a machine without a GPU). ROADLUX_EGL_PLATFORM
// = device | surfaceless forces one.

#include <memory>
#include <string>

namespace roadlux::visual_server {

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual void make_current() = 0;
  virtual bool is_window() const = 0;
  // Window only: present the back buffer, poll events. No-ops headless.
  virtual void swap_buffers() {}
  virtual bool should_close() { return false; }
  virtual void framebuffer_size(int* w, int* h) const = 0;
  // "GL_RENDERER (platform)", e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (EGL surfaceless)".
  virtual std::string description() const = 0;
};

// Returns nullptr and sets *error with the reason (and what to install) on failure.
std::unique_ptr<GlContext> create_headless_context(int width, int height, std::string* error);
std::unique_ptr<GlContext> create_window_context(int width, int height, const std::string& title, std::string* error);

}  // namespace roadlux::visual_server
