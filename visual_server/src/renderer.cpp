#include "roadlux/visual_server/renderer.hpp"

#include <array>
#include <map>
#include <chrono>
#include <cstdlib>
#include <string_view>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include <epoxy/gl.h>
#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "pass_timer.hpp"
#include "passes/passes.hpp"
#include "program_cache.hpp"
#include "uniform_blocks.hpp"

namespace roadlux::visual_server {

namespace {

using Clock = std::chrono::steady_clock;

void put(std140::mat4& dst, const glm::dmat4& m) {
  const glm::mat4 f(m);
  std::memcpy(dst.m, glm::value_ptr(f), sizeof dst.m);
}
void put(std140::vec4& dst, const glm::dvec3& v, double w = 0.0) {
  dst = {{static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z), static_cast<float>(w)}};
}

// Angular radius of the sun's disc, 0.2666 deg (mean; Meeus).
constexpr double kSunAngularRadiusRad = 0.004653;
// The aureole exp(-angle / 0.05) is evaluated out to 0.5 rad, where it is exp(-10).
constexpr double kAureoleReachRad = 0.5;

// Pass indices for the timers, in pipeline order.
enum PassId : size_t { kRoadPass, kTrafficPass, kSkyPass, kAirlightPass, kGlarePass, kTonemapPass, kPassCount };
const std::vector<std::string> kPassNames = {"road", "traffic", "sky", "airlight", "glare", "tonemap"};
enum RefId : size_t { kFlatRef, kShadingRef };
const std::vector<std::string> kReferenceNames = {"flat", "fullscreen_shading"};

// llvmpipe rasterises when a scene is flushed, after the timer query around a pass has
// closed: its queries time only the command setup. There the pass timer brackets each pass
// with glFinish instead (the renderer is the CPU anyway). ROADLUX_PASS_TIMER=queries|finish
// overrides the choice.
PassTimer::Mode timer_mode() {
  if (const char* e = std::getenv("ROADLUX_PASS_TIMER"); e && *e)
    return std::string_view(e) == "finish" ? PassTimer::Mode::kFinish : PassTimer::Mode::kQueries;
  const char* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return r && std::string_view(r).find("llvmpipe") != std::string_view::npos ? PassTimer::Mode::kFinish
                                                                              : PassTimer::Mode::kQueries;
}

// What the lamps' tile lists bound (lamp_tiles.hpp), in world z: the ground plane and every
// vertex of the road, their normals' largest tilt, and the Phong materials of the road's slots
// and the ground (the traffic bodies and the BTF surfaces evaluate every lamp); the marking
// paint as a local lobe, in boxes around its triangles by road tile, lateral half metre and
// 5 m of arc length.
LampBoundSurfaces lamp_bound_surfaces(const SceneDescription& scene, const scenarios::RoadMesh& mesh) {
  LampBoundSurfaces s;
  s.z_lo = s.z_hi = scene.road_start_enu.z;
  double cos_tilt = 1.0;
  for (const scenarios::RoadTile& t : mesh.tiles)
    for (const scenarios::RoadVertex& v : t.vertices) {
      const double z = t.origin_enu.z + v.position[2];
      s.z_lo = std::min(s.z_lo, z);
      s.z_hi = std::max(s.z_hi, z);
      const glm::dvec3 n(v.normal[0], v.normal[1], v.normal[2]);
      const double len = glm::length(n);
      cos_tilt = std::min(cos_tilt, len > 0 ? n.z / len : -1.0);
    }
  s.tilt_rad = std::acos(std::clamp(cos_tilt, -1.0, 1.0));
  for (int m = 0; m < scenarios::kMaterialCount; ++m) {
    if (m == scenarios::kVehicle) continue;
    const scenarios::SurfaceMaterial& mat = scene.materials[static_cast<size_t>(m)];
    const double albedo = std::max({mat.albedo[0], mat.albedo[1], mat.albedo[2]});
    const LampBoundSurfaces::Lobe lobe{albedo / std::numbers::pi, std::max(static_cast<double>(mat.specular), 0.0),
                                       static_cast<double>(mat.shininess)};
    (m == scenarios::kMarking ? s.local_lobes : s.lobes).push_back(lobe);
  }
  constexpr double kPadM = 0.01;  // the shaders' float positions
  for (const scenarios::RoadTile& t : mesh.tiles) {
    std::map<std::pair<int, int>, LampBoundSurfaces::Box> boxes;
    const uint32_t first = t.material_first[scenarios::kMarking], last = t.material_first[scenarios::kMarking + 1];
    for (uint32_t v = first; v + 3 <= last && v + 3 <= t.vertices.size(); v += 3) {
      const scenarios::RoadVertex* tri = &t.vertices[v];
      const double s_c = (tri[0].surface[0] + tri[1].surface[0] + tri[2].surface[0]) / 3.0;
      const double l_c = (tri[0].surface[1] + tri[1].surface[1] + tri[2].surface[1]) / 3.0;
      const std::pair<int, int> key(static_cast<int>(std::floor(s_c / 5.0)), static_cast<int>(std::floor(l_c / 0.5)));
      auto [it, fresh] = boxes.try_emplace(key);
      for (int k = 0; k < 3; ++k) {
        const glm::dvec3 p = t.origin_enu + glm::dvec3(tri[k].position[0], tri[k].position[1], tri[k].position[2]);
        it->second.lo = fresh && k == 0 ? p : glm::min(it->second.lo, p);
        it->second.hi = fresh && k == 0 ? p : glm::max(it->second.hi, p);
      }
    }
    std::vector<LampBoundSurfaces::Box> padded;
    for (auto& [key, b] : boxes) padded.push_back({b.lo - kPadM, b.hi + kPadM});
    s.add_local_boxes(padded);
  }
  return s;
}

}  // namespace

