// The BTF road material: a surface's dry and wet cmf tables as textures (btf.glsl), uploaded the
// first time a frame needs them, and its per-frame block (sky integrals, water roughness, wet
// weight).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numbers>

#include <fmt/format.h>

#include "../uniform_blocks.hpp"
#include "passes.hpp"

namespace roadlux::visual_server {

namespace {

gl::Texture texture(GLenum target, GLenum format, int w, int h, int layers = 1, int levels = 1) {
  GLuint id = 0;
  glCreateTextures(target, 1, &id);
  if (target == GL_TEXTURE_2D_ARRAY)
    glTextureStorage3D(id, levels, format, w, h, layers);
  else
    glTextureStorage2D(id, levels, format, w, h);
  // texelFetch only: no filtering, no mip levels.
  glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  return gl::Texture(id);
}

template <class T>
void put(const gl::Texture& t, int w, int h, GLenum format, GLenum type, const std::vector<T>& data) {
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTextureSubImage2D(t.id(), 0, 0, 0, w, h, format, type, data.data());
}

// A storage buffer of a head of 4 uints, then `bytes` of data (null: written later).
gl::Buffer headed_buffer(const std::array<uint32_t, 4>& head, const void* data, size_t bytes) {
  gl::Buffer b = gl::make_buffer(static_cast<GLsizeiptr>(sizeof head + bytes), nullptr, GL_DYNAMIC_STORAGE_BIT);
  glNamedBufferSubData(b.id(), 0, sizeof head, head.data());
  if (data && bytes) glNamedBufferSubData(b.id(), sizeof head, static_cast<GLsizeiptr>(bytes), data);
  return b;
}

// Direction candidates, 8 a cell in two RGBA layers: layers 0-1 lights, 2-3 views.
gl::Texture candidate_texture(const btf::Compressed& f) {
  const int P = kDirectionLookupSide;
  gl::Texture lookup = texture(GL_TEXTURE_2D_ARRAY, GL_RGBA16UI, P, P, 4);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  int layer = 0;
  for (const auto* samples : {&f.lights, &f.views}) {
    const std::vector<uint16_t> cand = direction_candidates(*samples, P);
    for (int half = 0; half < 2; ++half, ++layer) {
      std::vector<uint16_t> four(static_cast<size_t>(P) * P * 4);
      for (size_t c = 0; c < static_cast<size_t>(P) * P; ++c)
        for (size_t k = 0; k < 4; ++k) four[c * 4 + k] = cand[c * kDirectionCandidates + 4 * static_cast<size_t>(half) + k];
      glTextureSubImage3D(lookup.id(), 0, 0, 0, layer, P, P, 1, GL_RGBA_INTEGER, GL_UNSIGNED_SHORT, four.data());
    }
  }
  return lookup;
}

// What a texture holds on the GPU: every level's texels times its format's size.
uint64_t texture_bytes(const gl::Texture& t) {
  if (!t) return 0;
  GLint format = 0, levels = 0;
  glGetTextureLevelParameteriv(t.id(), 0, GL_TEXTURE_INTERNAL_FORMAT, &format);
  glGetTextureParameteriv(t.id(), GL_TEXTURE_IMMUTABLE_LEVELS, &levels);
  uint64_t per = 0;
  switch (format) {
    case GL_RGBA32UI: case GL_RGBA32F: per = 16; break;
    case GL_RGBA16UI: case GL_RGBA16F: per = 8; break;
    case GL_RGBA8UI: case GL_R32UI: case GL_R32F: per = 4; break;
    case GL_R16UI: per = 2; break;
    default: per = 0;
  }
  uint64_t bytes = 0;
  for (GLint l = 0; l < std::max(levels, 1); ++l) {
    GLint w = 0, h = 0, d = 0;
    glGetTextureLevelParameteriv(t.id(), l, GL_TEXTURE_WIDTH, &w);
    glGetTextureLevelParameteriv(t.id(), l, GL_TEXTURE_HEIGHT, &h);
    glGetTextureLevelParameteriv(t.id(), l, GL_TEXTURE_DEPTH, &d);
    bytes += per * static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * static_cast<uint64_t>(std::max(d, 1));
  }
  return bytes;
}

uint64_t gpu_bytes(const BtfGpuSet& g) {
  uint64_t b = 0;
  for (const gl::Texture* t : {&g.index, &g.hmaps, &g.uv, &g.lookup, &g.sky, &g.skyh, &g.water_coef, &g.water_basis, &g.albedo, &g.brdf,
                               &g.factor_basis, &g.factor_sky})
    b += texture_bytes(*t);
  for (const gl::Buffer* buf : {&g.coef_buffer, &g.hpairs, &g.uv_buffer})
    if (*buf) {
      GLint64 size = 0;
      glGetNamedBufferParameteri64v(buf->id(), GL_BUFFER_SIZE, &size);
      b += static_cast<uint64_t>(size);
    }
  return b;
}

// A wet set's water basis (btf.glsl btf_water_visibility, btf_factor.frag): R32F, row 0 the
// mean, row 1 + r component r, over the V view samples; null: a rank-0 stand-in of zeros.
gl::Texture water_basis_texture(const btf::CompressedWater* w, int V) {
  const int rank = w ? w->rank : 0;
  std::vector<float> basis(static_cast<size_t>(V) * (1 + rank), 0.0f);
  if (w) {
    std::copy(w->mean.begin(), w->mean.end(), basis.begin());
    std::copy(w->basis.begin(), w->basis.end(), basis.begin() + V);
  }
  gl::Texture t = texture(GL_TEXTURE_2D, GL_R32F, V, 1 + rank);
  put(t, V, 1 + rank, GL_RED, GL_FLOAT, basis);
  return t;
}

// The sky table's rows per layer (btf.glsl btf_sky).
constexpr int kSkyRowsPerLayer = 4096;

// Texture units of set 0 (dry) and set 1 (wet): btf.glsl / surface_btf.frag.
constexpr GLuint kSetUnit[2] = {8, 15};

// The PCA coefficients' buffer (surface_btf.frag btf0_coef_buffer): its head's level offsets
// and binding.
constexpr int kCoefLevels = 16;
constexpr GLuint kCoefBinding = 5, kWetCoefBinding = 10;
// A cmf set's H at every sample pair (btf.glsl btf_hpairs): set 0 and set 1.
constexpr GLuint kHPairsBinding = 6;
// Its U and V tables (btf.glsl btf_uvtab): set 0 and set 1.
constexpr GLuint kUVBinding = 8;

}  // namespace

const ShaderSpec BtfMaterial::kShaders = {{"btf.glsl", "surface_btf.vert"},
                                          {"lamps.glsl", "phong.glsl", "fog.glsl", "btf.glsl", "surface_btf.frag"}};

BtfMaterial::BtfMaterial(BtfSurfaceData data, int material_slot) : data_(std::move(data)), slot_(material_slot) {
  ubo_ = gl::make_buffer(sizeof(std140::BtfBlock), nullptr, GL_DYNAMIC_STORAGE_BIT);
}

Result<void> BtfMaterial::check_limits(const BtfSurfaceData& d) {
  GLint units = 0, size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_IMAGE_UNITS, &units);
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &size);
  if (units < 28)
    return make_error(fmt::format("materials.{}.btf: the BTF shader binds texture units up to 27, this GL has {}", d.slot, units));
  // Its buffers: bindings 4..10 (the factors, the coefficients of both sets, H and the U/V
  // tables of both sets); the factored road's outline band reads 2 in its vertex shader
  // (bindings 1, 2).
  GLint bindings = 0, blocks = 0, vertex_blocks = 0;
  glGetIntegerv(GL_MAX_SHADER_STORAGE_BUFFER_BINDINGS, &bindings);
  glGetIntegerv(GL_MAX_FRAGMENT_SHADER_STORAGE_BLOCKS, &blocks);
  glGetIntegerv(GL_MAX_VERTEX_SHADER_STORAGE_BLOCKS, &vertex_blocks);
  if (bindings < 11 || blocks < 6 || vertex_blocks < 2)
    return make_error(fmt::format("materials.{}.btf: the BTF shaders read storage buffers at bindings up to 10, 6 in a fragment shader and 2 in a "
                                  "vertex shader; this GL has {} bindings, {} fragment and {} vertex shader blocks",
                                  d.slot, bindings, blocks, vertex_blocks));
  GLint layers = 0;
  GLint64 block = 0;
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &layers);
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &block);
  for (const BtfSet* s : {d.dry.get(), d.wet.get()}) {
    if (!s) continue;
    if (s->method == BtfSetMethod::kPca) {
      // The coefficients' buffer: kCoefLevels level offsets in its head, and its size.
      const int levels = btf_dense_levels(*s);
      // (A wet set's water codes are one more plane a level.)
      uint64_t bytes = kCoefLevels * 4;
      const uint64_t planes = uint64_t((s->components + 3) / 4) + (s == d.wet.get() ? 1u : 0u);
      for (int l = 0; l < levels; ++l)
        bytes += uint64_t(std::max(1, s->file.width >> l)) * uint64_t(std::max(1, s->file.height >> l)) * planes * 8;
      if (levels > kCoefLevels || bytes > static_cast<uint64_t>(block))
        return make_error(fmt::format("materials.{}.btf: {}: its coefficients take {} mip levels and {} bytes, the BTF shader reads at most {} "
                                      "levels and this GL a storage buffer of {} bytes",
                                      d.slot, s->path, levels, bytes, kCoefLevels, block));
    }
    if (s->method != BtfSetMethod::kCmf) {
      const size_t L = s->file.lights.size(), V = s->file.views.size();
      const size_t tall = s->method == BtfSetMethod::kRaw ? V * static_cast<size_t>(s->file.height) : std::max(L, static_cast<size_t>(s->file.height));
      const size_t deep = s->method == BtfSetMethod::kRaw ? L : static_cast<size_t>(s->components);
      if (std::max({tall, V, static_cast<size_t>(s->file.width)}) > static_cast<size_t>(size) || deep > static_cast<size_t>(layers))
        return make_error(fmt::format("materials.{}.btf: {} needs a texture {} texels tall and {} layers, this GL allows {} and {}", d.slot,
                                      s->path, tall, deep, size, layers));
      continue;
    }
    const btf::CmfTables& t = s->tables;
    const size_t widest = std::max({static_cast<size_t>(s->file.width), static_cast<size_t>(s->file.height),
                                    static_cast<size_t>(t.R) * t.R, t.lights, t.views, t.kh, t.ku + t.kv, size_t{4096}});
    if (t.kh > static_cast<size_t>(layers))
      return make_error(fmt::format("materials.{}.btf: {}: {} H clusters, this GL allows {} texture layers", d.slot, s->path, t.kh, layers));
    // H at every sample pair, 4 bytes a pair and cluster, in one storage buffer (btf.glsl btf_hpairs).
    const uint64_t hpair_bytes = 16 + uint64_t{t.kh} * t.lights * t.views * 4;
    if (hpair_bytes > static_cast<uint64_t>(block))
      return make_error(fmt::format("materials.{}.btf: {}: H at every sample pair takes {} bytes ({} clusters, {} x {} directions), this GL "
                                    "allows a storage buffer of {}",
                                    d.slot, s->path, hpair_bytes, t.kh, t.lights, t.views, block));
    // The sky table's layers: at most one row per texel.
    if ((t.texels + 4095) / 4096 > static_cast<size_t>(layers))
      return make_error(fmt::format("materials.{}.btf: {}: its sky table needs {} layers, this GL allows {}", d.slot, s->path,
                                    (t.texels + 4095) / 4096, layers));
    if (widest > static_cast<size_t>(size))
      return make_error(fmt::format("materials.{}.btf: {} needs a texture {} texels wide, this GL allows {}", d.slot, s->path, widest, size));
  }
  return {};
}

