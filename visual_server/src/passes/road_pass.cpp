#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>

#include <fmt/format.h>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>

#include "../uniform_blocks.hpp"
#include "passes.hpp"

namespace roadlux::visual_server {

namespace {

// True when the box (eye-relative corners lo..hi) lies wholly outside one clip plane of the
// reversed-Z infinite frustum: left, right, bottom, top, or behind the near plane.
bool outside_frustum(const glm::dmat4& clip_from_eye, const glm::dvec3& lo, const glm::dvec3& hi, double near_m) {
  int out[5] = {0, 0, 0, 0, 0};
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z);
    const glm::dvec4 q = clip_from_eye * glm::dvec4(p, 1.0);
    out[0] += q.x < -q.w;
    out[1] += q.x > q.w;
    out[2] += q.y < -q.w;
    out[3] += q.y > q.w;
    out[4] += q.w < near_m;
  }
  for (int k : out)
    if (k == 8) return true;
  return false;
}

gl::VertexArray road_vertex_array() {
  gl::VertexArray vao = gl::make_vertex_array();
  const GLuint v = vao.id();
  for (GLuint a = 0; a < 5; ++a) {
    glEnableVertexArrayAttrib(v, a);
    glVertexArrayAttribBinding(v, a, 0);
  }
  glVertexArrayAttribFormat(v, 0, 3, GL_FLOAT, GL_FALSE, offsetof(scenarios::RoadVertex, position));
  glVertexArrayAttribFormat(v, 1, 3, GL_FLOAT, GL_FALSE, offsetof(scenarios::RoadVertex, normal));
  glVertexArrayAttribFormat(v, 2, 1, GL_FLOAT, GL_FALSE, offsetof(scenarios::RoadVertex, material));
  glVertexArrayAttribFormat(v, 3, 2, GL_FLOAT, GL_FALSE, offsetof(scenarios::RoadVertex, surface));
  glVertexArrayAttribFormat(v, 4, 2, GL_FLOAT, GL_FALSE, offsetof(scenarios::RoadVertex, tangent));
  return vao;
}

// The six faces of a body box, two triangles each, in the vehicle frame.
void append_box(std::vector<scenarios::RoadVertex>& out, const glm::dmat4& eye_from_vehicle) {
  const double x[2] = {kBodyRearM, kBodyFrontM}, y[2] = {-kBodyHalfWidthM, kBodyHalfWidthM}, z[2] = {kBodyBottomM, kBodyTopM};
  const glm::dmat3 rot(eye_from_vehicle);
  // Face: axis a (0 x, 1 y, 2 z) at side s (0 low, 1 high).
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) {
      glm::dvec3 n(0.0);
      n[a] = side ? 1.0 : -1.0;
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      glm::dvec3 corner[4];
      for (int k = 0; k < 4; ++k) {
        const int ib = (k == 1 || k == 2) ? 1 : 0, ic = k >= 2 ? 1 : 0;
        glm::dvec3 p;
        const double* ext[3] = {x, y, z};
        p[a] = ext[a][side];
        p[b] = ext[b][ib];
        p[c] = ext[c][ic];
        corner[k] = glm::dvec3(eye_from_vehicle * glm::dvec4(p, 1.0));
      }
      const glm::dvec3 nw = rot * n;
      for (int k : {0, 1, 2, 0, 2, 3}) {
        scenarios::RoadVertex v{};
        for (int i = 0; i < 3; ++i) {
          v.position[i] = static_cast<float>(corner[k][i]);
          v.normal[i] = static_cast<float>(nw[i]);
        }
        v.material = static_cast<float>(scenarios::kVehicle);
        out.push_back(v);
      }
    }
}

}  // namespace

