#include <cstdlib>
#include <cstring>
#include <vector>

#include <epoxy/egl.h>
#include <epoxy/gl.h>
#include <fmt/format.h>

#include "roadlux/visual_server/gl_context.hpp"

namespace roadlux::visual_server {
namespace {

class EglContext final : public GlContext {
 public:
  EglContext(EGLDisplay d, EGLContext c, int w, int h, std::string platform)
      : display_(d), context_(c), width_(w), height_(h), platform_(std::move(platform)) {}
  ~EglContext() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }
  void make_current() override { eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_); }
  bool is_window() const override { return false; }
  void framebuffer_size(int* w, int* h) const override {
    *w = width_;
    *h = height_;
  }
  std::string description() const override {
    const auto* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    return fmt::format("{} (EGL {})", r ? r : "?", platform_);
  }

 private:
  EGLDisplay display_;
  EGLContext context_;
  int width_, height_;
  std::string platform_;
};

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)); p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// Initialises `display` and makes a 4.5 core context on it, or explains why not.
EGLContext make_gl45_context(EGLDisplay display, std::string* why) {
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) {
    *why = fmt::format("eglInitialize failed (0x{:x})", eglGetError());
    return EGL_NO_CONTEXT;
  }
  if (!eglBindAPI(EGL_OPENGL_API)) {
    *why = "eglBindAPI(EGL_OPENGL_API) failed";
    eglTerminate(display);
    return EGL_NO_CONTEXT;
  }
  const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint count = 0;
  const bool no_config = has_extension(eglQueryString(display, EGL_EXTENSIONS), "EGL_KHR_no_config_context");
  if (!eglChooseConfig(display, config_attribs, &config, 1, &count) || count == 0) {
    if (!no_config) {
      *why = "no EGL config with OpenGL support";
      eglTerminate(display);
      return EGL_NO_CONTEXT;
    }
    config = nullptr;  // EGL_NO_CONFIG_KHR
  }
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext ctx = eglCreateContext(display, config, EGL_NO_CONTEXT, ctx_attribs);
  if (ctx == EGL_NO_CONTEXT) {
    *why = fmt::format("no OpenGL 4.5 core context (eglCreateContext 0x{:x})", eglGetError());
    eglTerminate(display);
    return EGL_NO_CONTEXT;
  }
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    *why = "surfaceless eglMakeCurrent failed (EGL_KHR_surfaceless_context missing?)";
    eglDestroyContext(display, ctx);
    eglTerminate(display);
    return EGL_NO_CONTEXT;
  }
  return ctx;
}

}  // namespace

Result<std::unique_ptr<GlContext>> create_headless_context(int width, int height) {
  const char* forced = std::getenv("ROADLUX_EGL_PLATFORM");
  const std::string force = forced ? forced : "";
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  std::vector<std::string> tried;

  // 1. Device platform, hardware devices first (a software device is tried last, below).
  if (force.empty() || force == "device") {
    if (has_extension(client_ext, "EGL_EXT_device_enumeration") && has_extension(client_ext, "EGL_EXT_platform_device")) {
      EGLint n = 0;
      eglQueryDevicesEXT(0, nullptr, &n);
      std::vector<EGLDeviceEXT> devices(static_cast<size_t>(std::max(n, 0)));
      if (n > 0) eglQueryDevicesEXT(n, devices.data(), &n);
      for (int pass = 0; pass < 2; ++pass) {
        for (EGLDeviceEXT dev : devices) {
          const bool software = has_extension(eglQueryDeviceStringEXT(dev, EGL_EXTENSIONS), "EGL_MESA_device_software");
          if (software != (pass == 1)) continue;
          if (software && force.empty()) continue;  // surfaceless below is the usual software path
          EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, dev, nullptr);
          if (d == EGL_NO_DISPLAY) continue;
          std::string why;
          EGLContext c = make_gl45_context(d, &why);
          if (c != EGL_NO_CONTEXT)
            return std::unique_ptr<GlContext>(std::make_unique<EglContext>(d, c, width, height, software ? "device, software" : "device"));
          tried.push_back("device: " + why);
        }
      }
    } else {
      tried.push_back("device: EGL_EXT_device_enumeration/EGL_EXT_platform_device not offered");
    }
  }
  // 2. Mesa surfaceless (llvmpipe on CPU-only machines).
  if (force.empty() || force == "surfaceless") {
    if (has_extension(client_ext, "EGL_MESA_platform_surfaceless")) {
      EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
      if (d != EGL_NO_DISPLAY) {
        std::string why;
        EGLContext c = make_gl45_context(d, &why);
        if (c != EGL_NO_CONTEXT) return std::unique_ptr<GlContext>(std::make_unique<EglContext>(d, c, width, height, "surfaceless"));
        tried.push_back("surfaceless: " + why);
      }
    } else {
      tried.push_back("surfaceless: EGL_MESA_platform_surfaceless not offered");
    }
  }
  std::string why = "no headless OpenGL 4.5 context";
  for (const auto& t : tried) why += "; " + t;
  why += ". On a machine without a GPU install Mesa: apt-get install libegl-mesa0 libgl1-mesa-dri";
  return make_error(why);
}

}  // namespace roadlux::visual_server