void BtfMaterial::upload(int which) {
  const BtfSet& s = which == 0 ? *data_.dry : *data_.wet;
  const std::string key = std::string(which == 0 ? "dry:" : "wet:") + s.path;
  if (cache_)
    if (auto it = cache_->find(key); it != cache_->end()) {
      gpu_[which] = it->second;  // another surface of the scene uploaded it
      write_set_block(which);
      return;
    }
  gpu_[which] = std::make_shared<Gpu>();
  if (cache_) (*cache_)[key] = gpu_[which];
  if (s.method != BtfSetMethod::kCmf) {
    upload_dense(which);
    write_set_block(which);
    return;
  }
  Gpu& g = *gpu_[which];
  const btf::CmfTables& t = s.tables;
  const int W = s.file.width, H = s.file.height, R = t.R;
  const int L = static_cast<int>(t.lights), V = static_cast<int>(t.views);
  // Index: H, U, V cluster and, as float bits, the texel's factor k as CmfDecoder forms it; its
  // mip levels down to 1 x 1 (build_btf_pyramid), read with texelFetch at the level the pixel's
  // footprint asks for.
  const BtfPyramid pyramid = build_btf_pyramid(s);
  const int levels = static_cast<int>(pyramid.levels.size());
  g.levels = levels;
  g.level_errors.clear();
  g.proj_errors.clear();
  for (const auto& lv : pyramid.levels) g.level_errors.push_back(lv.rel_error), g.proj_errors.push_back(lv.proj_error);
  g.first_projected = pyramid.first_projected;
  // The projected levels: a per texel and level, the mean ABRDF (rows 1 + light) under its sky
  // integral per view (row 0).
  g.albedo = texture(GL_TEXTURE_2D, GL_RGBA16F, W, H, 1, levels);
  for (int l = 0; l < levels; ++l) {
    const auto& lv = pyramid.levels[static_cast<size_t>(l)];
    glTextureSubImage2D(g.albedo.id(), l, 0, 0, lv.width, lv.height, GL_RGBA, GL_FLOAT, lv.albedo.data());
  }
  {
    std::vector<float> brdf(static_cast<size_t>(V) * (1 + L) * 4, 0.0f);
    const std::vector<double> lw = sky_quadrature_weights(s.file.lights);
    for (int l = 0; l < L; ++l)
      for (int v = 0; v < V; ++v)
        for (int c = 0; c < 3; ++c) {
          const float b = pyramid.brdf[(static_cast<size_t>(l) * V + v) * 4 + c];
          brdf[((1 + static_cast<size_t>(l)) * V + v) * 4 + c] = b;
          brdf[static_cast<size_t>(v) * 4 + c] += static_cast<float>(b * lw[static_cast<size_t>(l)]);
        }
    g.brdf = texture(GL_TEXTURE_2D, GL_RGBA32F, V, 1 + L);
    put(g.brdf, V, 1 + L, GL_RGBA, GL_FLOAT, brdf);
  }
  g.index = texture(GL_TEXTURE_2D, GL_RGBA32UI, W, H, 1, levels);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  for (int l = 0; l < levels; ++l) {
    const auto& lv = pyramid.levels[static_cast<size_t>(l)];
    glTextureSubImage2D(g.index.id(), l, 0, 0, lv.width, lv.height, GL_RGBA_INTEGER, GL_UNSIGNED_INT, lv.index.data());
  }
  const int cells = R * R;
  // H at every sample pair, H_j(cell(l, v)) at (view, light, layer j): the cell lookup done here
  // once rather than by a fetch for each of a pixel's 9 pairs (the same bytes; 9 fetches fewer a
  // light and level).
  {
    std::vector<uint8_t> hp(t.kh * static_cast<size_t>(L) * V * 4, 0);
    for (size_t j = 0; j < t.kh; ++j)
      for (size_t p = 0; p < static_cast<size_t>(L) * V; ++p)
        for (size_t c = 0; c < 3; ++c) hp[(j * L * V + p) * 4 + c] = t.hmaps[(j * static_cast<size_t>(cells) + static_cast<size_t>(t.hcell[p])) * 3 + c];
    // As a buffer (btf.glsl BtfHPairs: its head the view and light counts, then the bytes, 4 a
    // pair): on llvmpipe a buffer load costs less than a texel fetch, and a pixel reads 9 of
    // these a light and level.
    g.hpairs = headed_buffer({static_cast<uint32_t>(V), static_cast<uint32_t>(L), 0u, 0u}, hp.data(), hp.size());
  }
  // U rows then V rows, each as wide as the wider sampling.
  const int uvw = std::max(L, V), uvh = static_cast<int>(t.ku + t.kv);
  std::vector<uint8_t> uv(static_cast<size_t>(uvw) * uvh * 4, 0);
  for (size_t k = 0; k < t.ku; ++k)
    for (int l = 0; l < L; ++l)
      for (int c = 0; c < 3; ++c) uv[(k * uvw + l) * 4 + c] = t.utab[(k * t.lights + l) * 3 + c];
  for (size_t k = 0; k < t.kv; ++k)
    for (int v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) uv[((t.ku + k) * uvw + v) * 4 + c] = t.vtab[(k * t.views + v) * 3 + c];
  // As a buffer (btf.glsl BtfUV: its head the row width, then the bytes, 4 an entry).
  g.uv_buffer = headed_buffer({static_cast<uint32_t>(uvw), 0u, 0u, 0u}, uv.data(), uv.size());
  g.lookup = candidate_texture(s.file);
  // The sky's tables, per unit sky illuminance (btf_surface.hpp): fixed for the material.
  // The sky's table (btf_surface.hpp btf_sky_table): sky = each (H, U) pair's row, R32UI at
  // (U, H); skyh = the rows, RGBA32F at (view, row % 4096, layer row / 4096).
  const BtfSkyTable sky = btf_sky_table(t, s.file.lights);
  g.sky = texture(GL_TEXTURE_2D, GL_R32UI, static_cast<int>(t.ku), static_cast<int>(t.kh));
  put(g.sky, static_cast<int>(t.ku), static_cast<int>(t.kh), GL_RED_INTEGER, GL_UNSIGNED_INT, sky.row);
  {
    const int rows = static_cast<int>(std::max<size_t>(sky.rows, 1)), tall = std::min(rows, kSkyRowsPerLayer);
    const int layers = (rows + kSkyRowsPerLayer - 1) / kSkyRowsPerLayer;
    std::vector<float> values = sky.values;
    values.resize(static_cast<size_t>(layers) * tall * V * 4, 0.0f);
    g.skyh = texture(GL_TEXTURE_2D_ARRAY, GL_RGBA32F, V, tall, layers);
    glTextureSubImage3D(g.skyh.id(), 0, 0, 0, 0, V, tall, layers, GL_RGBA, GL_FLOAT, values.data());
  }
  if (which == 1) {
    // The water layer (without one, a stand-in never read: btf_water.x = 0).
    const btf::CompressedWater* w = s.water ? &*s.water : nullptr;
    g.water_coef = texture(GL_TEXTURE_2D, GL_RGBA8UI, W, H, 1, levels);
    for (int l = 0; l < levels; ++l) {
      const auto& lv = pyramid.levels[static_cast<size_t>(l)];
      std::vector<uint8_t> coef = lv.water;
      coef.resize(static_cast<size_t>(lv.width) * lv.height * 4, 0);
      glTextureSubImage2D(g.water_coef.id(), l, 0, 0, lv.width, lv.height, GL_RGBA_INTEGER, GL_UNSIGNED_BYTE, coef.data());
    }
    g.water_basis = water_basis_texture(w, V);
  }
  g.bytes = gpu_bytes(g);
  write_set_block(which);
}