// The outline band reads scenarios::RoadVertex as 11 floats (surface_btf.vert road_vertex).
static_assert(sizeof(scenarios::RoadVertex) == 11 * sizeof(float) && offsetof(scenarios::RoadVertex, position) == 0 &&
              offsetof(scenarios::RoadVertex, surface) == 7 * sizeof(float) && offsetof(scenarios::RoadVertex, tangent) == 9 * sizeof(float));

RoadPass::RoadPass() {
  vao_ = road_vertex_array();
  outline_vao_ = gl::make_vertex_array();
  traffic_vao_ = road_vertex_array();
  const std140::DrawBlock zero{};
  zero_draw_ubo_ = gl::make_buffer(sizeof zero, &zero, 0);
  GLint align = 256;
  glGetIntegerv(GL_UNIFORM_BUFFER_OFFSET_ALIGNMENT, &align);
  ubo_stride_ = static_cast<GLint>((sizeof(std140::DrawBlock) + align - 1) / align * align);
  GLint64 block = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &block);
  factor_bytes_ = std::min<uint64_t>(kMaxFactorBytes, static_cast<uint64_t>(std::max<GLint64>(block, 0)));
}

void RoadPass::set_mesh(const scenarios::RoadMesh& mesh) {
  std::vector<scenarios::RoadVertex> all;
  all.reserve(mesh.vertex_count());
  tiles_.clear();
  for (const scenarios::RoadTile& t : mesh.tiles) {
    if (t.vertices.empty()) continue;
    tiles_.push_back({t.origin_enu, t.bounds_min, t.bounds_max, t.start_s_m, static_cast<GLint>(all.size()), t.material_first});
    all.insert(all.end(), t.vertices.begin(), t.vertices.end());
  }
  vertex_count_ = all.size();
  vertices_ = all;
  outlines_.clear();
  vbo_ = gl::make_buffer(static_cast<GLsizeiptr>(std::max<size_t>(all.size(), 1) * sizeof(scenarios::RoadVertex)),
                         all.empty() ? nullptr : all.data(), 0);
  glVertexArrayVertexBuffer(vao_.id(), 0, vbo_.id(), 0, sizeof(scenarios::RoadVertex));
  staging_.assign(std::max<size_t>(tiles_.size(), 1) * static_cast<size_t>(ubo_stride_), 0);
  draw_ubo_ = gl::make_buffer(static_cast<GLsizeiptr>(staging_.size()), nullptr, GL_DYNAMIC_STORAGE_BIT);
}