struct Renderer::Impl {
  int width = 0, height = 0;
  SceneDescription scene;
  HdrTarget hdr;
  gl::Texture ldr_color;
  gl::Framebuffer ldr_fbo;
  gl::Buffer frame_ubo;
  gl::VertexArray empty_vao;
  ProgramCache programs;
  PhongMaterial phong;
  // BTF surfaces of the scene, by material slot (null: Phong).
  std::array<std::unique_ptr<BtfMaterial>, scenarios::kMaterialCount> btf;
  std::unique_ptr<BtfGpuCache> btf_gpu = std::make_unique<BtfGpuCache>();  // the scene's uploaded sets, by role and file
  BtfFilter btf_filter = BtfFilter::kTrilinear;
  bool btf_random_tiling = true;
  bool btf_textured_phong = false;
  bool btf_projection = true;
  int btf_factor_scale = kDefaultBtfFactorScale;
  LampLights lights;
  LampBoundSurfaces lamp_surfaces;  // world frame: the road mesh's and the ground's (set_scene)
  double lamp_cull_cd_m2 = kDefaultLampCullCdM2;
  RoadPass road;
  SkyPass sky;
  GlarePass glare;
  AirlightPass airlight_pass;
  int airlight_samples = kDefaultAirlightSamples;
  TonemapPass tonemap;
  // What the last frame left to add (LateAdd): the tone map adds it, read_linear_rgb blends it
  // in. Kept as what was drawn; the textures are the passes' own, taken when used.
  bool late_veil = false, late_airlight = false;
  LateAdd late() const {
    LateAdd l;
    if (late_veil) {
      l.veil = glare.veil_texture();
      l.veil_uv_from_ndc = glare.veil_uv_from_ndc();
    }
    if (late_airlight) l.airlight = airlight_pass.texture();
    return l;
  }
  // Blends what the frame left into the HDR colour (once).
  void resolve_late() {
    if (const LateAdd l = late(); l.any())
      if (auto r = l.blend(context(variant), hdr); !r) fmt::print(stderr, "roadlux renderer: {}\n", r.message());
    late_veil = late_airlight = false;
  }
  ReferencePasses reference;
  PassTimer timer{kPassNames, timer_mode()};
  PassTimer reference_timer{kReferenceNames, timer_mode()};
  Variant variant;
  double exposure = 1.0;
  size_t glare_sources = 0;