// A raw or pca dry set (btf.glsl, BTF_RAW and BTF_PCA) or a pca wet one (BTF_WET_FACTORED, with
// its water layer): its levels built on the CPU as exact box filters (btf_surface.hpp), each
// uploaded as it is made.
void BtfMaterial::upload_dense(int which) {
  const BtfSet& s = which == 0 ? *data_.dry : *data_.wet;
  Gpu& g = *gpu_[which];
  const int W = s.file.width, H = s.file.height, L = static_cast<int>(s.file.lights.size()), V = static_cast<int>(s.file.views.size());
  const int levels = btf_dense_levels(s);
  g.levels = levels;
  g.level_errors.assign(static_cast<size_t>(levels), 0.0);  // box filters: exact
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (s.method == BtfSetMethod::kRaw) {
    // Every sample pair a texel: layer = light, row = view * h + y; the sky's light per view.
    g.index = texture(GL_TEXTURE_2D_ARRAY, GL_RGBA16F, W, V * H, L, levels);
    g.hmaps = texture(GL_TEXTURE_2D, GL_RGBA32F, W, V * H, 1, levels);
    for (int l = 0; l < levels; ++l) {
      const int n = std::max(1, W >> l);
      const std::vector<uint16_t> values = btf_raw_level(s, l);
      glTextureSubImage3D(g.index.id(), l, 0, 0, 0, n, V * n, L, GL_RGBA, GL_HALF_FLOAT, values.data());
      const std::vector<float> sky = btf_raw_sky_level(s, l);
      glTextureSubImage2D(g.hmaps.id(), l, 0, 0, n, V * n, GL_RGBA, GL_FLOAT, sky.data());
    }
  } else {
    const int k = s.components, layers = (k + 3) / 4;
    g.index = texture(GL_TEXTURE_2D_ARRAY, GL_RGBA16F, W, H, layers, levels);
    for (int l = 0; l < levels; ++l) {
      const std::vector<float> coef = btf_pca_coef_level(s, l);
      glTextureSubImage3D(g.index.id(), l, 0, 0, 0, std::max(1, W >> l), std::max(1, H >> l), layers, GL_RGBA, GL_FLOAT, coef.data());
    }
    // The same halves as a buffer for BTF_FACTORED and BTF_WET_FACTORED (surface_btf.frag
    // btf0_coef_buffer, btf1_coef_buffer): a head of kCoefLevels level offsets (in texels of 4
    // halves), then each level's layers, rows and texels; read back from the texture, so its
    // bits are the texture's. A wet set's level has one more plane: its water codes (below).
    const int planes = layers + (which == 1 ? 1 : 0);
    std::vector<uint32_t> head(kCoefLevels, 0);
    uint64_t texels = 0;
    for (int l = 0; l < levels && l < kCoefLevels; ++l) {
      head[static_cast<size_t>(l)] = static_cast<uint32_t>(texels);
      texels += uint64_t(std::max(1, W >> l)) * uint64_t(std::max(1, H >> l)) * uint64_t(planes);
    }
    const uint64_t head_bytes = kCoefLevels * sizeof(uint32_t);
    g.coef_buffer = gl::make_buffer(static_cast<GLsizeiptr>(head_bytes + texels * 8), nullptr, GL_DYNAMIC_STORAGE_BIT);
    glNamedBufferSubData(g.coef_buffer.id(), 0, static_cast<GLsizeiptr>(head_bytes), head.data());
    glBindBuffer(GL_PIXEL_PACK_BUFFER, g.coef_buffer.id());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    for (int l = 0; l < levels && l < kCoefLevels; ++l) {
      const int n = std::max(1, W >> l), m = std::max(1, H >> l);
      const uint64_t at = head_bytes + uint64_t{head[static_cast<size_t>(l)]} * 8;
      glGetTextureSubImage(g.index.id(), l, 0, 0, 0, n, m, layers, GL_RGBA, GL_HALF_FLOAT, static_cast<GLsizei>(uint64_t(n) * m * layers * 8),
                           reinterpret_cast<void*>(static_cast<uintptr_t>(at)));
    }
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    // A wet set's water codes at the coefficients' levels (btf_dense_water_level), one uint of
    // 4 codes (rank 1 in its low byte) and a zero a texel, in the plane after its layers: one
    // buffer load where a texel fetch of an RGBA8UI texture cost the dusk frame 10 ms on llvmpipe.
    for (int l = 0; which == 1 && l < levels && l < kCoefLevels; ++l) {
      const int n = std::max(1, W >> l), m = std::max(1, H >> l);
      const std::vector<uint8_t> codes = btf_dense_water_level(s, l);
      std::vector<uint32_t> plane(static_cast<size_t>(n) * m * 2, 0u);
      for (size_t t = 0; t < static_cast<size_t>(n) * m; ++t)
        plane[2 * t] = uint32_t{codes[4 * t]} | uint32_t{codes[4 * t + 1]} << 8 | uint32_t{codes[4 * t + 2]} << 16 | uint32_t{codes[4 * t + 3]} << 24;
      const uint64_t at = head_bytes + (uint64_t{head[static_cast<size_t>(l)]} + uint64_t(n) * m * uint64_t(layers)) * 8;
      glNamedBufferSubData(g.coef_buffer.id(), static_cast<GLintptr>(at), static_cast<GLsizeiptr>(plane.size() * 4), plane.data());
    }
    // The basis: (view, light) texels, one layer a component; the sky's light per component.
    const std::vector<float> basis = btf_pca_basis(s), sky = btf_pca_sky(s);
    g.hmaps = texture(GL_TEXTURE_2D_ARRAY, GL_RGBA32F, V, L, k);
    glTextureSubImage3D(g.hmaps.id(), 0, 0, 0, 0, V, L, k, GL_RGBA, GL_FLOAT, basis.data());
    g.uv = texture(GL_TEXTURE_2D, GL_RGBA32F, V, k);
    put(g.uv, V, k, GL_RGBA, GL_FLOAT, sky);
    // BTF_FACTORED's layout (btf.glsl): layer 3 g + channel holds components 4g..4g+3 of that
    // channel; components past k are 0.
    const size_t P = static_cast<size_t>(L) * V;
    std::vector<float> fb(P * 3 * static_cast<size_t>(layers) * 4, 0.0f), fs(static_cast<size_t>(V) * 3 * layers * 4, 0.0f);
    for (int c = 0; c < k; ++c)
      for (int ch = 0; ch < 3; ++ch) {
        const size_t layer = 3 * static_cast<size_t>(c / 4) + static_cast<size_t>(ch), lane = static_cast<size_t>(c % 4);
        for (size_t p = 0; p < P; ++p) fb[(layer * P + p) * 4 + lane] = basis[(static_cast<size_t>(c) * P + p) * 4 + static_cast<size_t>(ch)];
        for (int v = 0; v < V; ++v)
          fs[(layer * V + static_cast<size_t>(v)) * 4 + lane] = sky[(static_cast<size_t>(c) * V + static_cast<size_t>(v)) * 4 + static_cast<size_t>(ch)];
      }
    g.factor_basis = texture(GL_TEXTURE_2D_ARRAY, GL_RGBA32F, V, L, 3 * layers);
    glTextureSubImage3D(g.factor_basis.id(), 0, 0, 0, 0, V, L, 3 * layers, GL_RGBA, GL_FLOAT, fb.data());
    g.factor_sky = texture(GL_TEXTURE_2D, GL_RGBA32F, V, 3 * layers);
    put(g.factor_sky, V, 3 * layers, GL_RGBA, GL_FLOAT, fs);
  }
  if (which == 1) {
    // The water layer's basis (its codes are in the coefficients' buffer; without a layer, a
    // stand-in never read: btf_water.x = 0).
    const btf::CompressedWater* w = s.water ? &*s.water : nullptr;
    g.water_basis = water_basis_texture(w, V);
  }
  g.lookup = candidate_texture(s.file);
  g.bytes = gpu_bytes(g);
}