Result<void> RoadPass::draw(const PassContext& ctx, const FrameInputs& in,
                            const std::array<const Material*, scenarios::kMaterialCount>& materials,
                            const std::array<double, scenarios::kMaterialCount>& tile_along, HdrTarget& target) {
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  const float far_depth = 0.0f;  // reversed-Z: 0 is infinitely far
  glClearNamedFramebufferfv(target.fbo.id(), GL_DEPTH, 0, &far_depth);
  // Per-tile translations and BTF phases, in double, for the tiles in view: one upload, then a
  // range each.
  const Camera& cam = in.camera;
  std::vector<std::pair<size_t, size_t>> draws;  // tile, slot
  for (size_t t = 0; t < tiles_.size(); ++t) {
    const glm::dvec3 eye_from_tile = tiles_[t].origin - cam.eye_world;
    if (outside_frustum(cam.clip_from_eye, eye_from_tile + tiles_[t].bmin, eye_from_tile + tiles_[t].bmax, cam.near_m)) continue;
    std140::DrawBlock b{};
    b.eye_from_tile = {{static_cast<float>(eye_from_tile.x), static_cast<float>(eye_from_tile.y), static_cast<float>(eye_from_tile.z), 0.0f}};
    for (int m = scenarios::kVerge; m <= scenarios::kMarking; ++m) {
      const double len = tile_along[static_cast<size_t>(m)];
      if (len > 0) {
        const double q = tiles_[t].start_s_m / len;
        b.tile_phase.v[m - scenarios::kVerge] = static_cast<float>(q - std::floor(q));
      }
    }
    std::memcpy(&staging_[draws.size() * static_cast<size_t>(ubo_stride_)], &b, sizeof b);
    draws.emplace_back(t, draws.size());
  }
  tiles_drawn_ = draws.size();
  if (draws.empty()) return {};
  glNamedBufferSubData(draw_ubo_.id(), 0, static_cast<GLsizeiptr>(draws.size() * static_cast<size_t>(ubo_stride_)), staging_.data());
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);  // reversed-Z: greater is nearer
  glDepthMask(GL_TRUE);
  glBindVertexArray(vao_.id());
  // One material at a time: its program and bindings, then its range of every tile in view.
  factors_for_.reset();
  for (int m = 0; m < scenarios::kMaterialCount; ++m) {
    const Material& material = *materials[static_cast<size_t>(m)];
    bool any = false;
    for (const auto& [t, slot] : draws) any = any || tiles_[t].material_first[m + 1] > tiles_[t].material_first[m];
    if (!any) continue;
    Variant v = ctx.variant;
    v.bits |= material.variant_bits().bits;
    v = filter_variant(v);
    material.bind();  // texture units and blocks: the factors' pass reads them too
    int factor_scale = 0;
    if (material.factor_scale() >= 1 && v.has(kBtfFactored)) {
      // The factors depend on the set, the view and the road's heading, not on the surface: the
      // materials of this variant that share this one's set (lanes and shoulders, say) share
      // one factors' pass, drawn for the first of them.
      if (factors_for_ && factors_for_->first == material.factor_source() && factors_for_->second == v.bits) {
        factor_scale = factors_scale_;
      } else {
        uint32_t mask = 0;
        for (int n = m; n < scenarios::kMaterialCount; ++n) {
          const Material& other = *materials[static_cast<size_t>(n)];
          Variant w = ctx.variant;
          w.bits |= other.variant_bits().bits;
          if (other.factor_source() == material.factor_source() && filter_variant(w).bits == v.bits) mask |= 1u << n;
        }
        auto f = draw_factors(ctx, in, material, v, draws, mask, target);
        if (!f) return f.error();
        factor_scale = factors_scale_ = *f;
        factors_for_ = std::pair{material.factor_source(), v.bits};
      }
    }
    auto prog = ctx.programs.get(material.shaders(), v);
    if (!prog) return prog.error();
    glUseProgram(*prog);
    if (factor_scale > 0) {  // surface_btf.frag factor_scale, factor_size
      glProgramUniform1i(*prog, 0, factor_scale);
      glProgramUniform2i(*prog, 1, factors_.width, factors_.height);
    }
    draw_tiles(draws, m);
  }
  return {};
}

void RoadPass::draw_tiles(const std::vector<std::pair<size_t, size_t>>& draws, int m) const {
  for (const auto& [t, slot] : draws) {
    const Tile& tile = tiles_[t];
    const GLsizei count = static_cast<GLsizei>(tile.material_first[m + 1] - tile.material_first[m]);
    if (count == 0) continue;
    glBindBufferRange(GL_UNIFORM_BUFFER, std140::DrawBlock::kBinding, draw_ubo_.id(),
                      static_cast<GLintptr>(slot * static_cast<size_t>(ubo_stride_)), sizeof(std140::DrawBlock));
    glDrawArrays(GL_TRIANGLES, tile.first + static_cast<GLint>(tile.material_first[m]), count);
  }
}

const ShaderSpec RoadPass::kFactorShaders = {{"btf.glsl", "btf_factor_sun.glsl", "surface_btf.vert"}, {"btf.glsl", "btf_factor.frag"}};
const ShaderSpec RoadPass::kLampFactorShaders = {{"btf.glsl", "btf_factor_lamp.glsl", "surface_btf.vert"},
                                                 {"btf.glsl", "btf_factor_lamp.glsl", "btf_factor.frag"}};