  PassContext context(Variant v) { return {programs, empty_vao.id(), v}; }

  // One pass between its timer's begin and end.
  template <class Draw>
  static Result<void> timed(PassTimer& timer, size_t pass, Draw&& draw) {
    timer.begin(pass);
    Result<void> r = draw();
    timer.end();
    return r;
  }
  // With finish: wait for the GPU and collect the timers; the frame's CPU time since t0.
  static FrameTiming finished(PassTimer& timer, bool finish, Clock::time_point t0) {
    if (finish) {
      glFinish();
      timer.collect();
    }
    return FrameTiming{std::chrono::duration<double, std::milli>(Clock::now() - t0).count()};
  }

  void upload_frame(const FrameInputs& in) {
    std140::FrameBlock u{};
    put(u.clip_from_eye, in.camera.clip_from_eye);
    put(u.eyedir_from_clip, glm::inverse(in.camera.clip_from_eye));
    u.eye = {{static_cast<float>(in.camera.eye_height_m), static_cast<float>(in.camera.pixel_angle_rad),
              in.camera.orthographic ? 1.0f : 0.0f, 0.0f}};
    put(u.sun_dir, in.daylight.sun_direction_enu);
    put(u.sun_E, in.daylight.sun_illuminance_rgb);
    put(u.sky_E, in.daylight.sky_tint_rgb * in.daylight.sky_illuminance_lx);
    const double r = std::max(kSunAngularRadiusRad, in.camera.pixel_angle_rad);
    u.sun_disc = {{static_cast<float>(std::cos(r)), static_cast<float>(1.0 / (2.0 * std::numbers::pi * (1.0 - std::cos(r)))),
                   static_cast<float>(std::cos(kAureoleReachRad)), 0.0f}};
    u.fog = {{static_cast<float>(in.fog.beta_per_m), static_cast<float>(kFogLayerDepthM), static_cast<float>(airlight_samples), 0.0f}};
    put(u.fog_L, in.fog.airlight_cd_m2);
    u.display = {{static_cast<float>(in.exposure), 0.0f, 0.0f, 0.0f}};
    glNamedBufferSubData(frame_ubo.id(), 0, sizeof u, &u);
    glBindBufferBase(GL_UNIFORM_BUFFER, std140::FrameBlock::kBinding, frame_ubo.id());
  }

  // Every variant the scene can reach: fog and lamps come and go with the state.
  std::vector<Variant> reachable(const SceneDescription& s) const {
    const uint32_t base = s.sky_ambient ? uint32_t(kSkyAmbient) : 0u;
    std::vector<Variant> out;
    for (uint32_t extra : {0u, uint32_t(kFog), uint32_t(kHeadlamps), uint32_t(kFog | kHeadlamps), uint32_t(kFog | kHeadlamps | kHeadlampAirlight)})
      out.push_back(filter_variant(Variant{base | (extra & implemented_bits().bits)}));
    return out;
  }

  using BtfMaterials = std::array<std::unique_ptr<BtfMaterial>, scenarios::kMaterialCount>;