void BtfMaterial::write_set_block(int which) {
  const BtfSet& s = which == 0 ? *data_.dry : *data_.wet;
  // w: the cmf set's U clusters; a pca set's components.
  const float fourth = s.method == BtfSetMethod::kPca ? static_cast<float>(s.components) : static_cast<float>(s.tables.ku);
  block_.btf_dims[which] = {{static_cast<float>(s.file.width), static_cast<float>(s.file.height),
                             static_cast<float>(gpu_[which]->levels), fourth}};
  // The projected levels (cmf; the dense sets' levels are exact box filters, never projected).
  const float first = s.method == BtfSetMethod::kCmf && projection_ ? static_cast<float>(gpu_[which]->first_projected) : 1e6f;
  block_.btf_proj_levels.v[which] = first;
  int row = 0;
  for (const auto* samples : {&s.file.lights, &s.file.views}) {
    for (size_t i = 0; i < samples->size(); ++i) {
      const glm::dvec3 d = (*samples)[i].vector();
      block_.btf_dirs[(2 * which + row) * kMaxBtfSamples + static_cast<int>(i)] = {
          {static_cast<float>(d.x), static_cast<float>(d.y), static_cast<float>(d.z), 0.0f}};
    }
    ++row;
  }
}

void BtfMaterial::set_projection(bool on) {
  projection_ = on;
  for (int which = 0; which < 2; ++which)
    if (uploaded(which)) write_set_block(which);
}

