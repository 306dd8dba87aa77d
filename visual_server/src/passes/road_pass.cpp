#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>

#include <fmt/format.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>

#include "../uniform_blocks.hpp"
#include "passes.hpp"

namespace roadlux::visual_server {

// Outside when the box's 8 corners all lie beyond one clip plane of the reversed-Z infinite
// frustum (left, right, bottom, top, or behind the near plane), or when its screen rectangle
// (box_ndc_rect) misses the frame; else that rectangle in the pixels of a width x height target,
// clipped to the screen, when every corner is in front of the near plane (the rectangle holds
// the box's image), or unbounded when the box crosses the near plane.
TileView view_of_box(const glm::dmat4& clip_from_eye, const glm::dvec3& lo, const glm::dvec3& hi, double near_m, int width,
                     int height) {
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
  TileView v;
  for (int k : out)
    if (k == 8) v.outside = true;
  if (v.outside || out[4] > 0) return v;
  glm::dvec2 ndc_lo, ndc_hi;
  if (!box_ndc_rect(clip_from_eye, lo, hi, near_m, ndc_lo, ndc_hi)) {
    v.outside = true;
    return v;
  }
  // Clipped to the screen: only what lies in it can cover a pixel.
  const glm::dvec2 size(width, height);
  v.lo_px = (glm::max(ndc_lo, glm::dvec2(-1.0)) + 1.0) * 0.5 * size;
  v.hi_px = (glm::min(ndc_hi, glm::dvec2(1.0)) + 1.0) * 0.5 * size;
  return v;
}

namespace {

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
  std140::DrawBlock zero{};
  zero.eye_from_tile.v[3] = 1.0f;  // the traffic bodies: every lamp (surface.frag, lamps.glsl every_lamp)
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
  covers_.clear();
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
  tiles_subpixel_ = 0;
  for (size_t t = 0; t < tiles_.size(); ++t) {
    const glm::dvec3 eye_from_tile = tiles_[t].origin - cam.eye_world;
    const TileView view = view_of_box(cam.clip_from_eye, eye_from_tile + tiles_[t].bmin, eye_from_tile + tiles_[t].bmax, cam.near_m,
                                      target.width, target.height);
    if (view.outside) continue;
    if (std::max(view.width_px(), view.height_px()) < subpixel_cull_px_) {
      ++tiles_subpixel_;
      continue;
    }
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
  // The materials in view, their variants, and the factored sets among them. The factors depend
  // on the set, the view and the road's heading, not on the surface: the materials of one
  // variant that share a set (lanes and shoulders, say) share one factors' pass. Every set's
  // pass is drawn before any material, into its own layers of one target copied once into one
  // buffer: on llvmpipe the copy waits for what was drawn before it, and a set's pass between
  // two materials' draws (the lanes', then the markings') cost the frame more than it drew.
  std::array<bool, scenarios::kMaterialCount> present{};
  std::array<Variant, scenarios::kMaterialCount> variant{};
  std::array<std::array<int, 2>, scenarios::kMaterialCount> set_of{};  // by material and set (dry, wet)
  for (auto& s : set_of) s.fill(-1);
  std::vector<FactorSet> sets;
  for (int m = 0; m < scenarios::kMaterialCount; ++m) {
    const Material& material = *materials[static_cast<size_t>(m)];
    for (const auto& [t, slot] : draws) present[m] = present[m] || tiles_[t].material_first[m + 1] > tiles_[t].material_first[m];
    if (!present[m]) continue;
    Variant v = ctx.variant;
    v.bits |= material.variant_bits().bits;
    variant[m] = v = filter_variant(v);
    if (material.factor_scale() < 1 || !(v.has(kBtfFactored) || v.has(kBtfWetFactored))) continue;
    for (int which : material.factored_sets()) {
      const Variant bv = factor_variant(v, which);
      int& at = set_of[static_cast<size_t>(m)][static_cast<size_t>(which)];
      for (size_t k = 0; k < sets.size() && at < 0; ++k)
        if (sets[k].material->factor_source(sets[k].which) == material.factor_source(which) && sets[k].variant.bits == bv.bits)
          at = static_cast<int>(k);
      if (at < 0) {
        at = static_cast<int>(sets.size());
        sets.push_back({&material, which, bv, 0u, 0, 0, -1});
      }
      sets[static_cast<size_t>(at)].mask |= 1u << m;
    }
  }
  int factor_scale = 0;
  if (!sets.empty()) {
    auto f = draw_factors(ctx, in, sets, draws, target);
    if (!f) return f.error();
    factor_scale = *f;
  }
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);  // reversed-Z: greater is nearer
  glDepthMask(GL_TRUE);
  glBindVertexArray(vao_.id());
  // One material at a time: its program and bindings, then its range of every tile in view.
  for (int m = 0; m < scenarios::kMaterialCount; ++m) {
    if (!present[m]) continue;
    const Material& material = *materials[static_cast<size_t>(m)];
    material.bind();
    auto prog = ctx.programs.get(material.shaders(), variant[m]);
    if (!prog) return prog.error();
    glUseProgram(*prog);
    const auto& mine = set_of[static_cast<size_t>(m)];
    if (mine[0] >= 0 || mine[1] >= 0) {  // surface_btf.frag factor_scale, factor_size, factor_base, factor_base_wet
      glProgramUniform1i(*prog, 0, factor_scale);
      glProgramUniform2i(*prog, 1, factors_.width, factors_.height);
      for (int which = 0; which < 2; ++which)
        if (mine[static_cast<size_t>(which)] >= 0)
          glProgramUniform1i(*prog, 2 + which, sets[static_cast<size_t>(mine[static_cast<size_t>(which)])].base_layer);
      if (mine[1] >= 0) glProgramUniform1i(*prog, 4, sets[static_cast<size_t>(mine[1])].water_layer);
    }
    draw_tiles(draws, m);
  }
  return {};
}

Variant RoadPass::factor_variant(Variant v, int which) {
  if (which == 0) return v;
  v.bits &= ~uint32_t(kBtfBlend | kBtfPca | kBtfRaw | kBtfFactored);
  return filter_variant(v);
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
const ShaderSpec RoadPass::kPairFactorShaders = {{"btf.glsl", "btf_factor_sun.glsl", "surface_btf.vert"},
                                                 {"btf.glsl", "btf_factor_pair.glsl", "btf_factor.frag"}};
const ShaderSpec RoadPass::kPairLampFactorShaders = {{"btf.glsl", "btf_factor_lamp.glsl", "surface_btf.vert"},
                                                     {"btf.glsl", "btf_factor_lamp.glsl", "btf_factor_pair.glsl", "btf_factor.frag"}};
const ShaderSpec RoadPass::kPairFactorOutlineShaders = {{"btf.glsl", "btf_factor_sun.glsl", "btf_factor_outline.glsl", "surface_btf.vert"},
                                                        {"btf.glsl", "btf_factor_pair.glsl", "btf_factor.frag"}};
const ShaderSpec RoadPass::kPairLampFactorOutlineShaders = {{"btf.glsl", "btf_factor_lamp.glsl", "btf_factor_outline.glsl", "surface_btf.vert"},
                                                            {"btf.glsl", "btf_factor_lamp.glsl", "btf_factor_pair.glsl", "btf_factor.frag"}};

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

const RoadPass::Cover& RoadPass::cover(uint32_t mask) {
  if (auto it = covers_.find(mask); it != covers_.end()) return it->second;
  Cover c;
  std::vector<scenarios::RoadVertex> verts;
  std::vector<uint32_t> edges;
  for (const Tile& tile : tiles_) {
    // The cover's quads. The mesh is cut across at every sample (build_road_mesh), so each
    // masked triangle spans one interval [s0, s1] of arc length and one band of lateral offsets.
    // Per interval, the bands are merged into runs across gaps narrower than kFillM (the lane
    // lines in the lanes: their texels cost less than the edges around them would), and each
    // run is one quad from its masked vertices of least lateral offset to those of greatest,
    // at both ends. The markings' lines, 3.5 m apart, stay apart.
    constexpr float kFillM = 1.0f;
    struct Interval {
      std::vector<const scenarios::RoadVertex*> vertices;
      std::vector<std::pair<float, float>> bands;  // lateral offsets, m
    };
    std::map<std::pair<float, float>, Interval> spans;
    for (int m = 0; m < scenarios::kMaterialCount; ++m) {
      if (!(mask >> m & 1u)) continue;
      for (uint32_t i = tile.material_first[m]; i + 2 < tile.material_first[m + 1]; i += 3) {
        const scenarios::RoadVertex* t = &vertices_[static_cast<size_t>(tile.first) + i];
        const float s0 = std::min({t[0].surface[0], t[1].surface[0], t[2].surface[0]});
        const float s1 = std::max({t[0].surface[0], t[1].surface[0], t[2].surface[0]});
        if (!(s1 > s0)) continue;  // no area along the road
        Interval& span = spans[{s0, s1}];
        span.bands.emplace_back(std::min({t[0].surface[1], t[1].surface[1], t[2].surface[1]}),
                                std::max({t[0].surface[1], t[1].surface[1], t[2].surface[1]}));
        for (int k = 0; k < 3; ++k) span.vertices.push_back(&t[k]);
      }
    }
    const size_t first = verts.size();
    for (auto& [key, span] : spans) {
      std::sort(span.bands.begin(), span.bands.end());
      std::vector<std::pair<float, float>> runs;
      for (const auto& b : span.bands) {
        if (!runs.empty() && b.first - runs.back().second <= kFillM) runs.back().second = std::max(runs.back().second, b.second);
        else runs.push_back(b);
      }
      for (const auto& [lo, hi] : runs) {
        const scenarios::RoadVertex *least[2] = {nullptr, nullptr}, *most[2] = {nullptr, nullptr};
        for (const scenarios::RoadVertex* v : span.vertices) {
          if (v->surface[1] < lo || v->surface[1] > hi) continue;
          const int end = v->surface[0] == key.first ? 0 : 1;
          if (!least[end] || v->surface[1] < least[end]->surface[1]) least[end] = v;
          if (!most[end] || v->surface[1] > most[end]->surface[1]) most[end] = v;
        }
        if (!least[0] || !least[1] || !most[0] || !most[1]) continue;
        // As build_road_mesh winds a band: counter-clockwise seen from above.
        for (const scenarios::RoadVertex* v : {least[0], least[1], most[1], least[0], most[1], most[0]}) verts.push_back(*v);
      }
    }
    c.triangles.emplace_back(static_cast<GLint>(first), static_cast<GLsizei>(verts.size() - first));

    // The outline: the cover's edges that only one of its triangles has (its quads share their
    // ends' positions exactly: the mesh computed them once). Then the runs of them that make
    // one straight edge are merged: a straight road is cut across at every dash and at tile
    // boundaries, and the band's vertices cost as much as its texels.
    const uint32_t first_edge = static_cast<uint32_t>(edges.size() / 2);
    std::map<std::pair<End, End>, std::pair<int, std::array<uint32_t, 2>>> seen;
    for (uint32_t i = static_cast<uint32_t>(first); i + 2 < verts.size(); i += 3)
      for (uint32_t k = 0; k < 3; ++k) {
        const uint32_t e0 = i + k, e1 = i + (k + 1) % 3;
        const End a = end_of(verts[e0]), b = end_of(verts[e1]);
        auto& slot = seen[a < b ? std::pair{a, b} : std::pair{b, a}];
        slot.first += 1;
        slot.second = {e0, e1};
      }
    std::vector<std::array<uint32_t, 2>> outline;
    for (const auto& [key, use] : seen)
      if (use.first == 1) outline.push_back(use.second);
    std::map<End, std::vector<size_t>> at;  // the outline edges at each end
    for (size_t i = 0; i < outline.size(); ++i)
      for (uint32_t v : outline[i]) at[end_of(verts[v])].push_back(i);
    std::vector<bool> done(outline.size(), false);
    for (size_t i = 0; i < outline.size(); ++i) {
      if (done[i]) continue;
      done[i] = true;
      std::array<uint32_t, 2> run = outline[i];
      // Extend the run at its end `side` (0: backwards from its start, 1: forwards) while
      // exactly one other outline edge meets it there and the two merge.
      for (int side : {1, 0}) {
        for (;;) {
          const std::vector<size_t>& here = at[end_of(verts[run[side]])];
          if (here.size() != 2) break;
          const size_t j = here[0] == i || done[here[0]] ? here[1] : here[0];
          if (done[j]) break;
          const uint32_t shared = run[side];
          const End s_end = end_of(verts[shared]);
          const uint32_t far = end_of(verts[outline[j][0]]) == s_end ? outline[j][1] : outline[j][0];
          const uint32_t other = run[1 - side];
          const bool ok = side == 1 ? merges(verts[other], verts[shared], verts[far]) : merges(verts[far], verts[shared], verts[other]);
          if (!ok) break;
          done[j] = true;
          run[side] = far;
        }
      }
      edges.insert(edges.end(), run.begin(), run.end());
    }
    c.per_tile.emplace_back(first_edge, static_cast<uint32_t>(edges.size() / 2) - first_edge);
  }
  c.vbo = gl::make_buffer(static_cast<GLsizeiptr>(std::max<size_t>(verts.size(), 1) * sizeof(scenarios::RoadVertex)),
                          verts.empty() ? nullptr : verts.data(), 0);
  c.vao = road_vertex_array();
  glVertexArrayVertexBuffer(c.vao.id(), 0, c.vbo.id(), 0, sizeof(scenarios::RoadVertex));
  c.edges = gl::make_buffer(static_cast<GLsizeiptr>(std::max<size_t>(edges.size(), 2) * sizeof(uint32_t)), edges.empty() ? nullptr : edges.data(), 0);
  // The band's quads as indexed triangles (0 1 2, 0 2 3 from 4 e) for the largest tile: each
  // corner is shaded once, not once a triangle.
  size_t most = 0;
  for (const auto& [first, count] : c.per_tile) most = std::max<size_t>(most, count);
  if (most > outline_quads_) {
    std::vector<uint32_t> quads;
    quads.reserve(6 * most);
    for (uint32_t e = 0; e < most; ++e)
      for (uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) quads.push_back(4 * e + k);
    outline_ibo_ = gl::make_buffer(static_cast<GLsizeiptr>(quads.size() * sizeof(uint32_t)), quads.data(), 0);
    glVertexArrayElementBuffer(outline_vao_.id(), outline_ibo_.id());
    outline_quads_ = most;
  }
  return covers_.emplace(mask, std::move(c)).first->second;
}

void RoadPass::draw_tile_outline(const std::vector<std::pair<size_t, size_t>>& draws, const Cover& c) const {
  for (const auto& [t, slot] : draws) {
    const auto [first, count] = c.per_tile[t];
    if (count == 0) continue;
    glBindBufferRange(GL_UNIFORM_BUFFER, std140::DrawBlock::kBinding, draw_ubo_.id(),
                      static_cast<GLintptr>(slot * static_cast<size_t>(ubo_stride_)), sizeof(std140::DrawBlock));
    glDrawElementsBaseVertex(GL_TRIANGLES, 6 * static_cast<GLsizei>(count), GL_UNSIGNED_INT, nullptr, 4 * static_cast<GLint>(first));
  }
}

// The angular factors of every BTF_FACTORED set in view (btf.glsl): the cover of all their
// materials' triangles (cover(): one quad a sample interval and lateral run; on the shipped
// road 2 028 vertices and 431 outline edges against the 14 196 vertices of those materials'
// triangles) drawn at 1/scale of the target's resolution, once for each set, source and
// component group, each batch into its own 3 layers; then all the layers copied into one
// buffer for the full-resolution draws (binding 4), which read their set's from its base layer.
//
// At reduced resolution the cover's outline is drawn again as a band that reaches 0.75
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
Result<int> RoadPass::draw_factors(const PassContext& ctx, const FrameInputs& in, std::vector<FactorSet>& sets,
                                    const std::vector<std::pair<size_t, size_t>>& draws, const HdrTarget& target) {
  // Each set's layers: sources x 3 x groups, from its base layer. The sources are the sun with
  // the sky and the lamps the Lamps block holds (LampLights::upload_frame: at most kMaxLitLamps),
  // as surface_btf.frag counts them.
  int layers = 0, scale = 1;
  for (FactorSet& set : sets) {
    set.sources = 1 + (set.variant.has(kHeadlamps) ? static_cast<int>(std::min(in.lamps.size(), kMaxLitLamps)) : 0);
    set.base_layer = layers;
    layers += set.sources * 3 * set.material->factor_groups(set.which);
    set.water_layer = -1;
    if (set.which == 1) set.water_layer = layers, layers += 2;
    scale = std::max(scale, set.material->factor_scale());
  }
  // The setting is the divisor at the driver's pixel of a 1280 x 1024 frame at 45 deg
  // (0.044 deg): a coarser pixel gets a smaller divisor, so that a factors' texel never spans
  // more than kMaxFactorTexelRad of view (at 640 x 360 the wet asphalt's glints drew 8-pixel
  // blocks under the low beams at 1/8; a parallel view has one direction, and no bound).
  if (!in.camera.orthographic && in.camera.pixel_angle_rad > 0)
    scale = std::clamp(static_cast<int>(std::floor(kMaxFactorTexelRad / in.camera.pixel_angle_rad + 1e-6)), 1, scale);
  auto bytes = [&](int s) {
    return uint64_t((target.width + s - 1) / s) * uint64_t((target.height + s - 1) / s) * 16u * static_cast<uint64_t>(layers);
  };
  // Coarser until the layers fit, down to one texel, so no frame size allocates past the bound
  // (the shipped scene at 16384 x 16384 with 16 lamps needs 1/128). The layers are bounded too:
  // at most 8 sets (4 road surfaces, dry and wet) x 17 sources x 12 layers and 8 water layers,
  // 1 640, within the 2 048 every GL 4.5 allows (26 KB at one texel).
  static_assert(2 * 4 * (1 + int(kMaxLitLamps)) * 3 * ((kMaxBtfPcaComponents + 3) / 4) + 4 * 2 <= 2048,
                "the factors' layers of 4 surfaces' dry and wet sets fit the layers every GL 4.5 allows");
  while (bytes(scale) > factor_bytes_ && (scale < target.width || scale < target.height)) scale *= 2;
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
  glBindFramebuffer(GL_FRAMEBUFFER, f.fbo.id());
  glViewport(0, 0, w, h);
  glEnable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_GREATER);
  const float far_depth = 0.0f;
  // One cover for every set: that of all their materials (the lanes, shoulders and markings of
  // the shipped road: one run an interval), so a set of thin strips (the markings: 2.5 times
  // the lanes' outline edges, dashes' ends included) costs no band of its own: the band's
  // vertices cost more than the texels between the strips (3 ms of the 1280x1024 day frame).
  uint32_t all = 0;
  for (const FactorSet& set : sets) all |= set.mask;
  const Cover& band = cover(all);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, band.vbo.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, band.edges.id());
  // The batches: two sets of the same directions, group count and sources at once (the pair
  // programs, 6 layers: one batch's vertices and interpolation weights serve both; the first
  // set's variant says which tables they are read from), else one. Two is the most: a set
  // takes 3 draw buffers, and GL 4.5 promises 8.
  constexpr uint32_t kSetBits = kBtfWet | kBtfBlend | kBtfPca | kBtfRaw | kBtfFactored | kBtfWetFactored;
  std::vector<std::pair<size_t, int>> batches;  // set, its partner or -1
  std::vector<bool> taken(sets.size(), false);
  for (size_t i = 0; i < sets.size(); ++i) {
    if (taken[i]) continue;
    taken[i] = true;
    int partner = -1;
    // A wet set's water layers come from its batch's sun program as the first set's (ROADLUX_FACTOR_SET
    // 1): a wet set goes first, and two wet sets never share a batch.
    for (size_t j = i + 1; j < sets.size() && partner < 0; ++j)
      if (!taken[j] && ((sets[j].variant.bits ^ sets[i].variant.bits) & ~kSetBits) == 0 && (sets[i].which == 0 || sets[j].which == 0) &&
          sets[j].material->factor_groups(sets[j].which) == sets[i].material->factor_groups(sets[i].which) &&
          sets[i].material->same_factor_directions(sets[i].which, *sets[j].material, sets[j].which))
        partner = static_cast<int>(j), taken[j] = true;
    if (partner >= 0 && sets[static_cast<size_t>(partner)].which == 1)
      batches.emplace_back(static_cast<size_t>(partner), static_cast<int>(i));
    else
      batches.emplace_back(i, partner);
  }
  bool checked = false;
  for (const auto& [first, partner] : batches) {
    const FactorSet& set = sets[first];
    const FactorSet* pair = partner >= 0 ? &sets[static_cast<size_t>(partner)] : nullptr;
    const Material& material = *set.material;
    const Variant v = set.variant;
    const int groups = material.factor_groups(set.which), sources = set.sources;
    material.bind();  // its basis, sky table and candidate maps
    if (pair) {  // btf_factor_pair.glsl: the second set's basis and sky table
      const std::array<GLuint, 2> tables = pair->material->factor_tables(pair->which);
      glBindTextureUnit(28, tables[0]);
      glBindTextureUnit(29, tables[1]);
    }
    auto sun_prog = ctx.programs.get(pair ? kPairFactorShaders : kFactorShaders, v);
    if (!sun_prog) return sun_prog.error();
    auto lamp_prog = sources > 1 ? ctx.programs.get(pair ? kPairLampFactorShaders : kLampFactorShaders, v) : sun_prog;
    if (!lamp_prog) return lamp_prog.error();
    auto sun_outline = ctx.programs.get(pair ? kPairFactorOutlineShaders : kFactorOutlineShaders, v);
    if (!sun_outline) return sun_outline.error();
    auto lamp_outline = sources > 1 ? ctx.programs.get(pair ? kPairLampFactorOutlineShaders : kLampFactorOutlineShaders, v) : sun_outline;
    if (!lamp_outline) return lamp_outline.error();
    const GLenum bufs[8] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2, GL_COLOR_ATTACHMENT3,
                            GL_COLOR_ATTACHMENT4, GL_COLOR_ATTACHMENT5, GL_COLOR_ATTACHMENT6, GL_COLOR_ATTACHMENT7};
    const GLint outputs = pair ? 6 : 3;
    for (int s = 0; s < sources; ++s)
      for (int g = 0; g < groups; ++g) {
        const GLuint prog = s == 0 ? *sun_prog : *lamp_prog;
        glUseProgram(prog);
        for (GLint j = 0; j < outputs; ++j) {
          const FactorSet& into = j < 3 ? set : *pair;
          glNamedFramebufferTextureLayer(f.fbo.id(), GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(j), f.color.id(), 0,
                                         into.base_layer + 3 * (groups * s + g) + j % 3);
        }
        // The sun's first batch of a wet set also writes its 2 water layers (the same in every
        // group's: the later groups leave them unattached).
        const bool water = s == 0 && g == 0 && set.water_layer >= 0;
        for (GLint j = 0; water && j < 2; ++j)
          glNamedFramebufferTextureLayer(f.fbo.id(), GL_COLOR_ATTACHMENT0 + static_cast<GLenum>(outputs + j), f.color.id(), 0, set.water_layer + j);
        glNamedFramebufferDrawBuffers(f.fbo.id(), outputs + (water ? 2 : 0), bufs);
        // Every batch attaches layers of the same texture: checked once a frame, on the first.
        if (!checked && glCheckNamedFramebufferStatus(f.fbo.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
          return make_error(fmt::format("the BTF factors' framebuffer ({}x{}, {} layers) is incomplete", w, h, layers));
        checked = true;
        glClearNamedFramebufferfv(f.fbo.id(), GL_DEPTH, 0, &far_depth);
        glProgramUniform4i(prog, 0, s - 1, g, 0, 0);
        glBindVertexArray(band.vao.id());
        for (const auto& [t, slot] : draws) {
          const auto [tri_first, count] = band.triangles[t];
          if (count == 0) continue;
          glBindBufferRange(GL_UNIFORM_BUFFER, std140::DrawBlock::kBinding, draw_ubo_.id(),
                            static_cast<GLintptr>(slot * static_cast<size_t>(ubo_stride_)), sizeof(std140::DrawBlock));
          glDrawArrays(GL_TRIANGLES, tri_first, count);
        }
        if (scale > 1) {
          // The outline band: no vertex attributes, it pulls the cover's vertices.
          const GLuint outline = s == 0 ? *sun_outline : *lamp_outline;
          glUseProgram(outline);
          glProgramUniform4i(outline, 0, s - 1, g, 0, 0);
          glProgramUniform2f(outline, 1, static_cast<float>(w), static_cast<float>(h));
          glBindVertexArray(outline_vao_.id());
          draw_tile_outline(draws, band);
        }
      }
  }
  glBindVertexArray(vao_.id());  // the road's own draws follow
  // The layers into the buffer the road's draws read (surface_btf.frag btf_factors): a copy in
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