  Result<void> compile_ahead(const SceneDescription& s, const BtfMaterials& surfaces) {
    // The pair programs (RoadPass::draw_factors) where two of the surfaces' files may be factored.
    std::vector<std::string> factored_files;
    for (const auto& m : surfaces)
      if (m)
        for (const std::string& path : m->factored_paths())
          if (std::find(factored_files.begin(), factored_files.end(), path) == factored_files.end()) factored_files.push_back(path);
    for (Variant v : reachable(s)) {
      for (const ShaderSpec& spec : {phong.shaders(), SkyPass::kSkyShaders, SkyPass::kGroundShaders})
        if (auto p = programs.get(spec, v); !p) return p.error();
      for (const auto& m : surfaces)
        for (uint32_t bits : m ? m->reachable_bits() : std::vector<uint32_t>{}) {
          const Variant bv = filter_variant(Variant{v.bits | bits});
          if (auto p = programs.get(BtfMaterial::kShaders, bv); !p) return p.error();
          // Each factored set's batches (RoadPass::factor_variant: the wet set's own variant).
          for (int which = 0; which < 2; ++which) {
            if (!bv.has(which == 0 ? kBtfFactored : kBtfWetFactored)) continue;
            const Variant fv = RoadPass::factor_variant(bv, which);
            for (const ShaderSpec* spec : {&RoadPass::kFactorShaders, &RoadPass::kLampFactorShaders, &RoadPass::kFactorOutlineShaders,
                                           &RoadPass::kLampFactorOutlineShaders})
              if (auto p = programs.get(*spec, fv); !p) return p.error();
            if (factored_files.size() > 1)
              for (const ShaderSpec* spec : {&RoadPass::kPairFactorShaders, &RoadPass::kPairLampFactorShaders, &RoadPass::kPairFactorOutlineShaders,
                                             &RoadPass::kPairLampFactorOutlineShaders})
                if (auto p = programs.get(*spec, fv); !p) return p.error();
          }
        }
    }
    if (auto p = programs.get(GlarePass::kShaders, Variant{}); !p) return p.error();
    if (auto p = programs.get(GlarePass::kVisibilityShaders, Variant{}); !p) return p.error();
    if (auto p = programs.get(GlarePass::kNearShaders, Variant{}); !p) return p.error();
    // The tone map with each late addition a frame can leave, and their blend (LateAdd).
    for (int veil = 0; veil < 2; ++veil)
      for (int airlight = 0; airlight < 2; ++airlight) {
        const Variant lv = LateAdd::variant_of(veil != 0, airlight != 0);
        if (auto p = programs.get(TonemapPass::kShaders, lv); !p) return p.error();
        if (veil + airlight > 0)
          if (auto p = programs.get(LateAdd::kBlend, lv); !p) return p.error();
      }
    for (Variant v : reachable(s))
      if (v.has(kHeadlampAirlight)) {
        if (auto p = programs.get(AirlightPass::kMarch, v); !p) return p.error();
        lights.prepare_airlight_table();
      }
    return {};
  }
};

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}
Renderer::~Renderer() = default;