const ShaderSpec RoadPass::kFactorOutlineShaders = {{"btf.glsl", "btf_factor_sun.glsl", "btf_factor_outline.glsl", "surface_btf.vert"},
                                                    {"btf.glsl", "btf_factor.frag"}};
const ShaderSpec RoadPass::kLampFactorOutlineShaders = {{"btf.glsl", "btf_factor_lamp.glsl", "btf_factor_outline.glsl", "surface_btf.vert"},
                                                        {"btf.glsl", "btf_factor_lamp.glsl", "btf_factor.frag"}};

namespace {

using End = std::array<float, 3>;
End end_of(const scenarios::RoadVertex& v) { return {v.position[0], v.position[1], v.position[2]}; }

// Whether the edges a-b and b-c make one straight edge a-c along which the band's outputs stay
// affine: the same direction, the same heading, and b's surface coordinates where a-c puts them.
bool merges(const scenarios::RoadVertex& a, const scenarios::RoadVertex& b, const scenarios::RoadVertex& c) {
  const glm::dvec3 pa(a.position[0], a.position[1], a.position[2]), pb(b.position[0], b.position[1], b.position[2]),
      pc(c.position[0], c.position[1], c.position[2]);
  const glm::dvec3 ab = pb - pa, bc = pc - pb;
  const double lab = glm::length(ab), lbc = glm::length(bc);
  if (lab <= 0 || lbc <= 0 || glm::dot(ab, bc) <= 0 || glm::length(glm::cross(ab, bc)) > 1e-6 * lab * lbc) return false;
  for (int i = 0; i < 2; ++i)
    if (a.tangent[i] != c.tangent[i] || a.tangent[i] != b.tangent[i]) return false;
  const double t = lab / (lab + lbc);
  for (int i = 0; i < 2; ++i)
    if (std::abs(a.surface[i] + t * (c.surface[i] - a.surface[i]) - b.surface[i]) > 1e-4) return false;
  return true;
}

}  // namespace

