#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <fmt/format.h>

#include "roadlux/visual_server/gl_context.hpp"

namespace roadlux::visual_server {
namespace {

std::string g_glfw_error;

class GlfwContext final : public GlContext {
 public:
  explicit GlfwContext(GLFWwindow* w) : window_(w) {}
  ~GlfwContext() override {
    glfwDestroyWindow(window_);
    glfwTerminate();
  }
  void make_current() override { glfwMakeContextCurrent(window_); }
  bool is_window() const override { return true; }
  void swap_buffers() override {
    glfwSwapBuffers(window_);
    glfwPollEvents();
  }
  bool should_close() override { return glfwWindowShouldClose(window_); }
  void framebuffer_size(int* w, int* h) const override { glfwGetFramebufferSize(window_, w, h); }
  std::string description() const override {
    const auto* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return fmt::format("{} (GLFW window)", r ? r : "?");
  }

 private:
  GLFWwindow* window_;
};

}  // namespace

Result<std::unique_ptr<GlContext>> create_window_context(int width, int height, const std::string& title) {
  glfwSetErrorCallback([](int, const char* msg) { g_glfw_error = msg; });
  if (!glfwInit()) return make_error("GLFW could not start (" + g_glfw_error + "); is a display set (DISPLAY, or run under Xvfb)?");
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
  GLFWwindow* w = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (!w) {
    glfwTerminate();
    return make_error("no OpenGL 4.5 core window: " + g_glfw_error);
  }
  glfwMakeContextCurrent(w);
  glfwSwapInterval(0);  // the server paces frames itself
  return std::unique_ptr<GlContext>(std::make_unique<GlfwContext>(w));
}

}  // namespace roadlux::visual_server
