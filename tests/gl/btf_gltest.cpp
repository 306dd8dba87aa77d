// The BTF road material in the renderer (btf.glsl): every pixel of a flat patch against the CPU
// decoder (btf::Decoder) under known light and view; the Lambert known answers through the
// compression (sun and sky); the water layer; dry, wet and blended frames and what each uploads.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <numbers>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "../support/gl_test_context.hpp"
#include "../support/lamp_fixture.hpp"
#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/half.hpp"
#include "roadlux/btf/mesostructure.hpp"
#include "roadlux/btf/synth.hpp"
#include "roadlux/visual_server/btf_surface.hpp"
#include "roadlux/visual_server/renderer.hpp"

using namespace roadlux::visual_server;
using namespace roadlux::scenarios;
namespace fs = std::filesystem;
namespace btf = roadlux::btf;
constexpr double kDeg = std::numbers::pi / 180.0;

namespace {

fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("roadlux-btf-gl-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

// A material synthesised at size x size (UBO2003, spp 1, float values) and compressed with cmf.
std::string make_btfc(const std::string& material, int size, int clusters, const nlohmann::json& params = nlohmann::json::object()) {
  const std::string name = material + "-" + std::to_string(size) + "-" + std::to_string(clusters) + "-" +
                           std::to_string(std::hash<std::string>{}(params.dump()) % 100000);
  const std::string out = tmp(name + ".btfc").string();
  if (fs::exists(out)) return out;
  auto m = btf::make_material(material, params, 4 * size, 3, "test");
  EXPECT_TRUE(m) << m.message();
  btf::Btf b;
  b.header.width = b.header.height = size;
  b.header.lights = b.header.views = btf::ubo2003_directions();
  b.header.value_type = btf::ValueType::kFloat;
  b.header.provenance_json = nlohmann::json{{"tile_size_m", m->tile_size_m}, {"material", material}}.dump();
  btf::SynthOptions o;
  o.size = size;
  o.lights = o.views = btf::ubo2003_directions();
  o.spp = 1;
  o.seed = 3;
  o.water = &b.water;
  const auto ran = btf::synthesize(*m, o, [&](const float* v, size_t n) -> roadlux::Result<void> {
    b.values.insert(b.values.end(), v, v + n * 81 * 81 * 3);
    return {};
  });
  EXPECT_TRUE(ran) << ran.message();
  if (b.water.visibility.empty()) b.water = btf::WaterLayer{};
  const std::string src = tmp(name + ".btf").string();
  EXPECT_TRUE(btf::write_btf(src, b));
  btf::CompressOptions co;
  co.method = btf::Method::kCmf;
  co.clusters = clusters;
  auto c = btf::compress(src, co);
  EXPECT_TRUE(c) << c.message();
  EXPECT_TRUE(btf::write_btfc(out, *c));
  return out;
}

// source (a .btf) compressed with `method` at `param` components (pca, lpca) or clusters, and
// its water layer at `water_rank` (-1: the default).
std::string make_compressed(const std::string& source, btf::Method method, int param, int water_rank = -1) {
  const std::string out = tmp(fs::path(source).stem().string() + "-" + btf::method_name(method) + std::to_string(param) +
                              (water_rank >= 0 ? "-w" + std::to_string(water_rank) : "") + ".btfc")
                              .string();
  if (fs::exists(out)) return out;
  btf::CompressOptions o;
  o.method = method;
  o.components = o.clusters = param;
  if (water_rank >= 0) o.water_rank = water_rank, o.water_rank_given = true;
  auto c = btf::compress(source, o);
  EXPECT_TRUE(c) << c.message();
  EXPECT_TRUE(btf::write_btfc(out, *c));
  return out;
}

// A straight road from the origin, heading 0.3 rad (not along an axis, so a wrong tangent frame
// shows), with the given asphalt BTF and nothing but the sun unless sky is set.
constexpr double kHeading = 0.3;
SceneDescription btf_scene(const std::string& dry, const std::string& wet, bool sky) {
  SceneDescription s = builtin_scene();
  s.road_start_enu = {0.0, 0.0, 0.0};
  s.road_heading_rad = kHeading;
  s.segments = {{RoadSegment::Kind::kStraight, 200.0, 0.0}};
  s.materials[kAsphalt].btf.dry = dry;
  s.materials[kAsphalt].btf.wet = wet;
  s.sky_ambient = sky;
  return s;
}

glm::dvec3 road_t() { return {std::cos(kHeading), std::sin(kHeading), 0.0}; }
glm::dvec3 road_b() { return {-std::sin(kHeading), std::cos(kHeading), 0.0}; }
glm::dvec3 to_surface(const glm::dvec3& w) { return {glm::dot(w, road_t()), glm::dot(w, road_b()), w.z}; }
glm::dvec3 from_surface(const glm::dvec3& d) { return d.x * road_t() + d.y * road_b() + glm::dvec3(0, 0, d.z); }

// A parallel view of a 6 cm patch of the left lane at s = 60.02 m, looking along -wo (surface
// frame), with `up` chosen so that the image is never degenerate.
View patch_view(const glm::dvec3& wo_surface, double half_m = 0.03) {
  const glm::dvec3 centre = 60.02 * road_t() + 1.75 * road_b();
  const glm::dvec3 look = -glm::normalize(from_surface(wo_surface));
  const glm::dvec3 up0 = std::abs(look.z) > 0.99 ? road_t() : glm::dvec3(0, 0, 1);
  const glm::dvec3 left = glm::normalize(glm::cross(up0, look));
  const glm::dvec3 up = glm::cross(look, left);
  View v;
  v.world_from_vehicle = glm::dmat4(1.0);
  v.eye_point_vehicle = centre - 5.0 * look;
  v.vehicle_from_eye = glm::dmat3(look, left, up);
  v.orthographic = Orthographic{half_m, half_m, 50.0};
  return v;
}

Lighting sun_only(const glm::dvec3& wi_surface, double E) {
  Lighting l;
  l.daylight.sun_direction_enu = glm::normalize(from_surface(wi_surface));
  l.daylight.sun_illuminance_rgb = glm::dvec3(E);
  l.daylight.sun_illuminance_lx = E;
  l.daylight.horizontal_illuminance_lx = E;
  return l;
}

// Where pixel (i, j from the top) of a w x h frame meets the road plane z = 0.
glm::dvec3 road_point(const FrameInputs& in, int w, int h, int i, int j) {
  const glm::dmat4 eye_from_clip = glm::inverse(in.camera.clip_from_eye);
  const double x = (i + 0.5) / w * 2 - 1, y = (h - 1 - j + 0.5) / h * 2 - 1;
  const glm::dvec4 a = eye_from_clip * glm::dvec4(x, y, 0.75, 1.0), b = eye_from_clip * glm::dvec4(x, y, 0.25, 1.0);
  const glm::dvec3 pa = glm::dvec3(a) / a.w + in.camera.eye_world, pb = glm::dvec3(b) / b.w + in.camera.eye_world;
  const double t = pa.z / (pa.z - pb.z);
  return pa + t * (pb - pa);
}

// The texel of a road point (the tiling of surface_btf.vert/.frag, in double), or -1 within
// `margin` texels of a texel's edge (where float rounding may pick the neighbour).
long texel_of(const glm::dvec3& p, double tile_m, int n, double margin = 0.05) {
  const double u = glm::dot(p, road_t()) / tile_m, v = glm::dot(p, road_b()) / tile_m;
  // The tile instance's random offset (on by default), counted from the mesh tile's start (the
  // patch lies in the mesh tile that starts at s = 50 m).
  const double u_mesh = (glm::dot(p, road_t()) - 50.0) / tile_m;
  const glm::dvec2 off = btf_tile_offset(static_cast<int>(std::floor(u_mesh + 1e-9)), static_cast<int>(std::floor(v)), n, n);
  const double wu = u - std::floor(u) + off.x, wv = v - std::floor(v) + off.y;
  const double fu = (wu - std::floor(wu)) * n, fv = (wv - std::floor(wv)) * n;
  const double eu = fu - std::floor(fu), ev = fv - std::floor(fv);
  if (eu < margin || eu > 1 - margin || ev < margin || ev > 1 - margin) return -1;
  return static_cast<long>(std::floor(fv)) * n + static_cast<long>(std::floor(fu));
}

// What the shader computes: the candidates' weights (btf_surface.hpp) times the CPU decoder's
// sample pairs.
// A raw .btf as the renderer holds it (half floats), decoded as a btf::Decoder.
class RawDecoder final : public btf::Decoder {
 public:
  explicit RawDecoder(btf::Btf b) : b_(std::move(b)) {}
  void sample(size_t t, size_t l, size_t v, float rgb[3]) const override {
    for (int c = 0; c < 3; ++c) rgb[c] = btf::half_to_float(btf::float_to_half(b_.at(t, l, v, c)));
  }

 private:
  btf::Btf b_;
};

struct CpuTwin {
  btf::Compressed c;
  std::unique_ptr<btf::Decoder> dec;
  std::vector<uint16_t> lc, vc;
  // A .btfc (its decoder) or a .btf (its values rounded to half, as the renderer uploads them).
  explicit CpuTwin(const std::string& path) {
    if (fs::path(path).extension() == ".btf") {
      auto b = btf::read_btf(path);
      EXPECT_TRUE(b) << b.message();
      c.lights = b->header.lights, c.views = b->header.views;
      dec = std::make_unique<RawDecoder>(std::move(*b));
    } else {
      auto r = btf::read_btfc(path);
      EXPECT_TRUE(r) << r.message();
      c = std::move(*r);
      auto d = btf::Decoder::create(c);
      EXPECT_TRUE(d) << d.message();
      dec = std::move(*d);
    }
    lc = direction_candidates(c.lights);
    vc = direction_candidates(c.views);
  }
  btf::DirectionInterpolator::Weights weights(const std::vector<uint16_t>& cand, const std::vector<btf::Direction>& s,
                                              const glm::dvec3& d) const {
    const auto cell = direction_cell(d);
    return candidate_weights(s, &cand[(static_cast<size_t>(cell[1]) * kDirectionLookupSide + cell[0]) * kDirectionCandidates], d);
  }
  glm::dvec3 value(size_t texel, const glm::dvec3& wi, const glm::dvec3& wo) const {
    const auto wl = weights(lc, c.lights, wi), wv = weights(vc, c.views, wo);
    glm::dvec3 acc(0.0);
    for (int a = 0; a < wl.count; ++a)
      for (int b = 0; b < wv.count; ++b) {
        float s[3];
        dec->sample(texel, wl.index[a], wv.index[b], s);
        acc += static_cast<double>(wl.weight[a]) * wv.weight[b] * glm::dvec3(s[0], s[1], s[2]);
      }
    return acc;
  }
  double water(const btf::CompressedWater& w, size_t texel, const glm::dvec3& wo) const {
    const auto wv = weights(vc, c.views, wo);
    double x = 0;
    for (int b = 0; b < wv.count; ++b) x += wv.weight[b] * w.visibility(texel, wv.index[b]);
    return x;
  }
};

struct Compared {
  size_t pixels = 0;
  double worst_rel = 0;
};

// Renders and compares every pixel whose texel is unambiguous with expect(texel): relative to the
// expected value, or to 1e-6 of the light where the expected value is 0.
template <class Expect>
Compared compare_frame(Renderer& r, const FrameInputs& in, double tile_m, int n, double E, Expect&& expect) {
  auto done = r.render(in, true);
  EXPECT_TRUE(done) << done.message();
  const auto rgb = r.read_linear_rgb();
  const int w = r.width(), h = r.height();
  Compared out;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const long t = texel_of(road_point(in, w, h, i, j), tile_m, n);
      if (t < 0) continue;
      const glm::dvec3 want = expect(static_cast<size_t>(t));
      for (int c = 0; c < 3; ++c) {
        const double got = rgb[(static_cast<size_t>(j) * w + i) * 3 + c];
        const double err = want[c] > 0 ? std::abs(got - want[c]) / want[c] : std::abs(got) / (1e-6 * E);
        out.worst_rel = std::max(out.worst_rel, err);
      }
      ++out.pixels;
    }
  return out;
}

// A 96 x 96 frame of the patch lit by the sun alone, every pixel against the twin (the light
// and view directions as the frame has them, in the surface frame).
struct SunCase {
  glm::dvec3 wi, wo;
  const char* what;
};
struct SunPatch {
  Compared got;
  glm::dvec3 wi, wo;
};
SunPatch sun_patch(Renderer& r, const CpuTwin& twin, const SunCase& k, double tile, double E) {
  const FrameInputs in = frame_inputs(patch_view(k.wo), sun_only(k.wi, E), r.scene(), 96, 96);
  SunPatch out;
  out.wi = to_surface(in.daylight.sun_direction_enu);
  out.wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
  out.got = compare_frame(r, in, tile, 16, E, [&](size_t t) { return twin.value(t, out.wi, out.wo) * E; });
  return out;
}

// The driver on the right lane at s = 20 m, looking along the road from the scene's default
// eye point; and one frame of `r` with its PCA set's factors at 1/scale (0: per sample pair).
View driver_view_at_20m() {
  View view;
  view.world_from_vehicle = glm::dmat4(1.0);
  view.world_from_vehicle[0] = glm::dvec4(road_t(), 0.0);
  view.world_from_vehicle[1] = glm::dvec4(road_b(), 0.0);
  view.world_from_vehicle[3] = glm::dvec4(20.0 * road_t() + 1.75 * road_b(), 1.0);
  return view;
}
std::vector<float> frame_at_factor_scale(Renderer& r, const FrameInputs& in, int scale) {
  r.set_btf_factor_scale(scale);
  auto done = r.render(in, true);
  EXPECT_TRUE(done) << done.message();
  return r.read_linear_rgb();
}

// The bound of every pixel against the CPU: both sides multiply the same bytes and float scales;
// what differs is float rounding (about 1e-6 through a product of five factors and nine sums),
// GLSL's exp and atan (a few ulp) and the weights' float arithmetic near a sample (a_i of 1e-4
// rad gives 1/a_i of 1e4 with 1e-7 relative error). 1e-3 is 100 times that, and 1/4 of the
// smallest change one 8-bit step of any factor makes (1/255 of a value of 1 is 4e-3), so a wrong
// index, table row, cell or weight fails it.
constexpr double kGpuVsCpu = 1e-3;

}  // namespace

