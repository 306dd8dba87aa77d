#include <fmt/format.h>

#include "passes.hpp"

namespace roadlux::visual_server {

Result<HdrTarget> HdrTarget::create(int width, int height) {
  HdrTarget t;
  t.width = width;
  t.height = height;
  t.color = gl::make_texture_2d(GL_RGBA32F, width, height);
  t.depth = gl::make_texture_2d(GL_DEPTH_COMPONENT32F, width, height);
  t.fbo = gl::make_framebuffer();
  glNamedFramebufferTexture(t.fbo.id(), GL_COLOR_ATTACHMENT0, t.color.id(), 0);
  glNamedFramebufferTexture(t.fbo.id(), GL_DEPTH_ATTACHMENT, t.depth.id(), 0);
  if (glCheckNamedFramebufferStatus(t.fbo.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    return make_error(fmt::format("HDR framebuffer {}x{} (RGBA32F + depth 32F) is incomplete", width, height));
  return t;
}

}  // namespace roadlux::visual_server
