#include <algorithm>
#include <chrono>
#include <limits>

#include <glm/matrix.hpp>

#include "../uniform_blocks.hpp"
#include "passes.hpp"
#include "roadlux/headlamps/lamp_table.hpp"
#include "roadlux/visual_server/airlight.hpp"

namespace roadlux::visual_server {

// The tile lists' masks hold a bit a lamp.
static_assert(kMaxLitLamps <= 32, "a lamp's bit in the tile lists' 32-bit masks");

namespace {

using headlamps::kLampTableCore;
using headlamps::kLampTablePeriphery;
// One layer: the core's rows, then the periphery's (lamps.glsl).
constexpr int kAtlasWidth = std::max(kLampTableCore.nh, kLampTablePeriphery.nh);
constexpr int kAtlasHeight = kLampTableCore.nv + kLampTablePeriphery.nv;

gl::Texture make_array(int layers) {
  GLuint id = 0;
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &id);
  glTextureStorage3D(id, 1, GL_RGBA32F, kAtlasWidth, kAtlasHeight, std::max(layers, 1));
  // texelFetch only: no filtering, no mip levels.
  glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  return gl::Texture(id);
}

// Texel (h, v) of a grid holds the four nodes of the cell it starts, (h, v), (h + 1, v),
// (h, v + 1), (h + 1, v + 1) (the last row and column repeat themselves), so that the shader's
// bilinear lookup is one fetch instead of four: on llvmpipe the four fetches cost 2.9 ms a lamp
// of a 1280x1024 night road pass, 40 % of the lamp. Writes rows [row0, row0 + nv) of `atlas`.
void gather_cells(const std::vector<float>& grid, const headlamps::AngularGrid& g, int row0, std::vector<float>& atlas) {
  for (int v = 0; v < g.nv; ++v)
    for (int h = 0; h < g.nh; ++h) {
      const int h1 = std::min(h + 1, g.nh - 1), v1 = std::min(v + 1, g.nv - 1);
      float* t = &atlas[(static_cast<size_t>(row0 + v) * kAtlasWidth + h) * 4];
      t[0] = grid[static_cast<size_t>(v) * g.nh + h];
      t[1] = grid[static_cast<size_t>(v) * g.nh + h1];
      t[2] = grid[static_cast<size_t>(v1) * g.nh + h];
      t[3] = grid[static_cast<size_t>(v1) * g.nh + h1];
    }
}

}  // namespace

LampLights::LampLights() {
  tables_ = make_array(1);
  ubo_ = gl::make_buffer(sizeof(std140::LampBlock), nullptr, GL_DYNAMIC_STORAGE_BIT);
}

void LampLights::set_lamps(const VehicleLamps& lamps) {
  const auto& ps = lamps.photometries();
  const int layers = static_cast<int>(ps.size());
  tables_ = make_array(layers);
  layer_max_grid_.clear();
  std::vector<float> atlas(static_cast<size_t>(kAtlasWidth) * kAtlasHeight * 4, 0.0f);
  for (int i = 0; i < layers; ++i) {
    const headlamps::LampTable t = headlamps::sample_lamp_table(*ps[static_cast<size_t>(i)]);
    gather_cells(t.core, kLampTableCore, 0, atlas);
    gather_cells(t.periphery, kLampTablePeriphery, kLampTableCore.nv, atlas);
    // The binned largest nodes, for the tile lists (the bilinear lookup never exceeds them).
    layer_max_grid_.push_back(lamp_max_grid(t));
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTextureSubImage3D(tables_.id(), 0, 0, 0, i, kAtlasWidth, kAtlasHeight, 1, GL_RGBA, GL_FLOAT, atlas.data());
  }
  version_ = lamps.version();
}