Result<std::unique_ptr<Renderer>> Renderer::create(int width, int height, const SceneDescription& scene) {
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 45) return make_error(fmt::format("OpenGL 4.5 is needed, the context offers {}.{}", major, minor));
  std::unique_ptr<Renderer> r(new Renderer());
  Impl& m = *r->impl_;
  m.width = width;
  m.height = height;
  auto hdr = HdrTarget::create(width, height);
  if (!hdr) return hdr.error();
  m.hdr = std::move(*hdr);
  m.glare.set_target(m.hdr);
  const auto [aw, ah] = default_airlight_target(m.hdr.width, m.hdr.height);
  m.airlight_pass.set_target(m.hdr, aw, ah);
  m.ldr_color = gl::make_texture_2d(GL_RGBA8, width, height);
  m.ldr_fbo = gl::make_framebuffer();
  glNamedFramebufferTexture(m.ldr_fbo.id(), GL_COLOR_ATTACHMENT0, m.ldr_color.id(), 0);
  if (glCheckNamedFramebufferStatus(m.ldr_fbo.id(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    return make_error(fmt::format("display framebuffer {}x{} incomplete", width, height));
  m.frame_ubo = gl::make_buffer(sizeof(std140::FrameBlock), nullptr, GL_DYNAMIC_STORAGE_BIT);
  m.empty_vao = gl::make_vertex_array();
  if (auto s = r->set_scene(scene); !s) return s.error();
  // A valid Frame block before the first frame (the benchmark references may come first).
  Lighting noon;
  noon.daylight = clear_sky_daylight({std::numbers::pi, std::numbers::pi / 4});
  m.upload_frame(frame_inputs(View{}, noon, m.scene, width, height));
  return r;
}

Result<void> Renderer::set_scene(const SceneDescription& scene) {
  Impl& m = *impl_;
  // The BTF files read and checked, and the programs compiled, before anything changes.
  Impl::BtfMaterials btf;
  auto cache = std::make_unique<BtfGpuCache>();
  for (int slot = 0; slot < scenarios::kMaterialCount; ++slot) {
    const scenarios::BtfSurface& b = scene.materials[static_cast<size_t>(slot)].btf;
    if (!b.any()) continue;
    auto data = load_btf_surface(b, scenarios::material_name(slot));
    if (!data) return make_error(fmt::format("{}: {}", scene.source.empty() ? scene.name : scene.source, data.message()));
    if (auto ok = BtfMaterial::check_limits(*data); !ok) return ok;
    btf[static_cast<size_t>(slot)] = std::make_unique<BtfMaterial>(std::move(*data), slot);
    btf[static_cast<size_t>(slot)]->set_filter(m.btf_filter);
    btf[static_cast<size_t>(slot)]->set_random_tiling(m.btf_random_tiling);
    btf[static_cast<size_t>(slot)]->set_projection(m.btf_projection);
    btf[static_cast<size_t>(slot)]->set_factor_scale(m.btf_factor_scale);
    btf[static_cast<size_t>(slot)]->set_textured_phong(m.btf_textured_phong, scene.materials[static_cast<size_t>(slot)].specular,
                                                      scene.materials[static_cast<size_t>(slot)].shininess);
    btf[static_cast<size_t>(slot)]->set_cache(cache.get());
  }
  if (auto c = m.compile_ahead(scene, btf); !c) return c;  // nothing changed yet
  m.btf = std::move(btf);
  m.btf_gpu = std::move(cache);
  m.scene = scene;
  const scenarios::RoadMesh mesh = scenarios::build_road_mesh(m.scene);
  m.lamp_surfaces = lamp_bound_surfaces(m.scene, mesh);
  m.road.set_mesh(mesh);
  m.phong.set_scene(m.scene);
  return {};
}

const SceneDescription& Renderer::scene() const { return impl_->scene; }

Variant Renderer::implemented_bits() {
  return Variant{kSkyAmbient | kFog | kHeadlamps | kHeadlampAirlight | kGlare | kBtf | kBtfWet | kBtfBlend | kBtfPca | kBtfRaw | kPhongTextured | kBtfFactored | kBtfWetFactored};
}

void Renderer::set_lamp_cull_threshold(double cd_m2) { impl_->lamp_cull_cd_m2 = std::max(cd_m2, 0.0); }
double Renderer::lamp_tile_fraction() const {
  const LampLights& l = impl_->lights;
  return l.tile_pairs() ? double(l.tile_pairs_kept()) / double(l.tile_pairs()) : 1.0;
}

double Renderer::lamp_tile_cpu_ms() const { return impl_->lights.tile_cpu_ms(); }

void Renderer::set_airlight_samples(int samples) { impl_->airlight_samples = std::clamp(samples, 1, 256); }
int Renderer::airlight_samples() const { return impl_->airlight_samples; }
std::pair<int, int> Renderer::default_airlight_target(int width, int height) {
  const int rows = std::clamp(kAirlightRows, 1, std::max(height, 1));
  // Pixels a row spans up the frame, times kAirlightColumnsPerRow across.
  const double across = double(std::max(height, 1)) / rows * kAirlightColumnsPerRow;
  const int columns = std::clamp(static_cast<int>(std::lround(std::max(width, 1) / across)), 1, std::max(width, 1));
  return {columns, rows};
}
void Renderer::set_airlight_target(int width, int height) {
  impl_->resolve_late();  // the frame's airlight is in the target about to be made again
  impl_->airlight_pass.set_target(impl_->hdr, width, height);
}
std::pair<int, int> Renderer::airlight_target() const { return {impl_->airlight_pass.width(), impl_->airlight_pass.height()}; }

void Renderer::set_lamps(const VehicleLamps& lamps) {
  if (lamps.version() != impl_->lights.version()) impl_->lights.set_lamps(lamps);
}

Result<FrameTiming> Renderer::render(const FrameInputs& in, bool finish) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  const Variant v = filter_variant(Variant{in.variant.bits & implemented_bits().bits});
  m.variant = v;
  m.exposure = in.exposure;
  m.upload_frame(in);
  if (v.has(kHeadlamps)) {
    m.lights.upload_frame(in, m.width, m.height, m.lamp_surfaces, m.lamp_cull_cd_m2);
    m.lights.bind();
  }
  if (v.has(kHeadlampAirlight)) m.lights.bind_airlight_table();
  m.late_veil = m.late_airlight = false;  // this frame's, set by its airlight and glare passes
  const PassContext ctx = m.context(v);
  glViewport(0, 0, m.width, m.height);
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glDisable(GL_CULL_FACE);
  m.timer.begin_frame();

  // Each road material: its BTF (whose sets and bits follow the frame's wetness) or Phong.
  std::array<const Material*, scenarios::kMaterialCount> materials{};
  std::array<double, scenarios::kMaterialCount> tile_along{};
  for (size_t slot = 0; slot < materials.size(); ++slot) {
    materials[slot] = &m.phong;
    if (!m.btf[slot]) continue;
    if (auto p = m.btf[slot]->prepare(in); !p) return p.error();
    materials[slot] = m.btf[slot].get();
    tile_along[slot] = m.btf[slot]->tile_along_m();
    m.variant.bits |= m.btf[slot]->variant_bits().bits;  // what the frame drew, for stats
  }
  if (auto r = Impl::timed(m.timer, kRoadPass, [&] { return m.road.draw(ctx, in, materials, tile_along, m.hdr); }); !r) return r.error();
  if (!in.traffic.empty())
    if (auto r = Impl::timed(m.timer, kTrafficPass, [&] { return m.road.draw_traffic(ctx, in, m.phong, m.hdr); }); !r) return r.error();
  m.phong.bind();  // the ground is a Phong surface
  if (auto r = Impl::timed(m.timer, kSkyPass, [&] { return m.sky.draw(ctx, m.hdr); }); !r) return r.error();
  m.glare_sources = v.has(kGlare) ? m.glare.upload(in, m.scene, m.width, m.height) : 0;
  // The airlight and the veil's far part are added late: by the tone map, or into the HDR
  // colour where it is read back (LateAdd).
  if (v.has(kHeadlampAirlight)) {
    if (auto r = Impl::timed(m.timer, kAirlightPass, [&] { return m.airlight_pass.march(ctx, m.hdr); }); !r) return r.error();
    m.late_airlight = true;
  }
  if (m.glare_sources > 0) {
    if (auto r = Impl::timed(m.timer, kGlarePass, [&] { return m.glare.draw(ctx, m.hdr); }); !r) return r.error();
    m.late_veil = true;
  }
  return Impl::finished(m.timer, finish, t0);
}

FrameTiming Renderer::render(const View& view, const Lighting& lighting, bool finish) {
  auto r = render(frame_inputs(view, lighting, impl_->scene, impl_->width, impl_->height), finish);
  if (!r) {
    fmt::print(stderr, "roadlux renderer: {}\n", r.message());
    return {};
  }
  return *r;
}

Result<FrameTiming> Renderer::render_reference(Reference which, bool finish) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  // The Frame block still holds the last frame (or the one create() uploaded): same view.
  m.phong.bind();
  glViewport(0, 0, m.width, m.height);
  m.late_veil = m.late_airlight = false;  // the reference overwrites the frame
  m.reference_timer.begin_frame();
  const PassContext ctx = m.context(m.variant);
  auto r = which == Reference::kFlat
               ? Impl::timed(m.reference_timer, kFlatRef, [&] { return m.reference.flat(ctx, m.hdr); })
               : Impl::timed(m.reference_timer, kShadingRef, [&] { return m.reference.fullscreen_shading(ctx, m.hdr); });
  if (!r) return r.error();
  return Impl::finished(m.reference_timer, finish, t0);
}