Result<void> BtfMaterial::prepare(const FrameInputs& in) {
  if (textured_phong_) {
    bits_ = Variant{kPhongTextured};
    const BtfSet& s = data_.dry ? *data_.dry : *data_.wet;
    if (!albedo_) {
      albedo_w_ = s.file.width, albedo_h_ = s.file.height;
      int levels = 1;
      while ((std::max(albedo_w_, albedo_h_) >> levels) > 0) ++levels;
      GLuint id = 0;
      glCreateTextures(GL_TEXTURE_2D, 1, &id);
      glTextureStorage2D(id, levels, GL_RGBA16F, albedo_w_, albedo_h_);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTextureSubImage2D(id, 0, 0, 0, albedo_w_, albedo_h_, GL_RGBA, GL_FLOAT, btf_albedo_map(s).data());
      glGenerateTextureMipmap(id);
      glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
      glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTextureParameteri(id, GL_TEXTURE_WRAP_S, GL_REPEAT);
      glTextureParameteri(id, GL_TEXTURE_WRAP_T, GL_REPEAT);
      albedo_ = gl::Texture(id);
    }
    std140::BtfBlock& b = block_;
    b.btf_dims[0] = {{static_cast<float>(albedo_w_), static_cast<float>(albedo_h_), 1.0f, 0.0f}};
    b.btf_options = {{tiling_ ? 1.0f : 0.0f, phong_specular_, phong_shininess_, 0.0f}};
    b.btf_tile = {{static_cast<float>(1.0 / data_.tile_along_m), static_cast<float>(1.0 / data_.tile_across_m),
                   static_cast<float>(slot_ - 1), static_cast<float>(static_cast<int>(filter_))}};
    send_block();
    return {};
  }
  const double w = wet_weight(in.wetness, data_.full_wet_film_mm);
  // Which sets the frame draws: only what it needs, and what the surface has.
  bool dry = data_.dry && (w < 1.0 || !data_.wet);
  bool wet = data_.wet && (w > 0.0 || !data_.dry);
  double mix = !dry ? 1.0 : !wet ? 0.0 : w;
  bits_ = Variant{kBtf};
  if (dry) bits_.bits |= method_bits();
  if (wet) bits_.bits |= kBtfWet | wet_method_bits();
  if (dry && wet) bits_.bits |= kBtfBlend;
  // The sets' dimensions and sample directions were written into the block once, at upload; a
  // frame sets what changes (wet weight, water roughness, filter, tiling) and uploads the block
  // only when it differs from the last one.
  for (int which = 0; which < 2; ++which)
    if ((which == 0 ? dry : wet) && !uploaded(which)) upload(which);
  std140::BtfBlock& b = block_;
  b.btf_options = {{tiling_ ? 1.0f : 0.0f, 0.0f, 0.0f, 0.0f}};
  b.btf_tile = {{static_cast<float>(1.0 / data_.tile_along_m), static_cast<float>(1.0 / data_.tile_across_m),
                 static_cast<float>(slot_ - 1), static_cast<float>(static_cast<int>(filter_))}};
  if (wet && data_.wet->water) {
    const btf::CompressedWater& cw = *data_.wet->water;
    for (int r = 0; r < cw.rank; ++r)
      b.btf_water_range[r] = {{cw.coef_range[2 * static_cast<size_t>(r)], cw.coef_range[2 * static_cast<size_t>(r) + 1], 0.0f, 0.0f}};
    // x: 1 + rank, so that a layer of its mean alone (rank 0) is read.
    b.btf_water = {{static_cast<float>(cw.rank + 1), static_cast<float>(cw.params.ior),
                    static_cast<float>(btf::water_alpha(in.wetness.rain_mm_per_h, in.wetness.water_film_m * 1e3)),
                    static_cast<float>(mix)}};
  } else {
    b.btf_water = {{0.0f, 1.333f, 0.0f, static_cast<float>(mix)}};
  }
  send_block();
  return {};
}

