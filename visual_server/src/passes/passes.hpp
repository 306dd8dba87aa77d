#pragma once
// The render passes, one class each, in pipeline order: road (with its Material), sky (sky and
// the ground plane where the road left the depth buffer empty), tone map. Each reads the
// textures of the one before and writes its own; none decides what runs: the Renderer picks
// the passes and the variant. Fog is not a pass of its own: it is folded into road and sky
// under the FOG variant (fog.glsl says why, with the measurement). Lights (headlamps) and
// glare join this list with the night-lighting work, between sky and tone map.

#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "../gl_objects.hpp"
#include "../program_cache.hpp"
#include "../uniform_blocks.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/visual_server/btf_surface.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/lamp_tiles.hpp"
#include "roadlux/visual_server/vehicle_lamps.hpp"

namespace roadlux::visual_server {

// The HDR target every pass draws into: RGBA32F colour in cd/m2 (the sun's disc, ~2e9 cd/m2,
// is beyond half float's 65504) and a 32-bit float reversed-Z depth.
struct HdrTarget {
  int width = 0, height = 0;
  gl::Texture color, depth;
  gl::Framebuffer fbo;
  static Result<HdrTarget> create(int width, int height);
};

// What every pass gets: the program cache, the frame's uniform block (bound at binding 0),
// a vertex array with no attributes for full-screen triangles, and the frame's variant.
struct PassContext {
  ProgramCache& programs;
  GLuint empty_vao;
  Variant variant;
};

// A road material: the shaders that shade a road fragment and what they need bound.
class Material {
 public:
  virtual ~Material() = default;
  virtual const char* name() const = 0;
  virtual const ShaderSpec& shaders() const = 0;
  virtual Variant variant_bits() const = 0;  // bits the material adds (BTF, BTF_WET, ...)
  virtual void bind() const = 0;
  // BTF_FACTORED, BTF_WET_FACTORED: the resolution divisor of its angular factors' pass (0 or
  // 1: no such pass), and the sets the frame draws factored (0 dry, 1 wet).
  virtual int factor_scale() const { return 0; }
  virtual std::vector<int> factored_sets() const { return {}; }
  // Set `which`'s component groups (of 4), and what its factors are formed from (null: no
  // factors): materials with the same source and variant share one factors' pass.
  virtual int factor_groups(int /*which*/) const { return 0; }
  virtual const void* factor_source(int /*which*/) const { return nullptr; }
  // The set's basis and sky table (btf.glsl's layout), for a factors' batch that forms two sets
  // at once (btf_factor_pair.glsl binds the second's at units 28 and 29).
  virtual std::array<GLuint, 2> factor_tables(int /*which*/) const { return {0u, 0u}; }
  // Whether this set and other's set sample the same directions, so that one batch's
  // interpolation weights serve both.
  virtual bool same_factor_directions(int /*which*/, const Material& /*other*/, int /*other_which*/) const { return false; }
};

// The Phong baseline: Lambert + normalised Blinn-Phong per scene material slot.
class PhongMaterial final : public Material {
 public:
  PhongMaterial();
  void set_scene(const scenarios::SceneDescription& scene);
  const char* name() const override { return "phong"; }
  const ShaderSpec& shaders() const override { return spec_; }
  Variant variant_bits() const override { return {}; }
  void bind() const override;