namespace {
std::vector<PassTiming> timings(const PassTimer& t) {
  std::vector<PassTiming> out;
  for (const PassTime& p : t.medians()) out.push_back({p.name, p.median_ms, p.frames});
  return out;
}
}  // namespace

std::vector<PassTiming> Renderer::pass_timings() const { return timings(impl_->timer); }
void Renderer::reset_timings() { impl_->timer.reset(); }
void Renderer::set_serialized_pass_timing(bool serialized) {
  const PassTimer::Mode m = serialized ? PassTimer::Mode::kFinish : timer_mode();
  impl_->timer.set_mode(m);
  impl_->reference_timer.set_mode(m);
  impl_->timer.reset();
}
const char* Renderer::timer_method() const {
  return impl_->timer.mode() == PassTimer::Mode::kQueries ? "GL_TIME_ELAPSED queries" : "glFinish around each pass (llvmpipe)";
}
std::vector<PassTiming> Renderer::reference_timings() const { return timings(impl_->reference_timer); }

std::vector<ProgramTiming> Renderer::program_timings() const {
  std::vector<ProgramTiming> out;
  for (const CompiledProgram& p : impl_->programs.compiled()) out.push_back({p.name, p.variant, p.compile_ms});
  return out;
}

Variant Renderer::last_variant() const { return impl_->variant; }
int Renderer::width() const { return impl_->width; }
int Renderer::height() const { return impl_->height; }
double Renderer::exposure() const { return impl_->exposure; }
size_t Renderer::road_vertex_count() const { return impl_->road.vertex_count(); }
void Renderer::set_btf_random_tiling(bool on) {
  impl_->btf_random_tiling = on;
  for (auto& b : impl_->btf)
    if (b) b->set_random_tiling(on);
}

