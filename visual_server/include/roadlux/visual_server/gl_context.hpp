#pragma once
// An OpenGL 4.5 core context: headless through EGL, or in a GLFW window.
//
// Headless order of preference: the EGL device platform with a hardware device (NVIDIA),
// then Mesa's surfaceless platform (llvmpipe on a machine without a GPU). ROADLUX_EGL_PLATFORM
// = device | surfaceless forces one.

#include <memory>
#include <string>

#include "roadlux/support/error.hpp"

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

// On failure the error says why, what was tried and what to install.
Result<std::unique_ptr<GlContext>> create_headless_context(int width, int height);
Result<std::unique_ptr<GlContext>> create_window_context(int width, int height, const std::string& title);

}  // namespace roadlux::visual_server