void LampLights::upload_frame(const FrameInputs& in, int width, int height, const LampBoundSurfaces& surfaces, double threshold) {
  std140::LampBlock b{};
  const size_t n = std::min(in.lamps.size(), kMaxLitLamps);
  b.lamp_count = {{static_cast<float>(n), 0.0f, 0.0f, 0.0f}};
  for (size_t i = 0; i < n; ++i) {
    const LampInput& l = in.lamps[i];
    const glm::dvec3 rel = l.position_world - in.camera.eye_world;  // in double
    b.lamp_data[4 * i] = {{static_cast<float>(rel.x), static_cast<float>(rel.y), static_cast<float>(rel.z),
                           static_cast<float>(l.intensity_scale)}};
    // Rows of lamp_from_world = columns of world_from_lamp (a rotation).
    for (int r = 0; r < 3; ++r) {
      const glm::dvec3 row = l.world_from_lamp[r];
      // w: the table layer; the intensity towards the eye (analytic airlight); 1 for an ego lamp.
      const float w[3] = {static_cast<float>(l.layer), static_cast<float>(l.intensity_towards_eye_cd * l.intensity_scale),
                          l.ego ? 1.0f : 0.0f};
      b.lamp_data[4 * i + 1 + r] = {{static_cast<float>(row.x), static_cast<float>(row.y), static_cast<float>(row.z), w[r]}};
    }
  }
  glNamedBufferSubData(ubo_.id(), 0, sizeof b, &b);

  // The tile lists.
  std::vector<LampBoundSource> sources(n);
  for (size_t i = 0; i < n; ++i) {
    const LampInput& l = in.lamps[i];
    const size_t layer = static_cast<size_t>(l.layer);
    // A layer the tables do not hold reads as unbounded: that lamp is kept everywhere.
    sources[i].position = l.position_world - in.camera.eye_world;
    sources[i].grid = layer < layer_max_grid_.size() ? &layer_max_grid_[layer] : nullptr;
    sources[i].max_intensity_cd = (sources[i].grid ? sources[i].grid->overall : std::numeric_limits<double>::infinity()) * l.intensity_scale;
    sources[i].lamp_from_world = glm::transpose(l.world_from_lamp);
    sources[i].intensity_scale = l.intensity_scale;
  }
  const double beta = in.fog.enabled ? in.fog.beta_per_m : 0.0;
  const auto start = std::chrono::steady_clock::now();
  const LampTileMasks t = lamp_tile_masks(in.camera.clip_from_eye, width, height, kLampTilePx, surfaces, in.camera.eye_world, sources, beta, threshold);
  if (t.nx != tiles_nx_ || t.ny != tiles_ny_) {
    GLuint id = 0;
    glCreateTextures(GL_TEXTURE_2D, 1, &id);
    glTextureStorage2D(id, 1, GL_R32UI, t.nx, t.ny);
    glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    tiles_ = gl::Texture(id);
    tiles_nx_ = t.nx;
    tiles_ny_ = t.ny;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage2D(tiles_.id(), 0, 0, 0, t.nx, t.ny, GL_RED_INTEGER, GL_UNSIGNED_INT, t.masks.data());
  cpu_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  pairs_kept_ = t.pairs_kept;
  pairs_ = t.surface_tiles * n;
}

void LampLights::prepare_airlight_table() {
  if (!airlight_) {
    // 0.6 s of quadrature on this machine: once per process, at scene load, never on the
    // render loop's first foggy night frame.
    static const AirlightTable t = make_airlight_table(kAirlightTableS, kAirlightTableV);
    GLuint id = 0;
    glCreateTextures(GL_TEXTURE_2D, 1, &id);
    glTextureStorage2D(id, 1, GL_R32F, t.ns, t.nv);
    glTextureSubImage2D(id, 0, 0, 0, t.ns, t.nv, GL_RED, GL_FLOAT, t.g.data());
    glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTextureParameteri(id, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTextureParameteri(id, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    airlight_ = gl::Texture(id);
  }
}

void LampLights::bind_airlight_table() const { glBindTextureUnit(7, airlight_.id()); }

void LampLights::bind() const {
  glBindBufferBase(GL_UNIFORM_BUFFER, std140::LampBlock::kBinding, ubo_.id());
  glBindTextureUnit(4, tables_.id());
  glBindTextureUnit(3, tiles_.id());
}

}  // namespace roadlux::visual_server