void Renderer::set_btf_textured_phong(bool on) {
  impl_->btf_textured_phong = on;
  for (size_t slot = 0; slot < impl_->btf.size(); ++slot)
    if (auto& b = impl_->btf[slot]) {
      const scenarios::SurfaceMaterial& m = impl_->scene.materials[slot];
      b->set_textured_phong(on, m.specular, m.shininess);
    }
}

void Renderer::set_btf_projection(bool on) {
  impl_->btf_projection = on;
  for (auto& b : impl_->btf)
    if (b) b->set_projection(on);
}

void Renderer::set_btf_factor_scale(int scale) {
  impl_->btf_factor_scale = std::clamp(scale, 0, 16);
  for (auto& b : impl_->btf)
    if (b) b->set_factor_scale(impl_->btf_factor_scale);
}

void Renderer::set_btf_filter(BtfFilter f) {
  impl_->btf_filter = f;
  for (auto& b : impl_->btf)
    if (b) b->set_filter(f);
}

std::vector<std::string> Renderer::materials_uploaded() const {
  std::vector<std::string> out;
  for (const auto& b : impl_->btf)
    if (b)
      for (std::string& line : b->uploaded()) out.push_back(std::move(line));
  return out;
}
size_t Renderer::tiles_drawn() const { return impl_->road.tiles_drawn(); }
void Renderer::set_subpixel_tile_cull(double px) { impl_->road.set_subpixel_cull(px); }
size_t Renderer::tiles_subpixel() const { return impl_->road.tiles_subpixel(); }