// The block as prepared, uploaded only when it differs from the last one sent.
void BtfMaterial::send_block() {
  if (block_sent_ && std::memcmp(&sent_, &block_, sizeof block_) == 0) return;
  glNamedBufferSubData(ubo_.id(), 0, sizeof block_, &block_);
  sent_ = block_;
  block_sent_ = true;
}

uint32_t BtfMaterial::method_bits() const {
  if (!data_.dry) return 0;
  if (data_.dry->method == BtfSetMethod::kPca) return uint32_t(kBtfPca) | (factor_scale_ > 0 ? uint32_t(kBtfFactored) : 0u);
  return data_.dry->method == BtfSetMethod::kRaw ? uint32_t(kBtfRaw) : 0u;
}

uint32_t BtfMaterial::wet_method_bits() const {
  return data_.wet && data_.wet->method == BtfSetMethod::kPca ? uint32_t(kBtfWetFactored) : 0u;
}

std::vector<int> BtfMaterial::factored_sets() const {
  std::vector<int> out;
  if (bits_.has(kBtfFactored)) out.push_back(0);
  if (bits_.has(kBtfWetFactored)) out.push_back(1);
  return out;
}

const BtfSet* BtfMaterial::factored_set(int which) const {
  const BtfSet* s = which == 0 ? data_.dry.get() : which == 1 ? data_.wet.get() : nullptr;
  return s && s->method == BtfSetMethod::kPca ? s : nullptr;
}