TEST(BtfGLTest, FlatPatchMatchesTheCpuDecoderAtAndBetweenSampleDirections) {
  ROADLUX_REQUIRE_GL(ctx, 96, 96);
  const std::string dry = make_btfc("asphalt-dry", 16, 8);
  auto made = Renderer::create(96, 96, btf_scene(dry, "", false));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  CpuTwin twin(dry);
  const double tile = 0.04, E = 50000;  // asphalt-dry's tile_size_m
  const auto sample = [](double th, double ph) { return btf::Direction{th, ph}.vector(); };
  const SunCase cases[] = {
      {sample(30, 60), sample(0, 0), "light and view on samples"},
      {sample(60, 195), sample(45, 18), "light and view on samples, grazing light"},
      {sample(37, 100), sample(0, 0), "light between samples"},
      {sample(52, 250), sample(22, 41), "light and view between samples"},
      {sample(75, 10), sample(68, 200), "both near the horizon"},
  };
  for (const SunCase& k : cases) {
    const auto [got, wi, wo] = sun_patch(r, twin, k, tile, E);
    EXPECT_GT(got.pixels, 2000u) << k.what;
    EXPECT_LT(got.worst_rel, kGpuVsCpu) << k.what;
    std::printf("%-45s %zu pixels, worst relative difference GPU vs CPU %.2e\n", k.what, got.pixels, got.worst_rel);
    // The twin is btf::DirectionInterpolator where the cell's candidates are the true 4 nearest:
    // on the samples, exactly.
    if (std::string(k.what).rfind("light and view on samples", 0) == 0) {
      const btf::DirectionInterpolator li(twin.c.lights), vi(twin.c.views);
      float s[3];
      btf::sample_between(*twin.dec, li, vi, 5, wi, wo, s);
      const glm::dvec3 t = twin.value(5, wi, wo);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(t[c], s[c], 1e-6 * std::max(1.0, double(s[c]))) << k.what;
    }
  }
  EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"BTF"}));
}

// Physics first: a Lambertian BTF (B = rho cos(theta_i) / pi) through cmf and the shader gives
// rho E cos / pi under the sun and rho E_sky / pi under the sky.
TEST(BtfGLTest, LambertianBtfGivesRhoEOverPiUnderSunAndSky) {
  ROADLUX_REQUIRE_GL(ctx, 48, 48);
  const double rho = 0.5;
  const std::string lam = make_btfc("lambert", 8, 4, {{"albedo", rho}, {"tile_size_m", 0.01}});
  auto made = Renderer::create(48, 48, btf_scene(lam, "", true));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  auto mean_luminance = [&](const FrameInputs& in) {
    EXPECT_TRUE(r.render(in, true));
    const auto rgb = r.read_linear_rgb();
    double sum = 0;
    for (size_t p = 0; p < rgb.size(); p += 3) sum += luminance({rgb[p], rgb[p + 1], rgb[p + 2]});
    return sum / (rgb.size() / 3);
  };
  // The sun alone (no sky), at sampled and unsampled elevations. The renderer adds nothing to
  // the decoded B (the first test holds it to the CPU decoder within 1e-3); what is left is the
  // compression's error on a Lambertian: the 8-bit steps, half a step of 1/255 of a factor's peak
  // each, 0.2 % of the value at normal incidence and 0.8 % at 75 deg (cos = 0.26), and cmf's H U V
  // product, which does not hold a separable cos(theta_i) exactly (its H varies with h). The
  // bound: 1 % to 60 deg, 3 % at 75 deg; measured below.
  for (double th : {0.0, 30.0, 45.0, 52.0, 60.0, 75.0}) {
    Lighting l = sun_only(btf::Direction{th, 33}.vector(), 10000);
    const FrameInputs in = frame_inputs(patch_view(btf::Direction{20, 0}.vector()), l, r.scene(), 48, 48);
    FrameInputs no_sky = in;
    no_sky.variant.bits &= ~uint32_t(kSkyAmbient);
    const double want = rho * 10000 * std::cos(th * kDeg) / std::numbers::pi;
    const double got = mean_luminance(no_sky);
    std::printf("Lambertian BTF, sun at %2.0f deg: %.2f cd/m2, rho E cos / pi = %.2f (%+.2f %%)\n", th, got, want, 100 * (got / want - 1));
    EXPECT_NEAR(got, want, (th > 60 ? 0.03 : 0.01) * want) << "sun at " << th << " deg";
  }
  // The sky alone: the product quadrature is exact for a Lambertian BTF.
  Lighting sky;
  sky.daylight.sun_direction_enu = {0, 0, -1};
  sky.daylight.sky_illuminance_lx = 8000;
  sky.daylight.horizontal_illuminance_lx = 8000;
  const FrameInputs in = frame_inputs(patch_view(btf::Direction{40, 100}.vector()), sky, r.scene(), 48, 48);
  ASSERT_TRUE(in.variant.has(kSkyAmbient));
  const double want = rho * 8000 / std::numbers::pi;
  const double got = mean_luminance(in);
  EXPECT_NEAR(got, want, 0.01 * want);
  std::printf("Lambertian BTF under the sky: %.2f cd/m2, rho E / pi = %.2f (%.2f %%)\n", got, want, 100 * (got / want - 1));
  // The textured Phong baseline of the same surface: its albedo map is pi B at the normal, rho
  // through cmf's 8-bit steps (0.2 %), and Phong without specular is Lambert: rho E cos / pi
  // under the sun and rho E_sky / pi under the sky (its (1 + n_z) / 2 is 1 on the level road).
  SceneDescription flat = btf_scene(lam, "", true);
  flat.materials[kAsphalt].specular = 0;
  ASSERT_TRUE(r.set_scene(flat));
  r.set_btf_textured_phong(true);
  const double sky_got = mean_luminance(in);
  EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"SKY_AMBIENT", "PHONG_TEXTURED"}));
  EXPECT_NEAR(sky_got, want, 0.01 * want);
  Lighting sun45 = sun_only(btf::Direction{45, 33}.vector(), 10000);
  FrameInputs sun_in = frame_inputs(patch_view(btf::Direction{20, 0}.vector()), sun45, r.scene(), 48, 48);
  sun_in.variant.bits &= ~uint32_t(kSkyAmbient);
  const double sun_want = rho * 10000 * std::cos(45 * kDeg) / std::numbers::pi, sun_got = mean_luminance(sun_in);
  EXPECT_NEAR(sun_got, sun_want, 0.01 * sun_want);
  std::printf("Textured Phong of the Lambertian BTF: sky %.2f cd/m2 (%+.2f %%), sun at 45 deg %.2f cd/m2 (%+.2f %%)\n", sky_got,
              100 * (sky_got / want - 1), sun_got, 100 * (sun_got / sun_want - 1));
  for (const std::string& line : r.materials_uploaded()) ADD_FAILURE() << "the textured baseline uploads no BTF set: " << line;
}

