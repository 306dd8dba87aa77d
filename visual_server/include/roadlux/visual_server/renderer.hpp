#pragma once
// The renderer: sky, ground and road into an HDR float framebuffer (cd/m2 per linear Rec.709
// channel), then a tone-mapping pass for display and PNG. Needs a current GL 4.5 context.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "roadlux/visual_server/scene.hpp"
#include "roadlux/visual_server/sun.hpp"

namespace roadlux::visual_server {

struct View {
  glm::dmat4 world_from_vehicle{1.0};
  glm::dvec3 eye_point_vehicle{1.5, 0.37, 1.2};  // m
};

struct Lighting {
  Daylight daylight;
  std::optional<double> fog_visibility_m;  // meteorological optical range; empty = unlimited
};

// What a frame needs compiled in; each flag adds code to the shaders only when set.
struct ShaderFeatures {
  bool fog = false;
  bool sky_ambient = true;
  bool operator<(const ShaderFeatures& o) const {
    return std::tie(fog, sky_ambient) < std::tie(o.fog, o.sky_ambient);
  }
  std::string defines() const;
};

struct FrameTiming {
  double cpu_ms = 0;  // submit time, plus the wait when `finish` was asked
};

// The camera's rotation-only view: GL camera axes from the vehicle axes (x fwd -> -z, y left
// -> -x, z up -> y). Exposed for tests.
glm::dmat4 view_from_world_rotation(const glm::dmat4& world_from_eye);
// Reversed-Z infinite perspective for glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE): depth 1 at
// the near plane, 0 at infinity, so visibility is unlimited and far precision stays high.
glm::dmat4 reversed_z_infinite_perspective(double vertical_fov_rad, double aspect, double near_m);

// Exposure that maps an 18 % grey card under the frame's horizontal illuminance to mid-grey.
double auto_exposure(const Daylight& d);

class Renderer {
 public:
  static std::unique_ptr<Renderer> create(int width, int height, const SceneDescription& scene, std::string* error);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  void set_scene(const SceneDescription& scene);
  const SceneDescription& scene() const { return scene_; }

  // Draws one frame into the HDR target; with finish = true waits for the GPU (timing).
  FrameTiming render(const View& view, const Lighting& lighting, bool finish = true);

  // Linear luminance, top row first, width*height*3 floats, cd/m2.
  std::vector<float> read_linear_rgb() const;
  // Tone-mapped sRGB, top row first, width*height*4 bytes.
  std::vector<uint8_t> read_display_rgba8();
  // Tone-maps into the default framebuffer (window mode).
  void present(int framebuffer_width, int framebuffer_height);

  int width() const { return width_; }
  int height() const { return height_; }
  double exposure() const { return exposure_; }
  const ShaderFeatures& last_features() const { return last_features_; }
  size_t road_vertex_count() const { return road_vertex_count_; }

 private:
  Renderer(int w, int h);
  struct Program;
  bool init(std::string* error);
  Program& program(const std::string& vert, const std::string& frag, const ShaderFeatures& f);
  void tonemap_into(unsigned framebuffer, int w, int h);

  int width_, height_;
  SceneDescription scene_;
  unsigned hdr_fbo_ = 0, hdr_color_ = 0, depth_ = 0;
  unsigned ldr_fbo_ = 0, ldr_color_ = 0;
  unsigned ubo_ = 0, vao_ = 0, road_vbo_ = 0, ground_vbo_ = 0, empty_vao_ = 0;
  size_t road_vertex_count_ = 0;
  double exposure_ = 1.0;
  ShaderFeatures last_features_;
  std::map<std::tuple<std::string, std::string, ShaderFeatures>, std::unique_ptr<Program>> programs_;
  std::string last_program_error_;
};

}  // namespace roadlux::visual_server