 private:
  ShaderSpec spec_;
  gl::Buffer ubo_;
};

// One compressed BTF's textures on the GPU (a BtfMaterial's dry or wet set). Surfaces that name
// the same file in the same role share one (BtfGpuCache, per scene).
// A raw or pca dry set uses index (its values or coefficients), hmaps (its sky table or basis)
// and, pca, uv (its sky table), bound at the same units.
struct BtfGpuSet {
  gl::Texture index, hmaps, uv, lookup, sky, skyh, water_coef, water_basis;
  gl::Texture albedo, brdf;          // cmf: the projected levels' a, and the mean ABRDF with its sky row
  gl::Texture factor_basis, factor_sky;  // pca: basis and sky table in BTF_FACTORED's layout (btf.glsl)
  gl::Buffer coef_buffer;                // pca: the coefficients' halves for BTF_FACTORED (surface_btf.frag btf0_coef_buffer)
  gl::Buffer hpairs;                     // cmf: H at every sample pair (btf.glsl btf_hpairs)
  gl::Buffer uv_buffer;                  // cmf: the U and V tables (btf.glsl btf_uvtab)
  uint64_t bytes = 0;                // what its textures (every level) and buffers hold on the GPU
  int levels = 1;                    // mip levels of index and water_coef
  int first_projected = 1;           // BtfPyramid::first_projected
  std::vector<double> level_errors;  // BtfPyramid::Level::rel_error by level
  std::vector<double> proj_errors;   // BtfPyramid::Level::proj_error by level
};
using BtfGpuCache = std::map<std::string, std::shared_ptr<BtfGpuSet>>;  // "dry:PATH", "wet:PATH"

// A BTF road surface (btf.glsl, surface_btf.frag): its dry and wet cmf tables as textures at
// units 8..14 and 15..23, uploaded the first time a frame needs that set and then kept; its
// block (binding 5) rewritten each frame. The variant bits it adds follow the frame's wetness:
// BTF (dry), BTF|BTF_WET (wet), BTF|BTF_WET|BTF_BLEND (both, mixed by wet_weight).
class BtfMaterial final : public Material {
 public:
  BtfMaterial(BtfSurfaceData data, int material_slot);
  // Whether this GL can hold the surface (texture units and sizes).
  static Result<void> check_limits(const BtfSurfaceData& data);
  const char* name() const override { return "btf"; }
  const ShaderSpec& shaders() const override { return kShaders; }
  Variant variant_bits() const override { return bits_; }
  void bind() const override;
  // The frame's sets (uploading what is new), sky integrals, water roughness and wet weight.
  Result<void> prepare(const FrameInputs& in);
  // Every combination of BTF bits a frame of this surface can draw (its sets, their blend, the
  // dry set's method), for compiling ahead.
  std::vector<uint32_t> reachable_bits() const;
  // What is in GPU memory: "asphalt: dry roadlux:materials/asphalt-dry.btfc (N B in the file, M B on the GPU, ...)".
  std::vector<std::string> uploaded() const;
  int slot() const { return slot_; }
  void set_filter(BtfFilter f) { filter_ = f; }
  // A PCA dry set drawn factored (BTF_FACTORED) with its angular factors formed at 1/scale of
  // the resolution (1: per pixel), or decoded per pixel as the CPU does (0). A PCA wet set is
  // always factored (BTF_WET_FACTORED), at 1/scale or, with 0, per pixel.
  void set_factor_scale(int scale) { factor_scale_ = scale; }
  int factor_scale() const override {
    return (bits_.bits & (kBtfFactored | kBtfWetFactored)) ? std::max(factor_scale_, 1) : 0;
  }
  std::vector<int> factored_sets() const override;
  int factor_groups(int which) const override;
  const void* factor_source(int which) const override;
  std::array<GLuint, 2> factor_tables(int which) const override;
  bool same_factor_directions(int which, const Material& other, int other_which) const override;
  // The files it may draw factored (the pair programs are compiled ahead where there are two).
  std::vector<std::string> factored_paths() const;
  void set_random_tiling(bool on) { tiling_ = on; }
  // The projected coarse levels (BtfPyramid::first_projected; on unless set off, for measuring).
  void set_projection(bool on);
  // Draw as the textured Phong baseline instead (PHONG_TEXTURED): the dry set's albedo map (the
  // wet one's without a dry set) with the slot's Phong specular; the BTF sets are not uploaded.
  void set_textured_phong(bool on, float specular, float shininess) {
    textured_phong_ = on, phong_specular_ = specular, phong_shininess_ = shininess;
  }
  // Where sets already uploaded for another surface of the scene are found (may be null).
  void set_cache(BtfGpuCache* cache) { cache_ = cache; }
  double tile_along_m() const { return data_.tile_along_m; }
  static const ShaderSpec kShaders;