// The sky term, exact over the sampled lights (btf_surface.hpp btf_sky_table): every pixel
// against the CPU decoder's sum over the 81 light samples, up to grazing views (the driver sees
// the road at 85 to 89 deg). The product k V T_jk is the sum's own terms regrouped, so the bound
// is kGpuVsCpu's. (H and U taken apart, the first version, gave a 16 x 16 asphalt's mean within
// 4 % but put 7 times the light on the shipped asphalt's day view.)
TEST(BtfGLTest, SkyTermOnAsphaltEqualsTheSumOverEveryLightSample) {
  ROADLUX_REQUIRE_GL(ctx, 64, 64);
  const std::string dry = make_btfc("asphalt-dry", 16, 8);
  auto made = Renderer::create(64, 64, btf_scene(dry, "", true));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  r.set_btf_filter(BtfFilter::kNone);  // level 0: at grazing views the patch's footprint reaches level 2
  CpuTwin twin(dry);
  const std::vector<double> w = sky_quadrature_weights(twin.c.lights);
  const double E = 10000;
  for (const glm::dvec3 wo_in : {btf::Direction{0, 0}.vector(), btf::Direction{45, 18}.vector(), btf::Direction{70, 140}.vector(),
                                 btf::Direction{86, 200}.vector()}) {
    Lighting sky;
    sky.daylight.sun_direction_enu = {0, 0, -1};
    sky.daylight.sky_illuminance_lx = E;
    sky.daylight.horizontal_illuminance_lx = E;
    const FrameInputs in = frame_inputs(patch_view(wo_in), sky, r.scene(), 64, 64);
    const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
    const Compared got = compare_frame(r, in, 0.04, 16, E, [&](size_t t) {
      glm::dvec3 want(0.0);
      for (size_t l = 0; l < twin.c.lights.size(); ++l) want += twin.value(t, twin.c.lights[l].vector(), wo) * w[l] * E;
      return want;
    });
    std::printf("sky on asphalt, view theta %.0f deg: %zu pixels, worst relative difference to the 81-light sum %.2e\n",
                std::acos(wo.z) / kDeg, got.pixels, got.worst_rel);
    EXPECT_GT(got.pixels, 500u);
    EXPECT_LT(got.worst_rel, kGpuVsCpu);
  }
}

namespace {
// The wet set's total as the shader forms it: the BTF plus the water layer's closed-form lobe.
glm::dvec3 wet_total(const CpuTwin& twin, const btf::CompressedWater& w, size_t t, const glm::dvec3& wi, const glm::dvec3& wo,
                     double alpha, double delta) {
  const double lobe = btf::water_lobe_closed_form(wi, wo, btf::WaterLobe{w.params.ior, delta, alpha});
  return twin.value(t, wi, wo) + glm::dvec3(twin.water(w, t, wo) * lobe);
}
constexpr double kSunRadius = 0.004653;
}  // namespace

// The wet BTF with its water layer, alone (a film at least full_wet_film_mm) and blended with the
// dry one (a thinner film), every pixel against the CPU: decoder, interpolated visibility and
// btf::water_lobe_closed_form, near the sun's mirror direction where the layer dominates.
TEST(BtfGLTest, WetAndBlendedFramesMatchTheCpuWithTheWaterLayer) {
  ROADLUX_REQUIRE_GL(ctx, 64, 64);
  const std::string dry = make_btfc("asphalt-dry", 16, 8), wet = make_btfc("asphalt-wet", 16, 8);
  auto made = Renderer::create(64, 64, btf_scene(dry, wet, false));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  CpuTwin dry_twin(dry), wet_twin(wet);
  auto water = btf::water_of(wet_twin.c);
  ASSERT_TRUE(water && *water) << "the wet .btfc carries a water layer";
  const btf::CompressedWater& w = **water;
  const double E = 20000;
  struct Case {
    double film_mm, rain, weight;
    std::vector<std::string> variant;
  } cases[] = {
      {2.0, 0.0, 1.0, {"BTF", "BTF_WET"}},                    // calm deep film: the wet set alone
      {2.0, 10.0, 1.0, {"BTF", "BTF_WET"}},                   // rain roughens it
      {0.5, 4.0, 0.25 + 0.75 * 0.5, {"BTF", "BTF_WET", "BTF_BLEND"}},  // half the full film: blended
  };
  for (const Case& k : cases) {
    // The sun at 40 deg, the view 2 deg off its mirror direction, both off the samples' azimuths.
    const glm::dvec3 wi_in = btf::Direction{40, 10}.vector(), wo_in = btf::Direction{42, 191}.vector();
    FrameInputs in = frame_inputs(patch_view(wo_in), sun_only(wi_in, E), r.scene(), 64, 64);
    in.wetness = {true, k.film_mm * 1e-3, k.rain};
    ASSERT_NEAR(wet_weight(in.wetness, 1.0), k.weight, 1e-12);
    const glm::dvec3 wi = to_surface(in.daylight.sun_direction_enu);
    const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
    const double alpha = btf::water_alpha(k.rain, k.film_mm);
    double water_sum = 0, total_sum = 0;
    const Compared got = compare_frame(r, in, 0.04, 16, E, [&](size_t t) {
      const glm::dvec3 total = wet_total(wet_twin, w, t, wi, wo, alpha, kSunRadius);
      water_sum += luminance(total - wet_twin.value(t, wi, wo)), total_sum += luminance(total);
      return ((1 - k.weight) * dry_twin.value(t, wi, wo) + k.weight * total) * E;
    });
    EXPECT_GT(got.pixels, 1500u);
    EXPECT_LT(got.worst_rel, kGpuVsCpu) << "film " << k.film_mm << " mm, rain " << k.rain;
    const double water_share = water_sum / total_sum;
    EXPECT_GT(water_share, 0.5) << "the view is in the water's lobe: the layer holds most of the light";
    EXPECT_EQ(variant_names(r.last_variant()), k.variant);
    std::printf("wet, film %.1f mm, rain %.0f mm/h (alpha %.3f, weight %.3f): worst relative difference %.2e, water's share of the light %.0f %%\n",
                k.film_mm, k.rain, alpha, k.weight, got.worst_rel, 100 * water_share);
  }
}

// The shipped scene's combination: a PCA dry set drawn factored (BTF_FACTORED, factors at full
// resolution here) blended with the wet cmf set and its water layer. Every pixel against
// (1 - w) dry + w wet of the CPU twins (the factored sum clamped at 0, as the shader has it).
TEST(BtfGLTest, FactoredPcaDryBlendsWithTheWetCmfAsTheCpu) {
  ROADLUX_REQUIRE_GL(ctx, 64, 64);
  const std::string source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  const std::string dry = make_compressed(source, btf::Method::kPca, 4), wet = make_btfc("asphalt-wet", 16, 8);
  auto made = Renderer::create(64, 64, btf_scene(dry, wet, false));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  r.set_btf_factor_scale(1);
  CpuTwin dry_twin(dry), wet_twin(wet);
  auto water = btf::water_of(wet_twin.c);
  ASSERT_TRUE(water && *water);
  const btf::CompressedWater& w = **water;
  const double E = 20000, film_mm = 0.5, rain = 4.0;
  // The view 80 deg in azimuth from the sun's mirror direction, so that the dry set holds a
  // good share of the light.
  const glm::dvec3 wi_in = btf::Direction{40, 10}.vector(), wo_in = btf::Direction{42, 270}.vector();
  FrameInputs in = frame_inputs(patch_view(wo_in), sun_only(wi_in, E), r.scene(), 64, 64);
  in.wetness = {true, film_mm * 1e-3, rain};
  const double weight = wet_weight(in.wetness, 1.0);
  ASSERT_GT(weight, 0.1);
  ASSERT_LT(weight, 0.9);
  const glm::dvec3 wi = to_surface(in.daylight.sun_direction_enu);
  const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
  const double alpha = btf::water_alpha(rain, film_mm);
  double dry_sum = 0, total_sum = 0;
  const Compared got = compare_frame(r, in, 0.04, 16, E, [&](size_t t) {
    const glm::dvec3 d = (1 - weight) * glm::max(dry_twin.value(t, wi, wo), glm::dvec3(0.0));
    const glm::dvec3 total = d + weight * wet_total(wet_twin, w, t, wi, wo, alpha, kSunRadius);
    dry_sum += luminance(d), total_sum += luminance(total);
    return total * E;
  });
  EXPECT_GT(got.pixels, 1500u);
  EXPECT_LT(got.worst_rel, kGpuVsCpu);
  EXPECT_GT(dry_sum / total_sum, 0.3) << "the dry set's share of the light";
  const auto names = variant_names(r.last_variant());
  EXPECT_NE(std::find(names.begin(), names.end(), "BTF_BLEND"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "BTF_FACTORED"), names.end());
  std::printf("factored PCA dry blended with wet cmf (weight %.3f): worst relative difference %.2e over %zu pixels, dry share %.0f %%\n",
              weight, got.worst_rel, got.pixels, 100 * dry_sum / total_sum);
}