const void* BtfMaterial::factor_source(int which) const {
  return factor_scale() > 0 && factored_set(which) ? gpu_[which].get() : nullptr;
}

std::array<GLuint, 2> BtfMaterial::factor_tables(int which) const {
  if (factor_scale() <= 0 || !factored_set(which) || !uploaded(which)) return {0u, 0u};
  return {gpu_[which]->factor_basis.id(), gpu_[which]->factor_sky.id()};
}

bool BtfMaterial::same_factor_directions(int which, const Material& other, int other_which) const {
  const auto* o = dynamic_cast<const BtfMaterial*>(&other);
  const BtfSet* a = factored_set(which);
  const BtfSet* b = o ? o->factored_set(other_which) : nullptr;
  if (!a || !b) return false;
  auto same = [](const std::vector<btf::Direction>& x, const std::vector<btf::Direction>& y) {
    return x.size() == y.size() && std::equal(x.begin(), x.end(), y.begin(), [](const btf::Direction& p, const btf::Direction& q) {
             return p.theta_deg == q.theta_deg && p.phi_deg == q.phi_deg;
           });
  };
  return same(a->file.lights, b->file.lights) && same(a->file.views, b->file.views);
}

int BtfMaterial::factor_groups(int which) const {
  const BtfSet* s = factored_set(which);
  return s ? (s->components + 3) / 4 : 0;
}

std::vector<uint32_t> BtfMaterial::reachable_bits() const {
  std::vector<uint32_t> out;
  if (data_.dry) out.push_back(kBtf | method_bits());
  if (data_.wet) out.push_back(kBtf | kBtfWet | wet_method_bits());
  if (data_.dry && data_.wet) out.push_back(kBtf | kBtfWet | kBtfBlend | method_bits() | wet_method_bits());
  return out;
}