 private:
  using Gpu = BtfGpuSet;
  void upload(int which);
  void upload_dense(int which);  // a raw or pca dry set, a pca wet one
  uint32_t method_bits() const;  // BTF_PCA or BTF_RAW for the dry set's method
  uint32_t wet_method_bits() const;  // BTF_WET_FACTORED for a pca wet set
  const BtfSet* factored_set(int which) const;  // the set if it is pca
  void write_set_block(int which);  // the set's dimensions and directions, once
  void send_block();
  bool uploaded(int which) const { return gpu_[which] && gpu_[which]->index; }
  BtfSurfaceData data_;
  int slot_ = 0;
  std::shared_ptr<Gpu> gpu_[2];
  BtfGpuCache* cache_ = nullptr;
  std140::BtfBlock block_{}, sent_{};  // the block as prepared, and as last uploaded
  bool block_sent_ = false;
  gl::Buffer ubo_;
  Variant bits_{kBtf};
  BtfFilter filter_ = BtfFilter::kTrilinear;
  bool tiling_ = true;
  bool textured_phong_ = false;
  bool projection_ = true;
  int factor_scale_ = 0;
  float phong_specular_ = 0, phong_shininess_ = 16;
  gl::Texture albedo_;  // PHONG_TEXTURED: RGBA16F, full mip chain, trilinear
  int albedo_w_ = 0, albedo_h_ = 0;
};

// The lamps as the shaders see them (lamps.glsl): every photometry's intensity tables (core
// and periphery, headlamps/lamp_table.hpp) packed into one layer of an R32F texture array
// bound at unit 4, and the frame's lit lamps in the Lamps block (binding 3).
class LampLights {
 public:
  LampLights();
  // Samples and uploads the tables of every photometry (about 0.1 s each on the CPU).
  void set_lamps(const VehicleLamps& lamps);
  uint64_t version() const { return version_; }
  // The frame's lamps, eye-relative positions formed in double; and their tile lists
  // (lamp_tiles.hpp) for a width x height frame whose road and ground lie within `surfaces`
  // (world frame), each lamp left out of the tiles where its luminance
  // bound is below threshold_cd_m2 (0: every lamp everywhere). An R32UI texture at unit 3.
  void upload_frame(const FrameInputs& in, int width, int height, const LampBoundSurfaces& surfaces, double threshold_cd_m2);
  // The last frame's tile lists: (tile, lamp) pairs evaluated, of the tiles that can show the
  // road or the ground x lamps.
  size_t tile_pairs_kept() const { return pairs_kept_; }
  size_t tile_pairs() const { return pairs_; }
  double tile_cpu_ms() const { return cpu_ms_; }  // the lists' CPU time
  void bind() const;
  // The tabulated F of the analytic airlight (fog.glsl): built and uploaded at scene load when
  // a reachable variant needs it, then bound at unit 7.
  void prepare_airlight_table();
  void bind_airlight_table() const;