// A PCA wet set (BTF_WET_FACTORED): the factored sum over the sample pairs of its own
// coefficients and basis, clamped once as the shader clamps it, plus the water layer: its
// visibility from the view terms of the factors' pass (the mean and components interpolated
// between the view samples, then clamped once), times btf::water_lobe_closed_form per pixel
// under the sun, and the sky's mirror image F(cos theta_o) L_sky(theta_o); alone (a full film)
// and blended with a factored PCA dry set, factors at 1/1 and 1/4 (the patch's view is parallel,
// so the factors are the same at every pixel and 1/4 must give the same frame). Every pixel
// against the CPU, near the sun's mirror direction, where the water layer holds most of the
// light, and under the sky alone.
TEST(BtfGLTest, FactoredPcaWetMatchesTheCpuWithTheWaterLayer) {
  ROADLUX_REQUIRE_GL(ctx, 64, 64);
  const std::string dry_source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  const std::string wet_source = fs::path(make_btfc("asphalt-wet", 16, 8)).replace_extension(".btf").string();
  const std::string dry = make_compressed(dry_source, btf::Method::kPca, 4);
  // The default rank 2 (one layer of view terms), and rank 4 (the second layer read too).
  for (int rank : {2, 4}) {
  SCOPED_TRACE("water rank " + std::to_string(rank));
  const std::string wet = make_compressed(wet_source, btf::Method::kPca, 4, rank);
  auto made = Renderer::create(64, 64, btf_scene(dry, wet, true));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  CpuTwin dry_twin(dry), wet_twin(wet);
  auto water = btf::water_of(wet_twin.c);
  ASSERT_TRUE(water && *water) << "the PCA wet .btfc carries the source's water layer";
  const btf::CompressedWater& w = **water;
  ASSERT_EQ(w.rank, rank);
  // W at a texel: the components' sum interpolated over the view samples, clamped once.
  auto visibility = [&](size_t t, const glm::dvec3& wo) {
    const auto wv = wet_twin.weights(wet_twin.vc, wet_twin.c.views, wo);
    double x = 0;
    for (int b = 0; b < wv.count; ++b) {
      const size_t v = wv.index[b];
      double u = w.mean[v];
      for (int q = 0; q < w.rank; ++q)
        u += (double(w.coef_range[2 * q]) + double(w.coef_range[2 * q + 1]) * w.coef[t * static_cast<size_t>(w.rank) + static_cast<size_t>(q)]) *
             w.basis[static_cast<size_t>(q) * w.views + v];
      x += wv.weight[b] * u;
    }
    return std::clamp(x, 0.0, 1.0);
  };
  // The twins' linear sums at the interpolated directions (k = 4 components), clamped once.
  auto linear = [](const CpuTwin& twin, size_t t, const glm::dvec3& wi, const glm::dvec3& wo) {
    const uint16_t* co = reinterpret_cast<const uint16_t*>(twin.c.section("coefficients")->bytes.data());
    const uint16_t* ba = reinterpret_cast<const uint16_t*>(twin.c.section("basis")->bytes.data());
    const size_t L = twin.c.lights.size(), V = twin.c.views.size();
    const auto wl = twin.weights(twin.lc, twin.c.lights, wi), wv = twin.weights(twin.vc, twin.c.views, wo);
    glm::dvec3 acc(0.0);
    for (int a = 0; a < wl.count; ++a)
      for (int b = 0; b < wv.count; ++b)
        for (size_t c = 0; c < 4; ++c)
          for (int ch = 0; ch < 3; ++ch)
            acc[ch] += double(wl.weight[a]) * double(wv.weight[b]) * btf::half_to_float(co[t * 4 + c]) *
                       btf::half_to_float(ba[(c * L * V + static_cast<size_t>(wl.index[a]) * V + static_cast<size_t>(wv.index[b])) * 3 + ch]);
    return glm::max(acc, 0.0);
  };
  const double E = 20000;
  struct Case {
    double film_mm, rain;
    std::vector<std::string> variant;
  } cases[] = {
      {2.0, 10.0, {"BTF", "BTF_WET", "BTF_WET_FACTORED"}},                                             // the wet set alone
      {0.5, 4.0, {"BTF", "BTF_WET", "BTF_BLEND", "BTF_PCA", "BTF_FACTORED", "BTF_WET_FACTORED"}},  // both, factored
  };
  for (int scale : {1, 4}) {
    r.set_btf_factor_scale(scale);
    for (const Case& k : cases) {
      const glm::dvec3 wi_in = btf::Direction{40, 10}.vector(), wo_in = btf::Direction{42, 191}.vector();
      FrameInputs in = frame_inputs(patch_view(wo_in), sun_only(wi_in, E), r.scene(), 64, 64);
      in.variant.bits &= ~uint32_t(kSkyAmbient);
      in.wetness = {true, k.film_mm * 1e-3, k.rain};
      const double weight = wet_weight(in.wetness, 1.0);
      const glm::dvec3 wi = to_surface(in.daylight.sun_direction_enu);
      const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
      const double lobe = btf::water_lobe_closed_form(wi, wo, btf::WaterLobe{w.params.ior, kSunRadius, btf::water_alpha(k.rain, k.film_mm)});
      double water_sum = 0, total_sum = 0;
      const Compared got = compare_frame(r, in, 0.04, 16, E, [&](size_t t) {
        const glm::dvec3 layer(visibility(t, wo) * lobe);
        const glm::dvec3 total = (1 - weight) * linear(dry_twin, t, wi, wo) + weight * (linear(wet_twin, t, wi, wo) + layer);
        water_sum += weight * luminance(layer), total_sum += luminance(total);
        return total * E;
      });
      EXPECT_GT(got.pixels, 1500u);
      EXPECT_LT(got.worst_rel, kGpuVsCpu) << "scale " << scale << ", film " << k.film_mm << " mm";
      EXPECT_GT(water_sum / total_sum, 0.5) << "the view is in the water's lobe";
      EXPECT_EQ(variant_names(r.last_variant()), k.variant);
      std::printf("factored PCA wet (water rank %d) at 1/%d, film %.1f mm (weight %.3f): worst relative difference %.2e over %zu pixels, water's share %.0f %%\n",
                  rank, scale, k.film_mm, weight, got.worst_rel, got.pixels, 100 * water_sum / total_sum);
    }
    // The sky alone on the fully wet road, seen at 60 deg: each light sample's quadrature weight
    // times the linear sum, plus the water's mirror image of the sky.
    Lighting sky;
    sky.daylight.sun_direction_enu = {0, 0, -1};
    sky.daylight.sky_illuminance_lx = 8000;
    sky.daylight.horizontal_illuminance_lx = 8000;
    FrameInputs in = frame_inputs(patch_view(btf::Direction{60, 30}.vector()), sky, r.scene(), 64, 64);
    in.wetness = {true, 2e-3, 0.0};
    const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
    const std::vector<double> lw = sky_quadrature_weights(wet_twin.c.lights);
    const double mirror = btf::fresnel_dielectric(wo.z, w.params.ior) * sky_luminance_per_lux(wo.z);
    const uint16_t* co = reinterpret_cast<const uint16_t*>(wet_twin.c.section("coefficients")->bytes.data());
    const uint16_t* ba = reinterpret_cast<const uint16_t*>(wet_twin.c.section("basis")->bytes.data());
    const size_t L = wet_twin.c.lights.size(), V = wet_twin.c.views.size();
    const auto wv = wet_twin.weights(wet_twin.vc, wet_twin.c.views, wo);
    double water_sum = 0, total_sum = 0;
    const Compared got = compare_frame(r, in, 0.04, 16, 8000, [&](size_t t) {
      glm::dvec3 acc(0.0);
      for (int b = 0; b < wv.count; ++b)
        for (size_t l = 0; l < L; ++l)
          for (size_t c = 0; c < 4; ++c)
            for (int ch = 0; ch < 3; ++ch)
              acc[ch] += double(wv.weight[b]) * lw[l] * btf::half_to_float(co[t * 4 + c]) *
                         btf::half_to_float(ba[(c * L * V + l * V + static_cast<size_t>(wv.index[b])) * 3 + ch]);
      const double layer = visibility(t, wo) * mirror;
      water_sum += layer, total_sum += luminance(glm::max(acc, 0.0)) + layer;
      return (glm::max(acc, 0.0) + glm::dvec3(layer)) * 8000.0;
    });
    EXPECT_GT(got.pixels, 1500u);
    EXPECT_LT(got.worst_rel, kGpuVsCpu) << "scale " << scale << ", sky";
    EXPECT_GT(water_sum / total_sum, 0.05) << "the water's mirror image of the sky counts";
    std::printf("factored PCA wet (water rank %d) at 1/%d under the sky: worst relative difference %.2e over %zu pixels, water's share %.0f %%\n",
                rank, scale, got.worst_rel, got.pixels, 100 * water_sum / total_sum);
  }
  bool said = false;
  for (const std::string& line : r.materials_uploaded()) said = said || (line.find("wet") != std::string::npos && line.find("factored") != std::string::npos);
  EXPECT_TRUE(said) << "materials_uploaded says the wet set is drawn factored";
  }
}

// Leave out what the frame does not need: a dry frame uploads and decodes only the dry BTF, a
// fully wet one only the wet; the wet frame differs from the dry one.
TEST(BtfGLTest, EachFrameUploadsOnlyTheSetsItDraws) {
  ROADLUX_REQUIRE_GL(ctx, 32, 32);
  const std::string dry = make_btfc("asphalt-dry", 16, 8), wet = make_btfc("asphalt-wet", 16, 8);
  const glm::dvec3 wi = btf::Direction{40, 10}.vector(), wo = btf::Direction{40, 190}.vector();
  auto frame = [&](Renderer& r, bool is_wet, double film_mm) {
    FrameInputs in = frame_inputs(patch_view(wo), sun_only(wi, 20000), r.scene(), 32, 32);
    in.wetness = {is_wet, film_mm * 1e-3, 0.0};
    EXPECT_TRUE(r.render(in, true));
    return r.read_linear_rgb();
  };
  auto count = [](const std::vector<std::string>& lines, const char* what) {
    return std::count_if(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(what) != std::string::npos; });
  };
  {
    auto made = Renderer::create(32, 32, btf_scene(dry, wet, false));
    ASSERT_TRUE(made) << made.message();
    Renderer& r = **made;
    EXPECT_TRUE(r.materials_uploaded().empty()) << "nothing before the first frame";
    const auto a = frame(r, false, 0.0);
    EXPECT_EQ(r.materials_uploaded().size(), 1u);
    EXPECT_EQ(count(r.materials_uploaded(), "asphalt: dry"), 1);
    EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"BTF"}));
    const auto b = frame(r, true, 2.0);
    EXPECT_EQ(count(r.materials_uploaded(), "asphalt: wet"), 1);
    double diff = 0, sum = 0;
    for (size_t i = 0; i < a.size(); ++i) diff += std::abs(a[i] - b[i]), sum += a[i];
    EXPECT_GT(diff, 0.5 * sum) << "a wet frame in the water's lobe is not the dry frame";
  }
  {
    auto made = Renderer::create(32, 32, btf_scene(dry, wet, false));
    ASSERT_TRUE(made) << made.message();
    Renderer& r = **made;
    frame(r, true, 2.0);
    EXPECT_EQ(r.materials_uploaded().size(), 1u);
    EXPECT_EQ(count(r.materials_uploaded(), "asphalt: wet"), 1) << "a fully wet frame never uploads the dry BTF";
  }
}

