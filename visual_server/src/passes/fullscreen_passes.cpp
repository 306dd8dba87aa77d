// The full-screen passes: sky (with the ground), tone map, and the benchmark references. Each draws one
// triangle that covers the target (fullscreen.vert).

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "../uniform_blocks.hpp"
#include "passes.hpp"

namespace roadlux::visual_server {

namespace {

Result<void> fullscreen(const PassContext& ctx, const std::vector<std::string>& frag, Variant v,
                        const std::vector<std::string>& vert = {"fullscreen.vert"}) {
  auto prog = ctx.programs.get({vert, frag}, v);
  if (!prog) return prog.error();
  glUseProgram(*prog);
  glBindVertexArray(ctx.empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  return {};
}

// A reduced-resolution R32F target (airlight, the glare veil's far part), read back bilinearly
// and clamped at its edges, with its framebuffer.
void make_low_target(int width, int height, gl::Texture& texture, gl::Framebuffer& fbo) {
  texture = gl::make_texture_2d(GL_R32F, width, height);
  glTextureParameteri(texture.id(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture.id(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(texture.id(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.id(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  fbo = gl::make_framebuffer();
  glNamedFramebufferTexture(fbo.id(), GL_COLOR_ATTACHMENT0, texture.id(), 0);
}

}  // namespace

const ShaderSpec SkyPass::kSkyShaders{{"clip_above_horizon.glsl", "fullscreen.vert"}, {"fog.glsl", "sky.frag"}};
const ShaderSpec SkyPass::kGroundShaders{{"clip_below_horizon.glsl", "fullscreen.vert"}, {"lamps.glsl", "phong.glsl", "fog.glsl", "ground.frag"}};

Result<void> SkyPass::draw(const PassContext& ctx, HdrTarget& target) {
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  // The triangle lies at depth 0; GEQUAL passes only where nothing nearer was drawn, so the
  // early depth test skips every road pixel.
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GEQUAL);
  glDepthMask(GL_FALSE);
  // Sky above the horizon, ground below: one triangle clipped at the horizon each way, so
  // neither shader carries the other's work (llvmpipe runs both sides of a branch).
  glEnable(GL_CLIP_DISTANCE0);
  auto r = fullscreen(ctx, kSkyShaders.fragment, ctx.variant, kSkyShaders.vertex);
  if (r) r = fullscreen(ctx, kGroundShaders.fragment, ctx.variant, kGroundShaders.vertex);
  glDisable(GL_CLIP_DISTANCE0);
  glDepthMask(GL_TRUE);
  glDisable(GL_DEPTH_TEST);
  return r;
}

const ShaderSpec GlarePass::kShaders{{"ndc_remap.glsl", "fullscreen.vert"}, {"glare.glsl", "glare.frag"}};

const ShaderSpec GlarePass::kNearShaders{{"glare_near.vert"}, {"glare.glsl", "glare_near.frag"}};

const ShaderSpec GlarePass::kVisibilityShaders{{"fullscreen.vert"}, {"glare_visibility.frag"}};


GlarePass::GlarePass() {
  ubo_ = gl::make_buffer(sizeof(std140::GlareBlock), nullptr, GL_DYNAMIC_STORAGE_BIT);
  visible_ = gl::make_buffer(static_cast<GLsizeiptr>(kMaxGlareSources * sizeof(float)), nullptr, 0);
}

void GlarePass::set_target(const HdrTarget& target) {
  fbo_ = gl::make_framebuffer();
  glNamedFramebufferTexture(fbo_.id(), GL_COLOR_ATTACHMENT0, target.color.id(), 0);
  // The visibility pass draws into nothing that matters: a 32 x 1 scratch colour target.
  scratch_ = gl::make_texture_2d(GL_R8, static_cast<int>(kMaxGlareSources), 1);
  scratch_fbo_ = gl::make_framebuffer();
  glNamedFramebufferTexture(scratch_fbo_.id(), GL_COLOR_ATTACHMENT0, scratch_.id(), 0);
  // Texel i's centre lies at the frame's pixel coordinate d (i - 1) (d = kFarDownsample): one
  // texel of margin a side, so no pixel reads past the outermost centres.
  frame_width_ = target.width;
  frame_height_ = target.height;
  low_width_ = (target.width + kFarDownsample - 1) / kFarDownsample + 2;
  low_height_ = (target.height + kFarDownsample - 1) / kFarDownsample + 2;
  make_low_target(low_width_, low_height_, low_, low_fbo_);
}

namespace {

// The NDC rectangle that holds the cone of half-angle theta0 (rad) around the unit direction
// dir from the eye: the bounding box of 32 points of its rim, projected, widened by 2 pixels
// (the rim's chords fall short of the ellipse by cos(pi/32): under half a pixel for a cone 80
// pixels wide). The whole screen when part of the cone lies behind the eye or the projection
// is parallel.
glm::vec4 near_rectangle(const Camera& camera, const glm::dvec3& dir, double theta0, int width, int height) {
  const glm::vec4 screen{-1.0f, -1.0f, 1.0f, 1.0f};
  if (camera.orthographic || theta0 >= 0.5 * std::numbers::pi) return screen;
  const glm::dvec3 u = glm::normalize(std::abs(dir.z) < 0.9 ? glm::cross(dir, glm::dvec3(0, 0, 1)) : glm::cross(dir, glm::dvec3(1, 0, 0)));
  const glm::dvec3 w = glm::cross(dir, u);
  glm::dvec2 lo(1e300), hi(-1e300);
  for (int k = 0; k < 32; ++k) {
    const double phi = 2.0 * std::numbers::pi * k / 32;
    const glm::dvec3 r = std::cos(theta0) * dir + std::sin(theta0) * (std::cos(phi) * u + std::sin(phi) * w);
    const glm::dvec4 clip = camera.clip_from_eye * glm::dvec4(r, 1.0);
    if (!(clip.w > 1e-9)) return screen;
    const glm::dvec2 ndc = glm::dvec2(clip) / clip.w;
    lo = glm::min(lo, ndc);
    hi = glm::max(hi, ndc);
  }
  const glm::dvec2 margin(4.0 / width, 4.0 / height);
  lo = glm::clamp(lo - margin, -1.0, 1.0);
  hi = glm::clamp(hi + margin, -1.0, 1.0);
  return {static_cast<float>(lo.x), static_cast<float>(lo.y), static_cast<float>(hi.x), static_cast<float>(hi.y)};
}

}  // namespace

size_t GlarePass::upload(const FrameInputs& in, const scenarios::SceneDescription& scene, int width, int height) {
  sources_.clear();
  window_.clear();
  for (const GlareSource& g : in.glare_sources)
    if (g.in_view && g.e_eye_lx > 0) sources_.push_back(g);
  std::stable_sort(sources_.begin(), sources_.end(), [](const GlareSource& a, const GlareSource& b) { return a.e_eye_lx > b.e_eye_lx; });
  if (sources_.size() > kMaxGlareSources) sources_.resize(kMaxGlareSources);
  // A pixel's solid angle: (2 tan(fov/2) / height)^2 cos^3 of its angle off the axis (square pixels).
  const double pixel = 2.0 * std::tan(0.5 * in.camera.vertical_fov_rad) / height;
  // The near part ends at 20 texels of the far part's resolution, at the view centre (off the
  // axis a texel subtends less): glare.glsl says why.
  const double theta0 = std::min(20.0 * kFarDownsample * std::atan(pixel), 0.5 * std::numbers::pi);
  std140::GlareBlock b{};
  b.glare_params = {{static_cast<float>(sources_.size()), static_cast<float>(1.0 + std::pow(scene.observer_age_years / 62.5, 4.0)),
                     static_cast<float>(scene.eye_pigmentation), static_cast<float>(theta0 * 180.0 / std::numbers::pi)}};
  const glm::dvec3 axis = glm::dvec3(in.camera.world_from_eye[0]);
  for (size_t i = 0; i < sources_.size(); ++i) {
    const GlareSource& g = sources_[i];
    const glm::dvec3 rel = g.position_world - in.camera.eye_world;
    const glm::dvec4 clip = in.camera.clip_from_eye * glm::dvec4(rel, 1.0);
    const glm::dvec3 ndc = glm::dvec3(clip) / clip.w;
    const glm::dvec3 win{std::clamp(std::floor((ndc.x * 0.5 + 0.5) * width), 0.0, width - 1.0) + 0.5,
                         std::clamp(std::floor((ndc.y * 0.5 + 0.5) * height), 0.0, height - 1.0) + 0.5, ndc.z};
    window_.push_back(win);
    const glm::dvec3 dir = rel / glm::length(rel);
    const double cos_off = std::max(glm::dot(dir, axis), 1e-3);
    const double omega = pixel * pixel * cos_off * cos_off * cos_off;
    b.glare_sources[3 * i] = {{static_cast<float>(dir.x), static_cast<float>(dir.y), static_cast<float>(dir.z),
                               static_cast<float>(g.e_eye_lx)}};
    b.glare_sources[3 * i + 1] = {{static_cast<float>(win.x), static_cast<float>(win.y), static_cast<float>(win.z),
                                   static_cast<float>(g.e_eye_lx / omega)}};
    const glm::vec4 rect = near_rectangle(in.camera, dir, theta0, width, height);
    b.glare_sources[3 * i + 2] = {{rect.x, rect.y, rect.z, rect.w}};
  }
  glNamedBufferSubData(ubo_.id(), 0, sizeof b, &b);
  return sources_.size();
}

// The far part's viewport NDC p is the frame's q = s p + o (the texel centres of set_target):
// (s.x, s.y, o.x, o.y).
std::array<double, 4> GlarePass::far_remap() const {
  constexpr double d = kFarDownsample;
  return {d * low_width_ / frame_width_, d * low_height_ / frame_height_, d * (low_width_ - 2) / frame_width_ - 1.0,
          d * (low_height_ - 2) / frame_height_ - 1.0};
}

std::array<float, 4> GlarePass::veil_uv_from_ndc() const {
  // far_remap inverted: the frame's q reads the texture at u = ((q - o) / s + 1) / 2.
  const auto [sx, sy, ox, oy] = far_remap();
  return {static_cast<float>(0.5 / sx), static_cast<float>(0.5 / sy), static_cast<float>(0.5 - 0.5 * ox / sx),
          static_cast<float>(0.5 - 0.5 * oy / sy)};
}

Result<void> GlarePass::draw(const PassContext& ctx, const HdrTarget& target) {
  if (sources_.empty()) return {};
  glBindBufferBase(GL_UNIFORM_BUFFER, std140::GlareBlock::kBinding, ubo_.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, visible_.id());
  glDisable(GL_DEPTH_TEST);
  // Visibility: one fragment a source.
  glBindFramebuffer(GL_FRAMEBUFFER, scratch_fbo_.id());
  glViewport(0, 0, static_cast<GLsizei>(sources_.size()), 1);
  glBindTextureUnit(6, target.depth.id());
  auto r = fullscreen(ctx, kVisibilityShaders.fragment, Variant{}, kVisibilityShaders.vertex);
  if (!r) {
    glViewport(0, 0, target.width, target.height);
    return r;
  }
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  // The veil's far part at reduced resolution.
  glBindFramebuffer(GL_FRAMEBUFFER, low_fbo_.id());
  glViewport(0, 0, low_width_, low_height_);
  const auto [sx, sy, ox, oy] = far_remap();
  auto far_prog = ctx.programs.get(kShaders, Variant{});
  if (!far_prog) {
    glViewport(0, 0, target.width, target.height);
    return far_prog.error();
  }
  glProgramUniform4f(*far_prog, 0, static_cast<float>(sx), static_cast<float>(sy), static_cast<float>(ox), static_cast<float>(oy));
  r = fullscreen(ctx, kShaders.fragment, Variant{}, kShaders.vertex);
  glViewport(0, 0, target.width, target.height);
  if (!r) return r;
  // (The far part is added late: LateAdd.) Each source's near part and image over its rectangle.
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.id());
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE);
  {
    auto prog = ctx.programs.get(kNearShaders, Variant{});
    if (!prog) {
      r = prog.error();
    } else {
      glUseProgram(*prog);
      glBindVertexArray(ctx.empty_vao);
      glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(sources_.size()));
    }
  }
  glDisable(GL_BLEND);
  return r;
}

const ShaderSpec AirlightPass::kMarch{{"fullscreen.vert"}, {"lamps.glsl", "fog.glsl", "airlight_march.frag"}};
const ShaderSpec LateAdd::kBlend{{"fullscreen.vert"}, {"late_add.glsl", "late_add.frag"}};
const ShaderSpec TonemapPass::kShaders{{"fullscreen.vert"}, {"late_add.glsl", "tonemap.frag"}};

void AirlightPass::set_target(const HdrTarget& target, int width, int height) {
  width_ = std::clamp(width, 1, std::max(target.width, 1));
  height_ = std::clamp(height, 1, std::max(target.height, 1));
  make_low_target(width_, height_, low_, low_fbo_);
}

Result<void> AirlightPass::march(const PassContext& ctx, const HdrTarget& target) {
  glDisable(GL_DEPTH_TEST);
  glBindFramebuffer(GL_FRAMEBUFFER, low_fbo_.id());
  glViewport(0, 0, width_, height_);
  glBindTextureUnit(6, target.depth.id());
  auto r = fullscreen(ctx, kMarch.fragment, ctx.variant, kMarch.vertex);
  glViewport(0, 0, target.width, target.height);
  return r;
}

Variant LateAdd::variant_of(bool veil, bool airlight) {
  uint32_t bits = veil ? uint32_t(kGlare) : 0u;
  if (airlight) bits |= uint32_t(kFog | kHeadlamps | kHeadlampAirlight);
  return filter_variant(Variant{bits});
}

Variant LateAdd::variant() const { return variant_of(veil != 0, airlight != 0); }

void LateAdd::bind(GLuint program) const {
  if (veil) {
    glBindTextureUnit(8, veil);
    glProgramUniform4f(program, 0, veil_uv_from_ndc[0], veil_uv_from_ndc[1], veil_uv_from_ndc[2], veil_uv_from_ndc[3]);
  }
  if (airlight) glBindTextureUnit(9, airlight);
}

Result<void> LateAdd::blend(const PassContext& ctx, const HdrTarget& target) const {
  if (!any()) return {};
  auto prog = ctx.programs.get(kBlend, variant());
  if (!prog) return prog.error();
  bind(*prog);
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  glViewport(0, 0, target.width, target.height);
  glDisable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE);
  auto r = fullscreen(ctx, kBlend.fragment, variant(), kBlend.vertex);
  glDisable(GL_BLEND);
  return r;
}

Result<void> TonemapPass::draw(const PassContext& ctx, const HdrTarget& source, GLuint framebuffer, int width, int height,
                               const LateAdd& late) {
  const Variant v = late.variant();
  auto prog = ctx.programs.get(kShaders, v);
  if (!prog) return prog.error();
  late.bind(*prog);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer);
  glViewport(0, 0, width, height);
  glDisable(GL_DEPTH_TEST);
  glBindTextureUnit(0, source.color.id());
  auto r = fullscreen(ctx, kShaders.fragment, v, kShaders.vertex);
  glViewport(0, 0, source.width, source.height);
  return r;
}

Result<void> ReferencePasses::flat(const PassContext& ctx, HdrTarget& target) {
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  glDisable(GL_DEPTH_TEST);
  return fullscreen(ctx, {"flat.frag"}, Variant{});
}

Result<void> ReferencePasses::fullscreen_shading(const PassContext& ctx, HdrTarget& target) {
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  glDisable(GL_DEPTH_TEST);
  return fullscreen(ctx, {"lamps.glsl", "phong.glsl", "fullscreen_shading.frag"}, ctx.variant);
}

}  // namespace roadlux::visual_server