std::string Renderer::glare_report_json() const {
  const Impl& m = *impl_;
  nlohmann::json sources = nlohmann::json::array();
  double veil_centre = 0;
  if (m.glare_sources > 0) {
    const auto& src = m.glare.sources();
    const auto& win = m.glare.window_positions();
    for (size_t i = 0; i < src.size(); ++i) {
      float depth = 0;
      glGetTextureSubImage(m.hdr.depth.id(), 0, static_cast<GLint>(win[i].x), static_cast<GLint>(win[i].y), 0, 1, 1, 1,
                           GL_DEPTH_COMPONENT, GL_FLOAT, sizeof depth, &depth);
      const bool visible = !(depth > static_cast<float>(win[i].z) * (1.0f + 1e-4f));
      const double theta = src[i].angle_from_view_axis_deg;  // from the frame's FrameInputs
      const double veil = visible ? src[i].e_eye_lx * cie146_veil_per_lux(theta, m.scene.observer_age_years, m.scene.eye_pigmentation) : 0.0;
      veil_centre += veil;
      sources.push_back({{"vehicle_id", src[i].vehicle_id}, {"lamp_id", src[i].lamp_id}, {"e_eye_lx", src[i].e_eye_lx},
                         {"intensity_cd", src[i].intensity_cd}, {"distance_m", src[i].distance_m},
                         {"angle_from_view_axis_deg", theta}, {"visible", visible}, {"veil_at_centre_cd_m2", veil}});
    }
  }
  return nlohmann::json{{"glare_sources", sources},
                        {"veil_at_centre_cd_m2", veil_centre},
                        {"observer", {{"age_years", m.scene.observer_age_years}, {"eye_pigmentation", m.scene.eye_pigmentation}}},
                        {"glare_model", "CIE 146:2002 general disability glare equation"},
                        {"exposure", m.exposure}}
      .dump(2);
}

std::vector<float> Renderer::read_linear_rgb() {
  Impl& m = *impl_;
  // What the frame left to add goes into the HDR colour first (once: the tone map then reads
  // it there).
  m.resolve_late();
  std::vector<float> rows(static_cast<size_t>(m.width) * m.height * 3);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m.hdr.fbo.id());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, m.width, m.height, GL_RGB, GL_FLOAT, rows.data());
  // GL's first row is the bottom one; images are stored top row first.
  std::vector<float> out(rows.size());
  const size_t stride = static_cast<size_t>(m.width) * 3;
  for (int y = 0; y < m.height; ++y)
    std::memcpy(&out[(m.height - 1 - y) * stride], &rows[y * stride], stride * sizeof(float));
  return out;
}

std::vector<uint8_t> Renderer::read_display_rgba8() {
  Impl& m = *impl_;
  m.timer.begin(kTonemapPass);
  auto r = m.tonemap.draw(m.context(Variant{}), m.hdr, m.ldr_fbo.id(), m.width, m.height, m.late());
  m.timer.end();
  if (!r) fmt::print(stderr, "roadlux renderer: {}\n", r.message());
  std::vector<uint8_t> rows(static_cast<size_t>(m.width) * m.height * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m.ldr_fbo.id());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, m.width, m.height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  m.timer.collect();
  std::vector<uint8_t> out(rows.size());
  const size_t stride = static_cast<size_t>(m.width) * 4;
  for (int y = 0; y < m.height; ++y) std::memcpy(&out[(m.height - 1 - y) * stride], &rows[y * stride], stride);
  return out;
}

Result<FrameTiming> Renderer::display(bool finish) {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  m.timer.begin(kTonemapPass);
  auto r = m.tonemap.draw(m.context(Variant{}), m.hdr, m.ldr_fbo.id(), m.width, m.height, m.late());
  m.timer.end();
  if (!r) return r.error();
  return Impl::finished(m.timer, finish, t0);
}

void Renderer::present(int fw, int fh) {
  Impl& m = *impl_;
  m.timer.begin(kTonemapPass);
  auto r = m.tonemap.draw(m.context(Variant{}), m.hdr, 0, std::min(fw, m.width), std::min(fh, m.height), m.late());
  m.timer.end();
  if (!r) fmt::print(stderr, "roadlux renderer: {}\n", r.message());
}

}  // namespace roadlux::visual_server