// A scene naming a file the renderer cannot draw is refused with the key and the reason, and the
// renderer keeps its scene.
TEST(BtfGLTest, UnusableBtfFilesAreRefusedWithTheKey) {
  ROADLUX_REQUIRE_GL(ctx, 16, 16);
  const std::string dry = make_btfc("asphalt-dry", 16, 8), wet = make_btfc("asphalt-wet", 16, 8);
  auto made = Renderer::create(16, 16, btf_scene(dry, "", false));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  auto refused = [&](const SceneDescription& s, const char* what) {
    auto set = r.set_scene(s);
    ASSERT_FALSE(set);
    EXPECT_NE(set.message().find(what), std::string::npos) << set.message();
    EXPECT_EQ(r.scene().materials[kAsphalt].btf.dry, dry) << "the old scene stays";
  };
  refused(btf_scene(wet, "", false), "materials.asphalt.btf.dry");               // a water layer named dry
  refused(btf_scene(tmp("missing.btfc").string(), "", false), "missing.btfc");  // no such file
  // The wet role decodes a compressed BTF (cmf or pca; its water layer goes with it); raw is for
  // the dry role, and local PCA for none.
  const std::string source = fs::path(dry).replace_extension(".btf").string();  // make_btfc's source
  const std::string lpca = make_compressed(source, btf::Method::kLpca, 2);
  refused(btf_scene(lpca, "", false), "decodes cmf or pca");
  refused(btf_scene(dry, lpca, false), "decodes cmf or pca");
  refused(btf_scene(dry, source, false), "the wet role decodes a compressed BTF");
  refused(btf_scene(make_compressed(source, btf::Method::kPca, 17), "", false), "1 to 16");
  // An uncompressed BTF must be square with a power-of-two side (its mip levels).
  auto odd = btf::read_btf(source);
  ASSERT_TRUE(odd) << odd.message();
  odd->header.width = 12, odd->header.height = 12;
  odd->values.resize(144 * odd->header.values_per_texel());
  ASSERT_TRUE(btf::write_btf(tmp("odd.btf").string(), *odd));
  refused(btf_scene(tmp("odd.btf").string(), "", false), "power-of-two");
}

// The measurement paths (bench btf-render): the uncompressed BTF and PCA on the dry role, every
// pixel of the patch against the CPU (raw: the file's values rounded to half, as uploaded; pca:
// btf::Decoder), at and between sample directions, under the sun and under the sky (against the
// sum over every light sample, which both paths integrate exactly: they are linear).
TEST(BtfGLTest, RawAndPcaDrySetsMatchTheCpuAtAndBetweenSampleDirections) {
  ROADLUX_REQUIRE_GL(ctx, 96, 96);
  const std::string source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  const double tile = 0.04, E = 50000;
  const auto sample = [](double th, double ph) { return btf::Direction{th, ph}.vector(); };
  for (const auto& [path, variant] : {std::pair{source, "BTF_RAW"}, std::pair{make_compressed(source, btf::Method::kPca, 6), "BTF_PCA"}}) {
    auto made = Renderer::create(96, 96, btf_scene(path, "", false));
    ASSERT_TRUE(made) << made.message();
    Renderer& r = **made;
    r.set_btf_factor_scale(0);  // PCA decoded per sample pair, as btf::PcaDecoder does (the factored road: below)
    CpuTwin twin(path);
    const SunCase cases[] = {
        {sample(30, 60), sample(0, 0), "light and view on samples"},
        {sample(52, 250), sample(22, 41), "light and view between samples"},
        {sample(75, 10), sample(68, 200), "both near the horizon"},
    };
    for (const SunCase& k : cases) {
      const Compared got = sun_patch(r, twin, k, tile, E).got;
      EXPECT_GT(got.pixels, 2000u) << variant << ", " << k.what;
      EXPECT_LT(got.worst_rel, kGpuVsCpu) << variant << ", " << k.what;
      std::printf("%-8s %-36s %zu pixels, worst relative difference GPU vs CPU %.2e\n", variant, k.what, got.pixels, got.worst_rel);
    }
    EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"BTF", variant}));
    // The sky alone against sum_l B(x, l, v) w_l over every light sample of the CPU twin.
    Renderer& rs = **made;
    ASSERT_TRUE(rs.set_scene(btf_scene(path, "", true)));
    Lighting sky;
    sky.daylight.sun_direction_enu = {0, 0, -1};
    sky.daylight.sky_illuminance_lx = 8000;
    sky.daylight.horizontal_illuminance_lx = 8000;
    const glm::dvec3 view = sample(45, 0);
    const FrameInputs in = frame_inputs(patch_view(view), sky, rs.scene(), 96, 96);
    const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
    const std::vector<double> lw = sky_quadrature_weights(twin.c.lights);
    const auto wv = twin.weights(twin.vc, twin.c.views, wo);
    // PCA's sky is linear in the coefficients: sum_l w_l sum_c a_c e_c(l, v), without the per-pair
    // clamp at 0 that its decoder applies (clamping would cost every light sample a pixel).
    const bool pca = std::string(variant) == "BTF_PCA";
    const uint16_t* co = pca ? reinterpret_cast<const uint16_t*>(twin.c.section("coefficients")->bytes.data()) : nullptr;
    const uint16_t* ba = pca ? reinterpret_cast<const uint16_t*>(twin.c.section("basis")->bytes.data()) : nullptr;
    const size_t L = twin.c.lights.size(), V = twin.c.views.size();
    auto sky_sum = [&](size_t t, bool clamped) {
      glm::dvec3 acc(0.0);
      for (int b = 0; b < wv.count; ++b)
        for (size_t l = 0; l < L; ++l) {
          float v[3];
          twin.dec->sample(t, l, wv.index[b], v);
          if (pca && !clamped)
            for (int ch = 0; ch < 3; ++ch) {
              v[ch] = 0;
              for (size_t c = 0; c < 6; ++c)
                v[ch] += btf::half_to_float(co[t * 6 + c]) * btf::half_to_float(ba[(c * L * V + l * V + wv.index[b]) * 3 + ch]);
            }
          acc += wv.weight[b] * lw[l] * glm::dvec3(v[0], v[1], v[2]);
        }
      return acc * 8000.0;
    };
    const Compared got = compare_frame(rs, in, tile, 16, 8000, [&](size_t t) { return sky_sum(t, false); });
    EXPECT_GT(got.pixels, 2000u) << variant;
    EXPECT_LT(got.worst_rel, kGpuVsCpu) << variant << " sky";
    std::printf("%-8s %-36s %zu pixels, worst relative difference GPU vs CPU %.2e\n", variant, "sky", got.pixels, got.worst_rel);
    if (pca) {
      const Compared clamp = compare_frame(rs, in, tile, 16, 8000, [&](size_t t) { return sky_sum(t, true); });
      std::printf("%-8s %-36s worst relative difference to the clamped sum %.2e (PCA's negative values)\n", variant, "sky", clamp.worst_rel);
    }
  }
}