 private:
  gl::Texture tables_, airlight_, tiles_;
  gl::Buffer ubo_;
  uint64_t version_ = 0;
  std::vector<LampMaxGrid> layer_max_grid_;  // each table's binned largest nodes (lamp_tiles.hpp)
  int tiles_nx_ = 0, tiles_ny_ = 0;
  size_t pairs_kept_ = 0, pairs_ = 0;
  double cpu_ms_ = 0;
};

// Where a road tile's bounding box falls in a frame (RoadPass::draw, view_of_box).
struct TileView {
  bool outside = false;  // wholly beyond one plane of the view frustum
  // Its screen rectangle in window pixels (x right, y up, pixel centres at k + 0.5), clipped to
  // the screen; unbounded when the box crosses the near plane.
  glm::dvec2 lo_px{-std::numeric_limits<double>::infinity()}, hi_px{std::numeric_limits<double>::infinity()};
  double width_px() const { return std::max(hi_px.x - lo_px.x, 0.0); }
  double height_px() const { return std::max(hi_px.y - lo_px.y, 0.0); }
};
TileView view_of_box(const glm::dmat4& clip_from_eye, const glm::dvec3& lo, const glm::dvec3& hi, double near_m, int width, int height);

class RoadPass {
 public:
  RoadPass();
  void set_mesh(const scenarios::RoadMesh& mesh);
  // Clears depth, draws the tiles that meet the view frustum (eye_from_tile per tile, formed
  // in double), depth-tested and written; each material's triangles with its own Material
  // (`materials[m]`, never null). tile_along[m]: the BTF tile length of material m (0: none),
  // for the tiles' phase.
  Result<void> draw(const PassContext& ctx, const FrameInputs& in, const std::array<const Material*, scenarios::kMaterialCount>& materials,
                    const std::array<double, scenarios::kMaterialCount>& tile_along, HdrTarget& target);
  // Then the traffic bodies (boxes, the scene's vehicle material), built eye-relative in
  // double on the CPU each frame, depth-tested against the road.
  Result<void> draw_traffic(const PassContext& ctx, const FrameInputs& in, const Material& material, HdrTarget& target);
  size_t vertex_count() const { return vertex_count_; }
  size_t tile_count() const { return tiles_.size(); }
  size_t tiles_drawn() const { return tiles_drawn_; }
  size_t tiles_subpixel() const { return tiles_subpixel_; }  // in the frustum, left out as below a pixel
  // A tile in view whose screen rectangle is narrower and lower than this many pixels is not
  // drawn (the ground plane shows there instead): far along a straight road the tiles shrink
  // to a point near the horizon, and their vertices, not their pixels, are what they cost. At
  // the default of 1, a rectangle under a pixel each way holds at most one pixel centre, so
  // each tile left out changes at most one pixel. 0 draws every tile in the frustum.
  void set_subpixel_cull(double px) { subpixel_cull_px_ = std::max(px, 0.0); }
  static const ShaderSpec kFactorShaders, kLampFactorShaders;  // BTF_FACTORED: the sun and sky's, a lamp's
  static const ShaderSpec kFactorOutlineShaders, kLampFactorOutlineShaders;  // the same at the outline band
  // The same four forming two sets of the same directions and group count at once (6 layers).
  static const ShaderSpec kPairFactorShaders, kPairLampFactorShaders, kPairFactorOutlineShaders, kPairLampFactorOutlineShaders;
  // The variant a factors' batch of set `which` (0 dry, 1 wet) of a material drawn with v is
  // compiled with: v itself for the dry set; for the wet one v without the dry set's bits, so
  // that btf_factor.frag reads the wet set's tables (btf.glsl ROADLUX_FACTOR_SET).
  static Variant factor_variant(Variant v, int which);
  // The angle of view a factors' texel spans at most: 1/8 of the driver's pixel of a 1280 x
  // 1024 frame at 45 deg (Renderer::kDefaultBtfFactorScale).
  static constexpr double kMaxFactorTexelRad = 8 * (0.7853981633974483 / 1024);
  // The factors' layers at most (1280 x 1024 at 1/4: 17 sources x 4 groups need 267 MB).
  static constexpr uint64_t kMaxFactorBytes = uint64_t{64} << 20;