const RoadPass::Outline& RoadPass::outline(uint32_t mask) {
  if (auto it = outlines_.find(mask); it != outlines_.end()) return it->second;
  // The edges of one triangle only among the materials' ranges of each tile (vertices are not
  // shared, so edges are matched by their ends' positions), 2 vertex indices an edge. Then the
  // runs of them that make one straight edge are merged: a straight road is cut across at every
  // dash and tile boundary, and the band's vertices cost as much as its texels.
  Outline o;
  std::vector<uint32_t> edges;
  for (const Tile& tile : tiles_) {
    const uint32_t first = static_cast<uint32_t>(edges.size() / 2);
    std::map<std::pair<End, End>, std::pair<int, std::array<uint32_t, 2>>> seen;
    for (int m = 0; m < scenarios::kMaterialCount; ++m) {
      if (!(mask >> m & 1u)) continue;
      for (uint32_t i = tile.material_first[m]; i + 2 < tile.material_first[m + 1]; i += 3)
        for (uint32_t k = 0; k < 3; ++k) {
          const uint32_t e0 = static_cast<uint32_t>(tile.first) + i + k, e1 = static_cast<uint32_t>(tile.first) + i + (k + 1) % 3;
          const End a = end_of(vertices_[e0]), c = end_of(vertices_[e1]);
          auto& slot = seen[a < c ? std::pair{a, c} : std::pair{c, a}];
          slot.first += 1;
          slot.second = {e0, e1};
        }
    }
    std::vector<std::array<uint32_t, 2>> outline;
    for (const auto& [key, use] : seen)
      if (use.first == 1) outline.push_back(use.second);
    std::map<End, std::vector<size_t>> at;  // the outline edges at each end
    for (size_t i = 0; i < outline.size(); ++i)
      for (uint32_t v : outline[i]) at[end_of(vertices_[v])].push_back(i);
    std::vector<bool> done(outline.size(), false);
    for (size_t i = 0; i < outline.size(); ++i) {
      if (done[i]) continue;
      done[i] = true;
      std::array<uint32_t, 2> run = outline[i];
      // Extend the run at its end `side` (0: backwards from its start, 1: forwards) while
      // exactly one other outline edge meets it there and the two merge.
      for (int side : {1, 0}) {
        for (;;) {
          const std::vector<size_t>& here = at[end_of(vertices_[run[side]])];
          if (here.size() != 2) break;
          const size_t j = here[0] == i || done[here[0]] ? here[1] : here[0];
          if (done[j]) break;
          const uint32_t shared = run[side];
          const End s_end = end_of(vertices_[shared]);
          const uint32_t far = end_of(vertices_[outline[j][0]]) == s_end ? outline[j][1] : outline[j][0];
          const uint32_t other = run[1 - side];
          const bool ok = side == 1 ? merges(vertices_[other], vertices_[shared], vertices_[far])
                                    : merges(vertices_[far], vertices_[shared], vertices_[other]);
          if (!ok) break;
          done[j] = true;
          run[side] = far;
        }
      }
      edges.insert(edges.end(), run.begin(), run.end());
    }
    o.per_tile.emplace_back(first, static_cast<uint32_t>(edges.size() / 2) - first);
  }
  o.edges = gl::make_buffer(static_cast<GLsizeiptr>(std::max<size_t>(edges.size(), 2) * sizeof(uint32_t)), edges.empty() ? nullptr : edges.data(), 0);
  // The band's quads as indexed triangles (0 1 2, 0 2 3 from 4 e) for the largest tile: each
  // corner is shaded once, not once a triangle.
  size_t most = 0;
  for (const auto& [first, count] : o.per_tile) most = std::max<size_t>(most, count);
  if (most > outline_quads_) {
    std::vector<uint32_t> quads;
    quads.reserve(6 * most);
    for (uint32_t e = 0; e < most; ++e)
      for (uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) quads.push_back(4 * e + k);
    outline_ibo_ = gl::make_buffer(static_cast<GLsizeiptr>(quads.size() * sizeof(uint32_t)), quads.data(), 0);
    glVertexArrayElementBuffer(outline_vao_.id(), outline_ibo_.id());
    outline_quads_ = most;
  }
  return outlines_.emplace(mask, std::move(o)).first->second;
}

void RoadPass::draw_tile_outline(const std::vector<std::pair<size_t, size_t>>& draws, const Outline& o) const {
  for (const auto& [t, slot] : draws) {
    const auto [first, count] = o.per_tile[t];
    if (count == 0) continue;
    glBindBufferRange(GL_UNIFORM_BUFFER, std140::DrawBlock::kBinding, draw_ubo_.id(),
                      static_cast<GLintptr>(slot * static_cast<size_t>(ubo_stride_)), sizeof(std140::DrawBlock));
    glDrawElementsBaseVertex(GL_TRIANGLES, 6 * static_cast<GLsizei>(count), GL_UNSIGNED_INT, nullptr, 4 * static_cast<GLint>(first));
  }
}