// The factored PCA road (BTF_FACTORED, btf.glsl): L = sum_c a_c(x) Gamma_c with the angular
// factors from a pass of their own. Under the sun and under the sky (directions the same over
// the patch) every pixel equals the CPU's linear sum sum_pairs w_a w_b sum_c a_c e_c(l_a, v_b)
// (clamped at 0 once, as the shader does) within kGpuVsCpu at every factor resolution (the
// factors are then the same everywhere: what is tested is the arithmetic, the layers and the
// groups), with 6 components (two groups of 4,
// the second half empty). Level 0 with the nearest texel (BtfFilter::kNone), as the CPU reads it.
TEST(BtfGLTest, FactoredPcaRoadEqualsTheLinearSumUnderSunAndSky) {
  ROADLUX_REQUIRE_GL(ctx, 96, 96);
  const std::string source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  const std::string path = make_compressed(source, btf::Method::kPca, 6);
  const double tile = 0.04;
  auto made = Renderer::create(96, 96, btf_scene(path, "", true));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  r.set_btf_filter(BtfFilter::kNone);
  CpuTwin twin(path);
  const uint16_t* co = reinterpret_cast<const uint16_t*>(twin.c.section("coefficients")->bytes.data());
  const uint16_t* ba = reinterpret_cast<const uint16_t*>(twin.c.section("basis")->bytes.data());
  const size_t L = twin.c.lights.size(), V = twin.c.views.size();
  auto linear = [&](size_t t, size_t l, size_t v) {
    glm::dvec3 acc(0.0);
    for (size_t c = 0; c < 6; ++c)
      for (int ch = 0; ch < 3; ++ch)
        acc[ch] += btf::half_to_float(co[t * 6 + c]) * btf::half_to_float(ba[(c * L * V + l * V + v) * 3 + ch]);
    return acc;
  };
  const auto sample = [](double th, double ph) { return btf::Direction{th, ph}.vector(); };
  const SunCase cases[] = {
      {sample(30, 60), sample(0, 0), "light and view on samples"},
      {sample(52, 250), sample(22, 41), "light and view between samples"},
      {sample(75, 10), sample(68, 200), "both near the horizon"},
  };
  for (int scale : {1, 4}) {
    r.set_btf_factor_scale(scale);
    for (const SunCase& k : cases) {
      const double E = 50000;
      FrameInputs in = frame_inputs(patch_view(k.wo), sun_only(k.wi, E), r.scene(), 96, 96);
      in.variant.bits &= ~uint32_t(kSkyAmbient);
      const glm::dvec3 wi = to_surface(in.daylight.sun_direction_enu), wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
      const auto wl = twin.weights(twin.lc, twin.c.lights, wi), wv = twin.weights(twin.vc, twin.c.views, wo);
      const Compared got = compare_frame(r, in, tile, 16, E, [&](size_t t) {
        glm::dvec3 acc(0.0);
        for (int a = 0; a < wl.count; ++a)
          for (int b = 0; b < wv.count; ++b) acc += double(wl.weight[a]) * double(wv.weight[b]) * linear(t, wl.index[a], wv.index[b]);
        return glm::max(acc, 0.0) * E;  // clamped once, as the shader does
      });
      EXPECT_GT(got.pixels, 2000u) << k.what;
      EXPECT_LT(got.worst_rel, kGpuVsCpu) << "scale " << scale << ", " << k.what;
      EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"BTF", "BTF_PCA", "BTF_FACTORED"}));
      std::printf("factored, 1/%d: %-36s %zu pixels, worst relative difference GPU vs CPU %.2e\n", scale, k.what, got.pixels, got.worst_rel);
    }
    Lighting sky;
    sky.daylight.sun_direction_enu = {0, 0, -1};
    sky.daylight.sky_illuminance_lx = 8000;
    sky.daylight.horizontal_illuminance_lx = 8000;
    const FrameInputs in = frame_inputs(patch_view(sample(45, 0)), sky, r.scene(), 96, 96);
    const glm::dvec3 wo = to_surface(-glm::dvec3(in.camera.world_from_eye[0]));
    const std::vector<double> lw = sky_quadrature_weights(twin.c.lights);
    const auto wv = twin.weights(twin.vc, twin.c.views, wo);
    const Compared got = compare_frame(r, in, tile, 16, 8000, [&](size_t t) {
      glm::dvec3 acc(0.0);
      for (int b = 0; b < wv.count; ++b)
        for (size_t l = 0; l < L; ++l) acc += double(wv.weight[b]) * lw[l] * linear(t, l, wv.index[b]);
      return glm::max(acc, 0.0) * 8000.0;
    });
    EXPECT_GT(got.pixels, 2000u);
    EXPECT_LT(got.worst_rel, kGpuVsCpu) << "scale " << scale << ", sky";
    std::printf("factored, 1/%d: %-36s %zu pixels, worst relative difference GPU vs CPU %.2e\n", scale, "sky", got.pixels, got.worst_rel);
  }
  bool said = false;
  for (const std::string& line : r.materials_uploaded()) said = said || line.find("factored") != std::string::npos;
  EXPECT_TRUE(said) << "materials_uploaded says the set is drawn factored";
}

namespace {

// The driver's view at 20 m pitched 4 deg down (the road under the low beams fills it).
View driver_view_pitched_down() {
  View view = driver_view_at_20m();
  const double pitch = 4.0 * std::numbers::pi / 180.0;
  view.vehicle_from_eye = glm::dmat3(glm::dvec3(std::cos(pitch), 0, -std::sin(pitch)), glm::dvec3(0, 1, 0),
                                     glm::dvec3(std::sin(pitch), 0, std::cos(pitch)));
  return view;
}

// Both low beams of the ego car and of an oncoming car 50 m ahead in the left lane.
std::vector<LampInput> low_beams_and_oncoming(const VehicleLamps& lamps, const View& view) {
  std::vector<LampInput> lit;
  glm::dmat4 oncoming(1.0);
  oncoming[0] = glm::dvec4(-road_t(), 0.0);
  oncoming[1] = glm::dvec4(-road_b(), 0.0);
  oncoming[3] = glm::dvec4(50.0 * road_t() + 1.75 * road_b(), 1.0);
  for (const auto& l : lamps.ego().lamps)
    if (l.id == 0 || l.id == 1) {
      lit.push_back(lamp_input(lamps, lamps.ego(), l, view.world_from_vehicle, 0.0, 1.0));
      lit.push_back(lamp_input(lamps, lamps.traffic(), l, oncoming, 0.0, 1.0));
    }
  return lit;
}

// A renderer of `scene` seen through an 11.25 deg field of view (the road under the beams of
// driver_view_pitched_down fills it), with the shipped lamps; null (and a failure) where it
// cannot be made.
std::unique_ptr<Renderer> beam_renderer(SceneDescription scene, const VehicleLamps& lamps, int w, int h) {
  scene.vertical_fov_rad = 11.25 * std::numbers::pi / 180.0;
  auto made = Renderer::create(w, h, scene);
  if (!made) {
    ADD_FAILURE() << made.message();
    return nullptr;
  }
  (*made)->set_lamps(lamps);
  return std::move(*made);
}

}  // namespace