std::vector<std::string> BtfMaterial::factored_paths() const {
  std::vector<std::string> out;
  if (method_bits() & kBtfFactored) out.push_back(data_.dry->path);
  if (wet_method_bits()) out.push_back(data_.wet->path);
  return out;
}

void BtfMaterial::bind() const {
  glBindBufferBase(GL_UNIFORM_BUFFER, std140::BtfBlock::kBinding, ubo_.id());
  if (textured_phong_) {
    glBindSampler(kSetUnit[0], 0);
    glBindTextureUnit(kSetUnit[0], albedo_.id());
    return;
  }
  // BTF_FACTORED and BTF_WET_FACTORED read the coefficients from their buffers; every other
  // path reads unit 8 with texelFetch.
  glBindSampler(kSetUnit[0], 0);
  if (bits_.has(kBtfFactored) && uploaded(0) && gpu_[0]->coef_buffer) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kCoefBinding, gpu_[0]->coef_buffer.id());
  if (bits_.has(kBtfWetFactored) && uploaded(1) && gpu_[1]->coef_buffer)
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kWetCoefBinding, gpu_[1]->coef_buffer.id());
  for (int which = 0; which < 2; ++which) {  // a cmf set's H at every pair and U, V tables (btf.glsl btf_hpairs, btf_uvtab)
    if (!uploaded(which)) continue;
    if (gpu_[which]->hpairs) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kHPairsBinding + static_cast<GLuint>(which), gpu_[which]->hpairs.id());
    if (gpu_[which]->uv_buffer) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kUVBinding + static_cast<GLuint>(which), gpu_[which]->uv_buffer.id());
  }
  for (int which = 0; which < 2; ++which) {
    if (!uploaded(which)) continue;
    const Gpu& g = *gpu_[which];
    const GLuint u = kSetUnit[which];
    // Unit u + 3 is free (it held the H cells before H was tabulated per sample pair).
    const bool factored = bits_.has(which == 0 ? kBtfFactored : kBtfWetFactored);
    const GLuint ids[9] = {g.index.id(), factored ? g.factor_basis.id() : g.hmaps.id(), factored ? g.factor_sky.id() : g.uv.id(), 0u,
                           g.lookup.id(), g.sky.id(), g.skyh.id(), g.water_coef.id(), g.water_basis.id()};
    for (GLuint k = 0; k < (which == 1 ? 9u : 7u); ++k)
      if (k != 3) glBindTextureUnit(u + k, ids[k]);
    glBindTextureUnit(24 + 2 * static_cast<GLuint>(which), g.albedo.id());
    glBindTextureUnit(25 + 2 * static_cast<GLuint>(which), g.brdf.id());
  }
}

std::vector<std::string> BtfMaterial::uploaded() const {
  std::vector<std::string> out;
  for (int which = 0; which < 2; ++which) {
    if (!uploaded(which)) continue;
    const Gpu& g = *gpu_[which];
    const BtfSet& s = which == 0 ? *data_.dry : *data_.wet;
    if (s.method != BtfSetMethod::kCmf) {
      out.push_back(fmt::format("{}: {} {} ({} {} B in the file, {} B on the GPU{}, {} mip levels, exact box filters{})", data_.slot,
                                which == 0 ? "dry" : "wet", s.path,
                                s.method == BtfSetMethod::kRaw ? "uncompressed," : fmt::format("pca c = {},", s.components), s.payload_bytes, g.bytes,
                                gpu_[which].use_count() > 2 ? ", shared with another surface" : "", g.levels,
                                s.method == BtfSetMethod::kPca && (factor_scale_ > 0 || which == 1)
                                    ? fmt::format(", factored: angular factors at 1/{} resolution, finer where a pixel spans more than "
                                                  "1/{} of {:.2f} deg, coarser where they would pass {} MiB",
                                                  std::max(factor_scale_, 1), std::max(factor_scale_, 1), RoadPass::kMaxFactorTexelRad * 180 / std::numbers::pi,
                                                  RoadPass::kMaxFactorBytes >> 20)
                                    : ""));
      continue;
    }
    // The cmf pyramid's errors by level (a dense set has none: its levels are exact, and it has
    // no projected ones, whose list the first version read past the end of).
    std::string errs, proj;
    for (size_t l = 1; l < g.level_errors.size() && l < g.proj_errors.size(); ++l) {
      errs += fmt::format("{}{:.3f}", l == 1 ? "" : " ", g.level_errors[l]);
      proj += fmt::format("{}{:.3f}", l == 1 ? "" : " ", g.proj_errors[l]);
    }
    out.push_back(fmt::format("{}: {} {} ({} B in the file, {} B on the GPU{}, {} mip levels, rel. error of levels 1.. against the "
                              "box-filtered BTF: triples {}, projected {}; projected from level {})",
                              data_.slot, which == 0 ? "dry" : "wet", s.path, s.payload_bytes, g.bytes,
                              gpu_[which].use_count() > 2 ? ", shared with another surface" : "", g.levels, errs, proj,
                              projection_ ? std::to_string(g.first_projected) : "none (off)"));
  }
  return out;
}

}  // namespace roadlux::visual_server