// The angular factors of a BTF_FACTORED material (btf.glsl): its triangles drawn at 1/scale of
// the target's resolution, once for each source and component group, each batch into its own
// 3 layers; then the layers copied into a buffer for the full-resolution draw (binding 4).
//
// At reduced resolution the triangles' outline is drawn again as a band that reaches 0.75
// texels beyond it (surface_btf.vert ROADLUX_FACTOR_OUTLINE). At 1/s a pixel's centre lies
// within 1/2 - 1/(2s) texels of its texel's centre along each axis, so within 0.71: where that
// centre is off the road, the band holds it. So every texel that a road pixel reads is one
// the pass wrote, and the road's draw reads it with no test (surface_btf.frag factored_dry);
// a strip thinner than a texel (a shoulder far off) as well. The band holds the outline's own
// values, at most 0.75 texels from the centre: 0.26 deg of view at 1/8 of 1280x1024, against
// samples 15 deg apart. (It replaced a search of the 4 neighbours per pixel, 4 to 5 ms of the
// 1280x1024 day frame, and the edges drawn through glPolygonMode(GL_LINE), 3 to 5 ms by day
// and 23 ms at night on llvmpipe's slow path for unfilled primitives; docs/benchmarks.md.)
//
// The layers are bounded (kMaxFactorBytes, and the largest storage buffer the GL reads: they
// are copied into one): a frame that would need more (many lamps, 16 components, a large
// frame) forms its factors at a coarser resolution, which it returns.
Result<int> RoadPass::draw_factors(const PassContext& ctx, const FrameInputs& in, const Material& material, Variant v,
                                    const std::vector<std::pair<size_t, size_t>>& draws, uint32_t mask, const HdrTarget& target) {
  const int groups = material.factor_groups();
  const int sources = 1 + (v.has(kHeadlamps) ? static_cast<int>(std::min(in.lamps.size(), kMaxLitLamps)) : 0);
  const int layers = sources * 3 * groups;
  int scale = material.factor_scale();
  auto bytes = [&](int s) {
    return uint64_t((target.width + s - 1) / s) * uint64_t((target.height + s - 1) / s) * 16u * static_cast<uint64_t>(layers);
  };
  while (bytes(scale) > factor_bytes_ && scale < 64) scale *= 2;
  const int w = (target.width + scale - 1) / scale, h = (target.height + scale - 1) / scale;
  FactorTarget& f = factors_;
  if (f.width != w || f.height != h || f.layers < layers) {
    f = FactorTarget{};
    f.width = w, f.height = h, f.layers = layers;
    GLuint id = 0;
    glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &id);
    glTextureStorage3D(id, 1, GL_RGBA32F, w, h, layers);
    f.color = gl::Texture(id);
    glCreateTextures(GL_TEXTURE_2D, 1, &id);
    glTextureStorage2D(id, 1, GL_DEPTH_COMPONENT32F, w, h);
    f.depth = gl::Texture(id);
    for (GLuint t : {f.color.id(), f.depth.id()}) {
      glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    }
    f.fbo = gl::make_framebuffer();
    glNamedFramebufferTexture(f.fbo.id(), GL_DEPTH_ATTACHMENT, f.depth.id(), 0);
    const GLenum bufs[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glNamedFramebufferDrawBuffers(f.fbo.id(), 3, bufs);
  }
  auto sun_prog = ctx.programs.get(kFactorShaders, v);
  if (!sun_prog) return sun_prog.error();
  auto lamp_prog = sources > 1 ? ctx.programs.get(kLampFactorShaders, v) : sun_prog;
  if (!lamp_prog) return lamp_prog.error();
  auto sun_outline = ctx.programs.get(kFactorOutlineShaders, v);
  if (!sun_outline) return sun_outline.error();
  auto lamp_outline = sources > 1 ? ctx.programs.get(kLampFactorOutlineShaders, v) : sun_outline;
  if (!lamp_outline) return lamp_outline.error();
  const Outline& band = outline(mask);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, vbo_.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, band.edges.id());
  glBindFramebuffer(GL_FRAMEBUFFER, f.fbo.id());
  glViewport(0, 0, w, h);
  const float far_depth = 0.0f;
  for (int s = 0; s < sources; ++s)
    for (int g = 0; g < groups; ++g) {
      const GLuint prog = s == 0 ? *sun_prog : *lamp_prog;
      glUseProgram(prog);
      for (GLenum j = 0; j < 3; ++j)
        glNamedFramebufferTextureLayer(f.fbo.id(), GL_COLOR_ATTACHMENT0 + j, f.color.id(), 0, 3 * (groups * s + g) + static_cast<GLint>(j));
      // Every batch attaches layers of the same texture: checked once a frame, on the first.
      if (s == 0 && g == 0 && glCheckNamedFramebufferStatus(f.fbo.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        return make_error(fmt::format("the BTF factors' framebuffer ({}x{}, {} layers) is incomplete", w, h, layers));
      glClearNamedFramebufferfv(f.fbo.id(), GL_DEPTH, 0, &far_depth);
      glProgramUniform4i(prog, 0, s - 1, g, 0, 0);
      glDepthFunc(GL_GREATER);
      for (int m = 0; m < scenarios::kMaterialCount; ++m)
        if (mask >> m & 1u) draw_tiles(draws, m);
      if (scale > 1) {
        // The outline band: no vertex attributes, it pulls the road's vertices.
        const GLuint outline = s == 0 ? *sun_outline : *lamp_outline;
        glUseProgram(outline);
        glProgramUniform4i(outline, 0, s - 1, g, 0, 0);
        glProgramUniform2f(outline, 1, static_cast<float>(w), static_cast<float>(h));
        glBindVertexArray(outline_vao_.id());
        draw_tile_outline(draws, band);
        glBindVertexArray(vao_.id());
      }
    }
  // The layers into the buffer the road's draw reads (surface_btf.frag btf0_factors): a copy in
  // GPU memory, ordered after the draws above like any GL command.
  const uint64_t copy = bytes(scale);
  if (f.copy_bytes < copy) {
    f.copy = gl::make_buffer(static_cast<GLsizeiptr>(copy), nullptr, 0);
    f.copy_bytes = copy;
  }
  glBindBuffer(GL_PIXEL_PACK_BUFFER, f.copy.id());
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glGetTextureSubImage(f.color.id(), 0, 0, 0, 0, w, h, layers, GL_RGBA, GL_FLOAT, static_cast<GLsizei>(copy), nullptr);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  glBindBufferRange(GL_SHADER_STORAGE_BUFFER, 4, f.copy.id(), 0, static_cast<GLsizeiptr>(copy));
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  glViewport(0, 0, target.width, target.height);
  return scale;
}

Result<void> RoadPass::draw_traffic(const PassContext& ctx, const FrameInputs& in, const Material& material, HdrTarget& target) {
  if (in.traffic.empty()) return {};
  Variant v = ctx.variant;
  v.bits |= material.variant_bits().bits;
  auto prog = ctx.programs.get(material.shaders(), v);
  if (!prog) return prog.error();
  std::vector<scenarios::RoadVertex> verts;
  verts.reserve(in.traffic.size() * 36);
  glm::dmat4 eye_from_world(1.0);
  eye_from_world[3] = glm::dvec4(-in.camera.eye_world, 1.0);  // eye-relative, world axes
  for (const TrafficBody& b : in.traffic) append_box(verts, eye_from_world * b.world_from_vehicle);
  const size_t bytes = verts.size() * sizeof(scenarios::RoadVertex);
  if (bytes > traffic_capacity_) {
    traffic_capacity_ = std::max(bytes, traffic_capacity_ * 2);
    traffic_vbo_ = gl::make_buffer(static_cast<GLsizeiptr>(traffic_capacity_), nullptr, GL_DYNAMIC_STORAGE_BIT);
    glVertexArrayVertexBuffer(traffic_vao_.id(), 0, traffic_vbo_.id(), 0, sizeof(scenarios::RoadVertex));
  }
  glNamedBufferSubData(traffic_vbo_.id(), 0, static_cast<GLsizeiptr>(bytes), verts.data());
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
  glDepthMask(GL_TRUE);
  glUseProgram(*prog);
  material.bind();
  glBindBufferBase(GL_UNIFORM_BUFFER, std140::DrawBlock::kBinding, zero_draw_ubo_.id());
  glBindVertexArray(traffic_vao_.id());
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(verts.size()));
  return {};
}

}  // namespace roadlux::visual_server