// The factors at reduced resolution, where they do vary: the driver's view of the road at
// night under the shipped low beams, a PCA set of 1 component (its values never negative, so
// PCA's clamp at 0 never acts and the per-pair decode is the same sum), level 0 only. Every road
// pixel of the factored frame at 1/1, 1/4 and 1/8 against the per-pair decode: the beam's
// cut-off and 1/d^2 stay per pixel, so what differs is the angular factors taken at the
// factors' texel instead of the pixel and, at road edges, a neighbour texel's factors. (At
// 320 x 256 with the scene's 45 deg the pixel is 4 times the driver's, and 1/4 gave a p99 of
// 4.8 %: the test keeps the driver's pixel.)
TEST(BtfGLTest, FactoredRoadAtReducedResolutionFollowsThePerPairDecodeUnderLowBeams) {
  constexpr int kW = 320, kH = 256;
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  const std::string source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  const std::string path = make_compressed(source, btf::Method::kPca, 1);
  // The driver's pixel of a 1280 x 1024 frame (45 deg over 1024 rows): 11.25 deg over 256,
  // the eye pitched 4 deg down so that the view reaches from 6 m to the horizon.
  SceneDescription scene = btf_scene(path, "", false);
  // The shoulders share the lanes' file, so one factors' pass serves both (RoadPass::draw), and
  // their strips, a few pixels wide far off, need the outline band's texels.
  scene.materials[kShoulder].btf.dry = path;
  scene.vertical_fov_rad = 11.25 * std::numbers::pi / 180.0;
  // The same scene with marking paint as another PCA set: a second set's factors in the frame,
  // in their own layers of the same target, over the same cover (all the factored materials').
  SceneDescription marked = scene;
  const std::string paint = fs::path(make_btfc("marking-paint", 16, 8)).replace_extension(".btf").string();
  marked.materials[kMarking].btf.dry = make_compressed(paint, btf::Method::kPca, 1);
  // And with the same file as the wet set too (a PCA wet set without a water layer: W = 0):
  // a fully wet frame draws it factored from the wet set's tables (BTF_WET_FACTORED), a
  // blended one both sets, each from its own layers, mixed; either is the dry frame.
  SceneDescription wetted = scene;
  wetted.materials[kAsphalt].btf.wet = wetted.materials[kShoulder].btf.wet = path;
  auto made = Renderer::create(kW, kH, scene);
  ASSERT_TRUE(made) << made.message();
  auto made_marked = Renderer::create(kW, kH, marked);
  ASSERT_TRUE(made_marked) << made_marked.message();
  auto made_wet = Renderer::create(kW, kH, wetted);
  ASSERT_TRUE(made_wet) << made_wet.message();
  Renderer& r = **made;
  Renderer& rm = **made_marked;
  Renderer& rw = **made_wet;
  const VehicleLamps& lamps = roadlux::testing::shipped_lamps();
  for (Renderer* x : {&r, &rm, &rw}) {
    x->set_lamps(lamps);
    x->set_btf_filter(BtfFilter::kNone);
  }
  const View view = driver_view_pitched_down();
  FrameInputs in = frame_inputs(view, Lighting{}, r.scene(), kW, kH);
  std::vector<LampInput> lit;
  for (const auto& l : lamps.ego().lamps)
    if (l.id == 0 || l.id == 1) lit.push_back(lamp_input(lamps, lamps.ego(), l, view.world_from_vehicle, 0.0, 1.0));
  ASSERT_EQ(lit.size(), 2u);
  add_lamps(in, lit);
  auto frame = [&](int scale) { return frame_at_factor_scale(r, in, scale); };
  const std::vector<float> exact = frame(0);
  EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"HEADLAMPS", "BTF", "BTF_PCA"}));
  const std::vector<float> exact_marked = frame_at_factor_scale(rm, in, 0);
  double brightest = 0;
  for (size_t p = 0; p < exact.size(); p += 3) brightest = std::max(brightest, static_cast<double>(exact[p + 1]));
  ASSERT_GT(brightest, 0.1) << "the low beams light the road";
  // The markings' pixels: where the marked scene's decode differs from the Phong markings'.
  std::vector<bool> marking(exact.size() / 3, false);
  size_t markings = 0;
  for (size_t p = 1; p < exact.size(); p += 3)
    if (exact_marked[p] != exact[p] && exact_marked[p] >= 0.01 * brightest) marking[p / 3] = true, ++markings;
  ASSERT_GT(markings, 500u) << "the beams light the markings";
  // Median, p99 and worst of got against want over the pixels `use` keeps and lit above 1 % of
  // the brightest asphalt (darker ones are the beam's edge and the far road, where a relative
  // difference measures nothing).
  struct Stats {
    size_t pixels = 0;
    double median = 0, p99 = 0, worst = 0;
  };
  auto stats = [&](const std::vector<float>& got, const std::vector<float>& want, auto use) {
    std::vector<double> rel;
    for (size_t p = 1; p < want.size(); p += 3)
      if (use(p / 3) && want[p] >= 0.01 * brightest) rel.push_back(std::abs(got[p] - want[p]) / want[p]);
    Stats s;
    s.pixels = rel.size();
    if (rel.empty()) return s;
    std::sort(rel.begin(), rel.end());
    s.median = rel[rel.size() / 2], s.p99 = rel[rel.size() * 99 / 100], s.worst = rel.back();
    return s;
  };
  for (int scale : {1, 4, 8}) {
    const std::vector<float> got = frame(scale);
    EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"HEADLAMPS", "BTF", "BTF_PCA", "BTF_FACTORED"}));
    const Stats a = stats(got, exact, [](size_t) { return true; });
    std::printf("factored at 1/%d against the per-pair decode under low beams: %zu pixels, median %.2e, p99 %.2e, worst %.2e\n", scale,
                a.pixels, a.median, a.p99, a.worst);
    ASSERT_GT(a.pixels, 5000u);
    const std::vector<float> got_marked = frame_at_factor_scale(rm, in, scale);
    const Stats m = stats(got_marked, exact_marked, [&](size_t p) { return marking[p]; });
    const Stats rest = stats(got_marked, got, [&](size_t p) { return !marking[p]; });
    std::printf("  the markings (a second set): %zu pixels, median %.2e, p99 %.2e, worst %.2e; the rest against the first frame: worst %.2e\n",
                m.pixels, m.median, m.p99, m.worst, rest.worst);
    // The lanes and shoulders read their own layers: the same pixels as without the markings.
    EXPECT_EQ(rest.worst, 0.0) << "scale " << scale;
    for (double film_mm : {2.0, 0.5}) {
      FrameInputs wet_in = in;
      wet_in.wetness = {true, film_mm * 1e-3, 0.0};
      const std::vector<float> got_wet = frame_at_factor_scale(rw, wet_in, scale);
      const auto names = variant_names(rw.last_variant());
      EXPECT_NE(std::find(names.begin(), names.end(), "BTF_WET_FACTORED"), names.end());
      EXPECT_EQ(std::find(names.begin(), names.end(), "BTF_BLEND") != names.end(), film_mm < 1.0);
      // The same sums from other layers and programs: float rounding apart (the blend's two
      // weights), and 1e-5 is a hundredth of what a wrong lamp, group or layer would change.
      const Stats ws = stats(got_wet, got, [](size_t) { return true; });
      std::printf("  the same file as the wet set, film %.1f mm: %zu pixels, worst against the dry frame %.2e\n", film_mm, ws.pixels, ws.worst);
      EXPECT_GT(ws.pixels, 5000u);
      EXPECT_LT(ws.worst, 1e-5) << "scale " << scale << ", film " << film_mm << " mm";
    }
    if (scale == 1) {
      EXPECT_LT(a.worst, kGpuVsCpu);  // the same sum, regrouped
      EXPECT_LT(m.worst, kGpuVsCpu);
    } else {
      // The factors' texel is up to 0.09 deg (1/4) or 0.18 deg (1/8) of view from the pixel's
      // centre against a sample spacing of about 15 deg: measured median 3.0e-4 / 6.6e-4, p99
      // 9.7e-4 / 2.1e-3, worst 2.7e-3 / 4.5e-3 (2026-12-14, lanes and shoulders). The bounds
      // keep 2.5 times that; a wrong layer, lamp, group or texel gives tens of %, a factor left
      // at the pixel's block's neighbour a few %, and a texel the factors' pass did not write
      // (an outline band too narrow: it was, at 45 deg edges, in a first version) a black pixel,
      // a difference of 1.
      EXPECT_LT(a.median, 1.5e-3) << "scale " << scale;
      EXPECT_LT(a.p99, 5e-3) << "scale " << scale;
      EXPECT_LT(a.worst, 1.2e-2) << "scale " << scale;
      // The markings' factors are steeper: the beads retroreflect, so the sample pairs nearest
      // light = view (the lamps 0.6 m below the eye: 5 deg apart at 6 m) are far above their
      // neighbours, and the same shift of direction weighs more. Measured (2026-12-14) median
      // 1.3e-3 / 2.8e-3, p99 6.8e-3 / 1.5e-2, worst 7.5e-3 / 3.0e-2 at 1/4 / 1/8 (with a cover
      // of the markings' strips alone, mostly the band's edge values: 5.7e-3, 4.5e-2 and 5.2e-2
      // at 1/8), against a compression error of the shipped PCA marking paint of 0.72 (rel_rmse
      // against spp 16). The bounds keep 2.5 times that; a texel not written gives 1, the
      // lanes' factors read for the markings' 0.71. (Measured on the paint of bead_retro 0.3; the
      // paint calibrated to EN 1436 on 2026-12-15, a peak 17 times lower, passes the same bounds.)
      const double bound_median = scale == 4 ? 3.5e-3 : 7e-3, bound_p99 = scale == 4 ? 1.7e-2 : 4e-2, bound_worst = scale == 4 ? 2e-2 : 7.5e-2;
      EXPECT_LT(m.median, bound_median) << "scale " << scale;
      EXPECT_LT(m.p99, bound_p99) << "scale " << scale;
      EXPECT_LT(m.worst, bound_worst) << "scale " << scale;
    }
  }
  // Mip-mapped (trilinear, the default): the factored road reads the coefficients at the same
  // two texels and weight as the per-pair decode (btf_footprint), every level's offset in its
  // buffer included, so at 1/1 the sums again agree to float rounding.
  r.set_btf_filter(BtfFilter::kTrilinear);
  const std::vector<float> exact_mip = frame(0), factored_mip = frame(1);
  double worst_mip = 0;
  size_t counted = 0;
  for (size_t p = 1; p < exact_mip.size(); p += 3) {
    if (exact_mip[p] < 0.01 * brightest) continue;
    worst_mip = std::max(worst_mip, std::abs(static_cast<double>(factored_mip[p]) - exact_mip[p]) / exact_mip[p]);
    ++counted;
  }
  std::printf("factored at 1/1, trilinear, against the per-pair decode: %zu pixels, worst %.2e\n", counted, worst_mip);
  ASSERT_GT(counted, 5000u);
  EXPECT_LT(worst_mip, kGpuVsCpu);
}

// The water layer's reflection of headlamps on a factored PCA wet set (summed with each lamp's
// factors, factored()) against the same on a cmf wet set decoded per pixel (the lamps' loop):
// the ego's low beams and an oncoming car's 30 m ahead in the same lane, whose streak on the
// wet road the driver sees. The same acquisition compressed both ways with a rank-0 water
// layer (its mean over the views, within [0, 1], so that neither path's clamp acts and both
// have the same W), each frame less the same file's frame without its water layer: what is
// left is sum E W B_water on both sides. 1/1 factors, so the view terms are the pixel's.
TEST(BtfGLTest, FactoredWetWaterLayerUnderLowBeamsEqualsTheDecodedOne) {
  constexpr int kW = 320, kH = 256;
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  const std::string source = fs::path(make_btfc("asphalt-wet", 16, 8)).replace_extension(".btf").string();
  auto compressed = [&](btf::Method method, int param, bool water) {
    const std::string out = tmp(std::string("water0-") + btf::method_name(method) + (water ? "-w" : "-dry") + ".btfc").string();
    if (fs::exists(out)) return out;
    btf::CompressOptions o;
    o.method = method;
    o.components = o.clusters = param;
    o.water_rank = 0;
    o.water_rank_given = true;
    auto c = btf::compress(source, o);
    EXPECT_TRUE(c) << c.message();
    if (!water)
      std::erase_if(c->sections, [](const btf::Compressed::Section& x) { return x.name.rfind("water", 0) == 0; });
    EXPECT_TRUE(btf::write_btfc(out, *c));
    return out;
  };
  const VehicleLamps& lamps = roadlux::testing::shipped_lamps();
  const View view = driver_view_pitched_down();
  auto frame = [&](const std::string& wet, std::vector<std::string>* names) {
    auto made = beam_renderer(btf_scene("", wet, false), lamps, kW, kH);
    if (!made) return std::vector<float>();
    Renderer& r = *made;
    FrameInputs in = frame_inputs(view, Lighting{}, r.scene(), kW, kH);
    in.wetness = {true, 2e-3, 10.0};  // rain: alpha 0.09, a lobe the low beams reach
    add_lamps(in, low_beams_and_oncoming(lamps, view));
    std::vector<float> out = frame_at_factor_scale(r, in, 1);
    if (names) *names = variant_names(r.last_variant());
    return out;
  };
  std::vector<std::string> pca_names, cmf_names;
  const std::vector<float> pw = frame(compressed(btf::Method::kPca, 4, true), &pca_names), p0 = frame(compressed(btf::Method::kPca, 4, false), nullptr);
  const std::vector<float> cw = frame(compressed(btf::Method::kCmf, 8, true), &cmf_names), c0 = frame(compressed(btf::Method::kCmf, 8, false), nullptr);
  ASSERT_FALSE(pw.empty());
  for (const auto* f : {&p0, &cw, &c0}) ASSERT_EQ(f->size(), pw.size());
  EXPECT_NE(std::find(pca_names.begin(), pca_names.end(), "BTF_WET_FACTORED"), pca_names.end());
  EXPECT_EQ(std::find(cmf_names.begin(), cmf_names.end(), "BTF_WET_FACTORED"), cmf_names.end());
  double worst = 0, brightest = 0;
  size_t counted = 0;
  for (size_t p = 1; p < pw.size(); p += 3) {
    const double water_c = double(cw[p]) - c0[p], water_p = double(pw[p]) - p0[p];
    brightest = std::max(brightest, water_c);
    if (water_c < 0.05 * cw[p] || water_c <= 0) continue;  // the water holds at least 5 % of the pixel
    worst = std::max(worst, std::abs(water_p - water_c) / water_c);
    ++counted;
  }
  std::printf("the headlamps' water reflection, factored against decoded: %zu pixels, brightest %.3g cd/m2, worst relative difference %.2e\n",
              counted, brightest, worst);
  EXPECT_GT(brightest, 0.1) << "the oncoming lamps' reflection on the water is seen";
  EXPECT_GT(counted, 2000u);
  EXPECT_LT(worst, kGpuVsCpu);
}

