// The full-screen passes: sky (with the ground), tone map, and the benchmark references. Each draws one
// triangle that covers the target (fullscreen.vert).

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

Result<void> TonemapPass::draw(const PassContext& ctx, const HdrTarget& source, GLuint framebuffer, int width, int height) {
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer);
  glViewport(0, 0, width, height);
  glDisable(GL_DEPTH_TEST);
  glBindTextureUnit(0, source.color.id());
  auto r = fullscreen(ctx, {"tonemap.frag"}, Variant{});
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