 private:
  struct Tile {
    glm::dvec3 origin, bmin, bmax;  // m: world origin; bounds relative to it
    double start_s_m = 0;
    GLint first = 0;
    std::array<uint32_t, scenarios::kMaterialCount + 1> material_first{};  // relative to first
  };
  std::vector<Tile> tiles_;
  gl::Buffer vbo_, outline_ibo_, draw_ubo_, traffic_vbo_, zero_draw_ubo_;
  size_t traffic_capacity_ = 0;
  gl::VertexArray vao_, traffic_vao_, outline_vao_;
  GLint ubo_stride_ = 256;
  size_t vertex_count_ = 0, tiles_drawn_ = 0, tiles_subpixel_ = 0;
  double subpixel_cull_px_ = kDefaultSubpixelTileCullPx;
  std::vector<unsigned char> staging_;
  // BTF_FACTORED's angular factors at reduced resolution (btf_factor.frag): RGBA32F layers and
  // the depth of the road's triangles.
  struct FactorTarget {
    int width = 0, height = 0, layers = 0;
    gl::Texture color, depth;
    gl::Framebuffer fbo;
    gl::Buffer copy;  // the layers as the road's draw reads them (surface_btf.frag btf_factors)
    uint64_t copy_bytes = 0;
  } factors_;
  // Material m's triangles of every tile in `draws` (tile, its Draw block slot).
  void draw_tiles(const std::vector<std::pair<size_t, size_t>>& draws, int m) const;
  // What the factors' pass draws for the materials in a mask (bit m: material m), by tile: their
  // cover, one quad a sample interval for each lateral run of the masked materials in it, gaps
  // under 1 m filled (the markings' holes in the lanes: the factors do not depend on the
  // material), and
  // the cover's outline, its edges that only one of its triangles has, merged along straight
  // runs, for the outline band (surface_btf.vert ROADLUX_FACTOR_OUTLINE). Made on first use and
  // kept until the mesh changes.
  struct Cover {
    gl::Buffer vbo;       // the cover's triangles, scenarios::RoadVertex
    gl::VertexArray vao;  // reads vbo as the road's vertex array reads the road
    std::vector<std::pair<GLint, GLsizei>> triangles;  // per tile: first vertex, count
    gl::Buffer edges;     // 2 indices into vbo an edge
    std::vector<std::pair<uint32_t, uint32_t>> per_tile;  // first edge, count
  };
  const Cover& cover(uint32_t mask);
  void draw_tile_outline(const std::vector<std::pair<size_t, size_t>>& draws, const Cover& c) const;
  // A factored set of the frame: the first material that reads it (its set and variant), the
  // materials that share it (bit m: material m), its first layer in the factors' target and
  // its sources (the sun with the sky, then each lamp).
  struct FactorSet {
    const Material* material;
    int which;        // the material's set: 0 dry, 1 wet
    Variant variant;  // the batch's (factor_variant)
    uint32_t mask;
    int base_layer, sources;
    int water_layer = -1;  // a wet set's 2 water layers (btf_factor.frag out_water), after its own
  };
  // Every set's factors, into one target and one buffer (binding 4); sets base_layer and
  // sources. Returns the resolution divisor used.
  Result<int> draw_factors(const PassContext& ctx, const FrameInputs& in, std::vector<FactorSet>& sets,
                           const std::vector<std::pair<size_t, size_t>>& draws, const HdrTarget& target);
  std::vector<scenarios::RoadVertex> vertices_;  // the vertex buffer's copy (for covers)
  std::map<uint32_t, Cover> covers_;
  size_t outline_quads_ = 0;  // quads outline_ibo_ holds
  uint64_t factor_bytes_ = kMaxFactorBytes;  // the layers' bound: kMaxFactorBytes or the GL's largest storage buffer
};

class SkyPass {
 public:
  // Where the depth buffer is still empty: sky and sun disc above the horizon, the ground
  // plane below it.
  Result<void> draw(const PassContext& ctx, HdrTarget& target);
  static const ShaderSpec kSkyShaders, kGroundShaders;
};

// The glare of oncoming lamps (glare.frag): up to kMaxGlareSources in view, largest E_eye
// first, each with the CIE 146 veil and its own image, added to the HDR colour. Draws into a
// framebuffer with the colour only, so that it can read the depth (occlusion) meanwhile.
class GlarePass {
 public:
  GlarePass();
  void set_target(const HdrTarget& target);
  // Chooses and uploads the frame's sources; returns how many.
  size_t upload(const FrameInputs& in, const scenarios::SceneDescription& scene, int width, int height);
  // The sources' visibility, the veil's far part into its reduced-resolution texture (added
  // late: LateAdd), and each source's near part and image added to the target.
  Result<void> draw(const PassContext& ctx, const HdrTarget& target);
  // The veil's far part as the last draw left it, and the map from the frame's NDC to its
  // texture coordinates (late_add.glsl uv_from_ndc).
  GLuint veil_texture() const { return low_.id(); }
  std::array<float, 4> veil_uv_from_ndc() const;
  // kShaders: the veil's far part at 1/kFarDownsample resolution; kNearShaders: each source's
  // near part and image at full resolution; glare.glsl says how they split.
  static const ShaderSpec kShaders, kNearShaders, kVisibilityShaders;
  static constexpr int kFarDownsample = 4;
  // The chosen sources of the last upload, in order (for the capture's side file).
  const std::vector<GlareSource>& sources() const { return sources_; }
  const std::vector<glm::dvec3>& window_positions() const { return window_; }  // pixel x, y (GL, bottom up), depth