// A blended frame of two factored PCA sets (dry and wet) under the low beams and the oncoming
// lamps draws both sets in one loop, each lamp's E formed once for both (surface_btf.frag
// factored_blend). Its every pixel must be (1 - w) times the dry set's frame plus w times the
// wet set's, each drawn alone by factored(): the same factors, coefficients and E, in another
// order of float sums. The wet frame is the same film with the scene's full_wet_film_mm at that
// film, so both wet frames share the water's roughness; w = 0.25 + 0.75 * 0.4 / 1.6 = 0.4375.
TEST(BtfGLTest, FactoredBlendOfTwoPcaSetsIsTheMixOfEachSetAlone) {
  constexpr int kW = 320, kH = 256;
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  const std::string dry_src = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  const std::string wet_src = fs::path(make_btfc("asphalt-wet", 16, 8)).replace_extension(".btf").string();
  const std::string dry = make_compressed(dry_src, btf::Method::kPca, 4), wet = make_compressed(wet_src, btf::Method::kPca, 4);
  const VehicleLamps& lamps = roadlux::testing::shipped_lamps();
  const View view = driver_view_pitched_down();
  constexpr double kFilmM = 0.4e-3, kW_blend = 0.25 + 0.75 * 0.4 / 1.6;
  auto frame = [&](bool wet_road, double full_wet_film_mm, std::vector<std::string>* names) {
    SceneDescription scene = btf_scene(dry, wet, false);
    scene.materials[kAsphalt].btf.full_wet_film_mm = full_wet_film_mm;
    auto made = beam_renderer(scene, lamps, kW, kH);
    if (!made) return std::vector<float>();
    Renderer& r = *made;
    FrameInputs in = frame_inputs(view, Lighting{}, r.scene(), kW, kH);
    if (wet_road) in.wetness = {true, kFilmM, 10.0};
    add_lamps(in, low_beams_and_oncoming(lamps, view));
    std::vector<float> out = frame_at_factor_scale(r, in, 8);
    *names = variant_names(r.last_variant());
    return out;
  };
  auto has = [](const std::vector<std::string>& names, const char* bit) { return std::find(names.begin(), names.end(), bit) != names.end(); };
  std::vector<std::string> nb, nd, nw;
  const std::vector<float> blend = frame(true, 1.6, &nb), d = frame(false, 1.6, &nd), w = frame(true, kFilmM * 1e3, &nw);
  ASSERT_FALSE(blend.empty());
  ASSERT_EQ(d.size(), blend.size());
  ASSERT_EQ(w.size(), blend.size());
  ASSERT_TRUE(has(nb, "BTF_BLEND") && has(nb, "BTF_FACTORED") && has(nb, "BTF_WET_FACTORED") && has(nb, "HEADLAMPS"));
  ASSERT_FALSE(has(nd, "BTF_WET"));
  ASSERT_TRUE(has(nw, "BTF_WET") && !has(nw, "BTF_BLEND"));
  double worst = 0, brightest = 0;
  size_t counted = 0;
  for (size_t i = 0; i < blend.size(); ++i) {
    const double want = (1.0 - kW_blend) * d[i] + kW_blend * w[i];
    brightest = std::max(brightest, want);
    if (want < 1e-3) continue;  // the sky's black and the road beyond the beams
    worst = std::max(worst, std::abs(blend[i] - want) / want);
    ++counted;
  }
  std::printf("blended factored sets against the mix of each alone: %zu values, brightest %.3g cd/m2, worst relative difference %.2e\n",
              counted, brightest, worst);
  EXPECT_GT(counted, 20000u);
  EXPECT_GT(brightest, 0.1);
  // Float sums in another order: a few 1e-7 of the pixel; a wrong layer, lamp or weight is 1e-2 or more.
  EXPECT_LT(worst, 1e-4);
}

// The factors' layers are bounded (RoadPass::kMaxFactorBytes, 64 MiB): 16 lamps and the sun
// with 16 components (204 layers) at 720 x 576 would need 85 MB at 1/4, so the frame forms its
// factors at 1/8 (21 MB) and draws exactly what the 1/8 setting draws.
TEST(BtfGLTest, FactoredRoadBoundsItsFactorsByCoarserResolution) {
  constexpr int kW = 720, kH = 576;
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  const std::string source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  auto made = Renderer::create(kW, kH, btf_scene(make_compressed(source, btf::Method::kPca, 16), "", false));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  const VehicleLamps& lamps = roadlux::testing::shipped_lamps();
  r.set_lamps(lamps);
  View view = driver_view_at_20m();
  FrameInputs in = frame_inputs(view, Lighting{}, r.scene(), kW, kH);
  std::vector<LampInput> lit;
  for (int copy = 0; copy < 8; ++copy)
    for (const auto& l : lamps.ego().lamps)
      if (l.id == 0 || l.id == 1) lit.push_back(lamp_input(lamps, lamps.ego(), l, view.world_from_vehicle, 0.5 * copy, 1.0));
  ASSERT_EQ(lit.size(), 16u);
  add_lamps(in, lit);
  auto frame = [&](int scale) { return frame_at_factor_scale(r, in, scale); };
  const std::vector<float> bounded = frame(4), eighth = frame(8);
  EXPECT_EQ(variant_names(r.last_variant()), (std::vector<std::string>{"HEADLAMPS", "BTF", "BTF_PCA", "BTF_FACTORED"}));
  double lit_pixels = 0, worst = 0;
  for (size_t p = 0; p < bounded.size(); ++p) {
    lit_pixels += eighth[p] > 0.01f;
    worst = std::max(worst, static_cast<double>(std::abs(bounded[p] - eighth[p])));
  }
  EXPECT_GT(lit_pixels, 10000.0) << "16 lamps light the road";
  EXPECT_EQ(worst, 0.0) << "the bounded 1/4 frame is the 1/8 frame";
  // And 1/2 itself is a different frame where the bound does not bite (2 lamps). (At this
  // frame's pixel, 0.078 deg, a factors' texel of at most RoadPass::kMaxFactorTexelRad holds
  // 1/8 at 1/4: below.)
  in.lamps.resize(2);
  const std::vector<float> two_half = frame(2), two_eighth = frame(8);
  double diff = 0;
  for (size_t p = 0; p < two_half.size(); ++p) diff = std::max(diff, static_cast<double>(std::abs(two_half[p] - two_eighth[p])));
  EXPECT_GT(diff, 0.0) << "with 2 lamps 1/2 is not coarsened";
}

// A factors' texel spans at most RoadPass::kMaxFactorTexelRad of view (0.35 deg): the 1/8
// setting draws 1/8 at the driver's pixel of a 1280 x 1024 frame (0.044 deg), and at a pixel
// 2.8 times as large (45 deg over 360 rows: the demo's) the frame 1/2 draws, where 1/4 would
// be a different one.
TEST(BtfGLTest, FactorsKeepTheirTexelWithinAnAngleOfView) {
  constexpr int kW = 320, kH = 256;
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  const std::string source = fs::path(make_btfc("asphalt-dry", 16, 8)).replace_extension(".btf").string();
  SceneDescription scene = btf_scene(make_compressed(source, btf::Method::kPca, 1), "", false);
  const VehicleLamps& lamps = roadlux::testing::shipped_lamps();
  auto frames = [&](double fov_deg, std::initializer_list<int> scales) {
    scene.vertical_fov_rad = fov_deg * std::numbers::pi / 180.0;
    auto made = Renderer::create(kW, kH, scene);
    EXPECT_TRUE(made) << made.message();
    Renderer& r = **made;
    r.set_lamps(lamps);
    View view = driver_view_at_20m();
    FrameInputs in = frame_inputs(view, Lighting{}, r.scene(), kW, kH);
    std::vector<LampInput> lit;
    for (const auto& l : lamps.ego().lamps)
      if (l.id == 0 || l.id == 1) lit.push_back(lamp_input(lamps, lamps.ego(), l, view.world_from_vehicle, 0.0, 1.0));
    add_lamps(in, lit);
    std::vector<std::vector<float>> out;
    for (int scale : scales) out.push_back(frame_at_factor_scale(r, in, scale));
    return out;
  };
  auto worst = [](const std::vector<float>& a, const std::vector<float>& b) {
    double w = 0;
    for (size_t p = 0; p < a.size(); ++p) w = std::max(w, static_cast<double>(std::abs(a[p] - b[p])));
    return w;
  };
  // The driver's pixel: 1/8 is its own frame, not 1/4's.
  const auto driver = frames(11.25, {8, 4});  // 45 deg / 1024 a pixel over 256 rows
  EXPECT_GT(worst(driver[0], driver[1]), 0.0) << "at the driver's pixel 1/8 is drawn at 1/8";
  // The demo's pixel (0.125 deg): 1/8 and 1/4 draw 1/2's frame.
  const auto demo = frames(0.125 * kH, {8, 4, 2, 1});
  EXPECT_EQ(worst(demo[0], demo[2]), 0.0) << "1/8 at a 0.125 deg pixel is 1/2";
  EXPECT_EQ(worst(demo[1], demo[2]), 0.0) << "1/4 at a 0.125 deg pixel is 1/2";
  EXPECT_GT(worst(demo[2], demo[3]), 0.0) << "and 1/2 is not 1/1";
}

// No visible repetition: a top-down view of 4 x 4 tiles, one pixel a texel, is periodic at the
// tile's period with plain tiling (autocorrelation near 1) and not with the random offsets.
TEST(BtfGLTest, RandomTileOffsetsRemoveThePeriod) {
  ROADLUX_REQUIRE_GL(ctx, 64, 64);
  const std::string dry = make_btfc("asphalt-dry", 16, 8);
  auto made = Renderer::create(64, 64, btf_scene(dry, "", false));
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  // 4 tiles of 0.04 m across 64 pixels: 1 pixel a texel (level 0).
  const FrameInputs in = frame_inputs(patch_view(btf::Direction{0, 0}.vector(), 0.08), sun_only(btf::Direction{40, 30}.vector(), 50000),
                                      r.scene(), 64, 64);
  double rho[2];
  for (int on = 0; on < 2; ++on) {
    r.set_btf_random_tiling(on == 1);
    ASSERT_TRUE(r.render(in, true));
    rho[on] = luminance_autocorrelation(r.read_linear_rgb(), 64, 64, 16);
  }
  std::printf("autocorrelation at the tile period: periodic %.3f, random offsets %.3f\n", rho[0], rho[1]);
  EXPECT_GT(rho[0], 0.8);
  EXPECT_LT(std::abs(rho[1]), 0.3);
}