 private:
  std::array<double, 4> far_remap() const;
  gl::Framebuffer fbo_, scratch_fbo_, low_fbo_;
  gl::Texture scratch_, low_;
  gl::Buffer ubo_, visible_;
  int frame_width_ = 1, frame_height_ = 1, low_width_ = 1, low_height_ = 1;
  std::vector<GlareSource> sources_;
  std::vector<glm::dvec3> window_;
};

// The lamps' airlight in fog (airlight_march.frag): the ego beams marched, the traffic lamps
// analytic, into a width x height R32F target (at most the frame's size) that spans the whole
// frame, then added to the HDR colour upsampled.
class AirlightPass {
 public:
  void set_target(const HdrTarget& target, int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }
  // The march into the reduced-resolution texture (added late: LateAdd).
  Result<void> march(const PassContext& ctx, const HdrTarget& target);
  GLuint texture() const { return low_.id(); }
  static const ShaderSpec kMarch;

 private:
  int width_ = 0, height_ = 0;
  gl::Texture low_;
  gl::Framebuffer low_fbo_;
};

// What a frame adds last (late_add.glsl): the glare veil's far part and the lamps' airlight,
// reduced-resolution textures upsampled. The tone map adds them as it reads the HDR colour
// (TonemapPass), so a shown frame never blends them into the float target; blend() adds them
// to the target itself, where its values are read back (Renderer::read_linear_rgb).
struct LateAdd {
  GLuint veil = 0;                      // GlarePass::veil_texture(); 0: none
  std::array<float, 4> veil_uv_from_ndc{};
  GLuint airlight = 0;                  // AirlightPass::texture(); 0: none
  bool any() const { return veil != 0 || airlight != 0; }
  // GLARE for the veil, HEADLAMP_AIRLIGHT (with FOG and HEADLAMPS) for the airlight.
  Variant variant() const;
  static Variant variant_of(bool veil, bool airlight);
  // Binds the textures (units 8, 9) and sets the veil's uv_from_ndc on `program`.
  void bind(GLuint program) const;
  Result<void> blend(const PassContext& ctx, const HdrTarget& target) const;
  static const ShaderSpec kBlend;
};

class TonemapPass {
 public:
  // HDR target (plus what `late` adds) -> sRGB display values in `framebuffer` (0 = the window).
  Result<void> draw(const PassContext& ctx, const HdrTarget& source, GLuint framebuffer, int width, int height, const LateAdd& late = {});
  static const ShaderSpec kShaders;
};

// Reference passes for benchmarks, measured in the same run as the frame: a flat colour (the
// fill limit) and one full-screen Phong shading pass.
class ReferencePasses {
 public:
  Result<void> flat(const PassContext& ctx, HdrTarget& target);
  Result<void> fullscreen_shading(const PassContext& ctx, HdrTarget& target);
};

}  // namespace roadlux::visual_server
