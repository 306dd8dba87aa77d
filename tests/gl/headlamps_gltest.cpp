// Headlamps in the renderer against the CPU photometry of headlamps/ (known answers): a flat
// white Lambertian road (rho = 1 everywhere, no sun, no sky) seen from straight above through
// a parallel projection, so each pixel's luminance gives the illuminance E = pi L / rho of
// one known road point.

#include <gtest/gtest.h>

#include <array>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>

#include "../support/gl_test_context.hpp"
#include "../support/lamp_fixture.hpp"
#include "roadlux/headlamps/lamp_set.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/visual_server/lamp_tiles.hpp"
#include "roadlux/visual_server/renderer.hpp"
#include "roadlux/visual_server/vehicle_lamps.hpp"

using namespace roadlux::visual_server;
using namespace roadlux::scenarios;
namespace hl = roadlux::headlamps;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

namespace {

SceneDescription white_scene() {
  SceneDescription s = builtin_scene();
  s.segments = {{RoadSegment::Kind::kStraight, 2000.0, 0.0}};  // along +x from the origin
  for (SurfaceMaterial& m : s.materials) m = {{1.0f, 1.0f, 1.0f}, 0.0f, 1.0f};
  s.sky_ambient = false;
  return s;
}

const VehicleLamps& lamps() { return roadlux::testing::shipped_lamps(); }

// A renderer of `scene` with the shipped lamps' tables uploaded; null (with the failure
// reported) when it cannot be made.
std::unique_ptr<Renderer> lit_renderer(int w, int h, const SceneDescription& scene) {
  auto made = Renderer::create(w, h, scene);
  if (!made) {
    ADD_FAILURE() << made.message();
    return nullptr;
  }
  (*made)->set_lamps(lamps());
  return std::move(*made);
}

// The top-down map: x (forward) from kX0 to kX1 over the image height, y over the width.
constexpr int kW = 240, kH = 800;
constexpr double kX0 = 5.0, kX1 = 105.0, kHalfY = 15.0;
constexpr double kEyeHeight = 50.0;

View top_down() {
  View v;
  v.world_from_vehicle = glm::dmat4(1.0);
  v.eye_point_vehicle = {0.5 * (kX0 + kX1), 0.0, kEyeHeight};
  // Eye x looks down, eye y = vehicle y, eye z = vehicle x (up in the image).
  v.vehicle_from_eye = glm::dmat3(glm::dvec3(0, 0, -1), glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0));
  v.orthographic = Orthographic{kHalfY, 0.5 * (kX1 - kX0), 200.0};
  return v;
}

// The road point under the centre of pixel (column i, row j from the top).
glm::dvec3 pixel_point(int i, int j) {
  const double ndc_x = 2.0 * (i + 0.5) / kW - 1.0, ndc_y = 1.0 - 2.0 * (j + 0.5) / kH;
  return {0.5 * (kX0 + kX1) + ndc_y * 0.5 * (kX1 - kX0), -ndc_x * kHalfY, 0.0};
}

struct Lit {
  const hl::MountedLamp* lamp;
  double levelling_deg = 0, dimming = 1;
};

// Rendered illuminance, lx, per pixel (row-major from the top), from E = pi Y / rho, rho = 1.
std::vector<double> render_illuminance(Renderer& r, const std::vector<Lit>& lit) {
  Lighting night;  // no sun, no sky: a zero Daylight
  FrameInputs in = frame_inputs(top_down(), night, r.scene(), kW, kH);
  std::vector<LampInput> li;
  for (const Lit& l : lit) li.push_back(lamp_input(lamps(), lamps().ego(), *l.lamp, glm::dmat4(1.0), l.levelling_deg, l.dimming));
  add_lamps(in, li);
  auto done = r.render(in, true);
  EXPECT_TRUE(done) << done.message();
  const auto rgb = r.read_linear_rgb();
  std::vector<double> e(static_cast<size_t>(kW) * kH);
  for (size_t p = 0; p < e.size(); ++p) e[p] = kPi * luminance({rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2]});
  return e;
}

double cpu_illuminance(const std::vector<Lit>& lit, const glm::dvec3& point, double extra_levelling = 0) {
  hl::LampSet set = lamps().ego();
  set.levelling_pitch_deg += extra_levelling;
  double e = 0;
  for (const Lit& l : lit) e += hl::surface_illuminance_from(set, *l.lamp, point, {0, 0, 1}) * l.dimming;
  return e;
}

const hl::MountedLamp& lamp(int id) {
  for (const auto& l : lamps().ego().lamps)
    if (l.id == id) return l;
  throw std::runtime_error("no such lamp");
}

// Elevation of the road point at distance x ahead seen from the lamp, deg (negative: down).
double elevation_deg(const hl::MountedLamp& l, double x) { return -std::atan2(l.position_m.z, x - l.position_m.x) / kDeg; }

// The cut-off along the road column at lateral y, as the elevation (seen from the lamp) where
// I falls fastest with the elevation (the UNECE locates the line by the steepest gradient; of
// log I, which for this logistic edge keeps steepening above it, so the inflection of I is
// used, the same for both models). The rendered intensity is the rendered illuminance with the geometry taken out exactly,
// I = E d^2 / cos(theta_i); the road's 1/x^3 falloff would otherwise outweigh the cut-off,
// which on the road at 65 m is only 0.01 deg per metre.
double cutoff_elevation(const std::vector<double>& e, double y, const hl::MountedLamp& l) {
  const int i = std::clamp(static_cast<int>((1.0 - y / kHalfY) * 0.5 * kW), 0, kW - 1);
  auto intensity = [&](int j) {
    const glm::dvec3 p = pixel_point(i, j), to_lamp = l.position_m - p;
    const double d = glm::length(to_lamp);
    return e[static_cast<size_t>(j) * kW + i] * d * d / (to_lamp.z / d);
  };
  double best = 0, at = std::nan("");
  for (int j = kH - 1; j > 0; --j) {  // near to far
    const double xa = pixel_point(i, j).x, xb = pixel_point(i, j - 1).x;
    const double ia = intensity(j), ib = intensity(j - 1);
    if (xa < 12) continue;
    const double slope = (ib - ia) / (elevation_deg(l, xb) - elevation_deg(l, xa));
    if (slope < best) best = slope, at = 0.5 * (elevation_deg(l, xa) + elevation_deg(l, xb));
  }
  return at;
}

// The same on the CPU model, by 0.001 deg steps of elevation.
double cpu_cutoff_elevation(const hl::MountedLamp& l, double y, double extra_levelling = 0) {
  hl::LampSet set = lamps().ego();
  set.levelling_pitch_deg += extra_levelling;
  auto intensity = [&](double el_deg) {
    const double x = l.position_m.x + l.position_m.z / std::tan(-el_deg * kDeg);
    return set.intensity_towards(l, {x, y, 0.0});
  };
  double best = 0, at = std::nan("");
  for (double el = -5.0; el < -0.3; el += 0.001) {
    const double a = intensity(el), b = intensity(el + 0.001);
    const double slope = (b - a) / 0.001;
    if (slope < best) best = slope, at = el + 0.0005;
  }
  return at;
}

}  // namespace

TEST(HeadlampsGLTest, RenderedIlluminanceEqualsTheCpuModelAwayFromTheCutOff) {
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  auto made = lit_renderer(kW, kH, white_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const std::vector<Lit> lit = {{&lamp(0)}};  // left low beam
  const auto e = render_illuminance(r, lit);
  // 200 lit road points (E >= 0.05 lx; the road's horizontal illuminance is a few lx at most
  // beyond 10 m, as light arrives at grazing incidence) where the model is smooth: it varies by less than 2 %
  // across the pixel's footprint (the cut-off and the 15 deg rise are excluded, since there a
  // pixel centre within a few millimetres of the CPU's point changes E by more than 1 %).
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> ui(0, kW - 1), uj(0, kH - 1);
  const double half = 0.5 * (kX1 - kX0) / kH;
  int checked = 0, tries = 0, dark = 0, rough = 0;
  double worst = 0;
  while (checked < 200 && ++tries < 200000) {
    const int i = ui(rng), j = uj(rng);
    const glm::dvec3 p = pixel_point(i, j);
    const double cpu = cpu_illuminance(lit, p);
    if (cpu < 0.05) { ++dark; continue; }
    double lo = cpu, hi = cpu;
    for (double dx : {-half, half})
      for (double dy : {-half, half}) {
        const double v = cpu_illuminance(lit, p + glm::dvec3(dx, dy, 0));
        lo = std::min(lo, v), hi = std::max(hi, v);
      }
    if (hi - lo > 0.02 * cpu) { ++rough; continue; }
    const double rel = std::abs(e[static_cast<size_t>(j) * kW + i] - cpu) / cpu;
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 0.01) << "at x " << p.x << " y " << p.y << ": rendered " << e[static_cast<size_t>(j) * kW + i]
                         << " lx, CPU " << cpu << " lx";
    ++checked;
  }
  EXPECT_EQ(checked, 200) << dark << " dark, " << rough << " rough of " << tries;
  RecordProperty("worst_relative_error", std::to_string(worst));
  std::printf("200 road points: worst relative error %.2e\n", worst);
}

TEST(HeadlampsGLTest, CutOffLiesWhereTheCpuModelPutsItAndLevellingMovesIt) {
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  auto made = lit_renderer(kW, kH, white_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const hl::MountedLamp& l = lamp(0);
  const double y = 1.2;  // just left of the lamp (y 0.65 m): the horizontal part of the cut-off
  const double gpu = cutoff_elevation(render_illuminance(r, {{&l}}), y, l);
  const double cpu = cpu_cutoff_elevation(l, y);
  ASSERT_TRUE(std::isfinite(gpu) && std::isfinite(cpu));
  EXPECT_NEAR(gpu, cpu, 0.05);
  EXPECT_NEAR(cpu, -0.57, 0.05);  // the generated beam's cut-off (generate.hpp)
  // Levelling 1 deg down moves the cut-off 1 deg down on the road.
  const double gpu_down = cutoff_elevation(render_illuminance(r, {{&l, 1.0}}), y, l);
  ASSERT_TRUE(std::isfinite(gpu_down));
  EXPECT_NEAR(gpu_down - gpu, -1.0, 0.05);
  EXPECT_NEAR(gpu_down, cpu_cutoff_elevation(l, y, 1.0), 0.05);
  std::printf("cut-off at y = %.1f m: rendered %.4f deg, CPU %.4f deg; levelled 1 deg down: rendered %.4f deg\n", y, gpu, cpu,
              gpu_down);
}

TEST(HeadlampsGLTest, TwoLampsAddAndDimmingScales) {
  ROADLUX_REQUIRE_GL(ctx, kW, kH);
  auto made = lit_renderer(kW, kH, white_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const auto a = render_illuminance(r, {{&lamp(0)}});
  const auto b = render_illuminance(r, {{&lamp(1)}});
  const auto both = render_illuminance(r, {{&lamp(0)}, {&lamp(1)}});
  const auto dimmed = render_illuminance(r, {{&lamp(0), 0.0, 0.5}});
  double max_e = 0;
  for (size_t p = 0; p < a.size(); ++p) max_e = std::max(max_e, both[p]);
  ASSERT_GT(max_e, 10.0);
  size_t bad_sum = 0, bad_dim = 0;
  for (size_t p = 0; p < a.size(); ++p) {
    // Float sums in a different order: 1e-5 relative.
    bad_sum += std::abs(both[p] - (a[p] + b[p])) > 1e-5 * both[p] + 1e-7 * max_e;
    bad_dim += std::abs(dimmed[p] - 0.5 * a[p]) > 1e-6 * a[p] + 1e-7 * max_e;
  }
  EXPECT_EQ(bad_sum, 0u);
  EXPECT_EQ(bad_dim, 0u);
}

TEST(HeadlampsGLTest, StiffLampsStayFinite) {
  // A lamp 1 cm above the road (incidence near 90 deg around it) and a lamp pointing at the
  // camera from 0.5 m: every pixel finite.
  constexpr int w = 160, h = 120;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  auto made = lit_renderer(w, h, white_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  View driver;
  driver.eye_point_vehicle = {1.5, 0.37, 1.2};
  Lighting night;
  FrameInputs in = frame_inputs(driver, night, r.scene(), w, h);
  hl::MountedLamp low = lamp(0);
  low.position_m = {4.0, 0.0, 0.01};
  hl::MountedLamp facing = lamp(2);
  facing.position_m = {2.0, 0.37, 1.2};  // 0.5 m in front of the eye
  facing.yaw_deg = 0;
  LampInput towards_eye = lamp_input(lamps(), lamps().ego(), facing, glm::dmat4(1.0), 0.0, 1.0);
  towards_eye.world_from_lamp = glm::dmat3(glm::dvec3(-1, 0, 0), glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1));
  add_lamps(in, {lamp_input(lamps(), lamps().ego(), low, glm::dmat4(1.0), 0.0, 1.0), towards_eye});
  auto done = r.render(in, true);
  ASSERT_TRUE(done) << done.message();
  const auto rgb = r.read_linear_rgb();
  size_t bad = 0;
  double peak = 0;
  for (float v : rgb) {
    bad += !std::isfinite(v) || v < 0;
    peak = std::max(peak, double(v));
  }
  EXPECT_EQ(bad, 0u);
  EXPECT_GT(peak, 1e3);  // the 1 cm lamp lights the road under it brightly
}

namespace {

SceneDescription black_scene() {
  SceneDescription s = white_scene();
  for (SurfaceMaterial& m : s.materials) m = {{0.0f, 0.0f, 0.0f}, 0.0f, 1.0f};
  return s;
}

// A source in view, along `dir` (unit, world) from the eye, at distance d, giving E at the eye.
GlareSource source_at(const FrameInputs& in, glm::dvec3 dir, double d, double e_lx) {
  GlareSource g;
  g.position_world = in.camera.eye_world + d * dir;
  g.e_eye_lx = e_lx;
  g.distance_m = d;
  g.in_view = true;
  return g;
}

// The unit world direction through the centre of pixel (i, j from the top).
glm::dvec3 pixel_direction(const FrameInputs& in, int i, int j, int w, int h) {
  const glm::dmat4 inv = glm::inverse(in.camera.clip_from_eye);
  const glm::dvec4 q = inv * glm::dvec4(2.0 * (i + 0.5) / w - 1.0, 1.0 - 2.0 * (j + 0.5) / h, 1.0, 1.0);
  return glm::normalize(glm::dvec3(q) / q.w);
}

// A renderer of the black scene: everything it shows is glare.
std::unique_ptr<Renderer> black_renderer(int w, int h) {
  auto made = Renderer::create(w, h, black_scene());
  EXPECT_TRUE(made) << made.message();
  return made ? std::move(*made) : nullptr;
}

}  // namespace

TEST(GlareGLTest, VeilAtTheViewCentreFollowsCie146) {
  constexpr int w = 160, h = 120;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  const SceneDescription scene = black_scene();
  auto made = black_renderer(w, h);
  ASSERT_TRUE(made);
  Renderer& r = *made;
  View driver;
  Lighting night;
  for (double theta_deg : {1.0, 5.0, 20.0}) {
    FrameInputs in = frame_inputs(driver, night, scene, w, h);
    const int ci = w / 2, cj = h / 2;
    const glm::dvec3 centre = pixel_direction(in, ci, cj, w, h);
    // The source theta to the left of the centre pixel's direction, at 80 m, 2 lx at the eye.
    const double t = theta_deg * kDeg;
    const glm::dvec3 left = glm::normalize(glm::cross(glm::dvec3(0, 0, 1), centre));
    in.glare_sources = {source_at(in, std::cos(t) * centre + std::sin(t) * left, 80.0, 2.0)};
    in.variant = filter_variant(Variant{in.variant.bits | kGlare});
    ASSERT_TRUE(r.render(in, true));
    const auto rgb = r.read_linear_rgb();
    const double got = luminance({rgb[(static_cast<size_t>(cj) * w + ci) * 3], rgb[(static_cast<size_t>(cj) * w + ci) * 3 + 1],
                                  rgb[(static_cast<size_t>(cj) * w + ci) * 3 + 2]});
    const double want = 2.0 * cie146_veil_per_lux(theta_deg, scene.observer_age_years, scene.eye_pigmentation);
    EXPECT_NEAR(got, want, 0.01 * want) << "theta " << theta_deg << " deg";
    std::printf("veil at %g deg: rendered %.5g cd/m2, CIE 146 %.5g cd/m2\n", theta_deg, got, want);
  }
}

// The veil is drawn in two parts (glare.glsl): a far part at 1/4 resolution, added upsampled,
// and each source's near part at full resolution over a rectangle. Every pixel of a 640 x 512
// frame with three sources above the horizon (one near the corner, two 1.5 deg apart) must
// follow the CIE equation's sum within 1 %: glare.glsl bounds the far part's interpolation
// error by 0.5 % at the split angle (and less beyond). The sources' own pixels are left out
// (their image).
TEST(GlareGLTest, GlareVeilSplitFollowsCie146OverTheWholeFrame) {
  constexpr int w = 640, h = 512;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  const SceneDescription scene = black_scene();
  auto made = black_renderer(w, h);
  ASSERT_TRUE(made);
  Renderer& r = *made;
  View driver;
  Lighting night;
  FrameInputs in = frame_inputs(driver, night, scene, w, h);
  const std::array<std::array<int, 2>, 3> px = {{{20, 15}, {320, 200}, {354, 200}}};
  const std::array<double, 3> e = {0.5, 2.0, 1.0};
  std::vector<glm::dvec3> dirs;
  for (size_t k = 0; k < px.size(); ++k) {
    dirs.push_back(pixel_direction(in, px[k][0], px[k][1], w, h));
    in.glare_sources.push_back(source_at(in, dirs.back(), 100.0, e[k]));
  }
  in.variant = filter_variant(Variant{in.variant.bits | kGlare});
  ASSERT_TRUE(r.render(in, true));
  const auto rgb = r.read_linear_rgb();
  double worst = 0, sum = 0;
  size_t n = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      bool source_pixel = false;
      for (const auto& p : px) source_pixel |= p[0] == i && p[1] == j;
      if (source_pixel) continue;
      const glm::dvec3 d = pixel_direction(in, i, j, w, h);
      double want = 0;
      for (size_t k = 0; k < dirs.size(); ++k) {
        const double theta = 2.0 * std::asin(std::min(0.5 * glm::length(d - dirs[k]), 1.0)) / kDeg;
        want += e[k] * cie146_veil_per_lux(theta, scene.observer_age_years, scene.eye_pigmentation);
      }
      const size_t o = (static_cast<size_t>(j) * w + i) * 3;
      const double got = luminance({rgb[o], rgb[o + 1], rgb[o + 2]});
      const double rel = std::abs(got - want) / want;
      worst = std::max(worst, rel);
      sum += rel;
      ++n;
    }
  std::printf("veil over %zu pixels: relative error mean %.2e, worst %.2e\n", n, sum / n, worst);
  EXPECT_LT(worst, 0.01);
}

TEST(GlareGLTest, AnOccludedLampAddsNothing) {
  constexpr int w = 160, h = 120;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  const SceneDescription scene = black_scene();
  auto made = black_renderer(w, h);
  ASSERT_TRUE(made);
  Renderer& r = *made;
  View driver;  // at the origin looking east, eye 1.2 m high
  Lighting night;
  auto peak = [&](bool occluded) {
    FrameInputs in = frame_inputs(driver, night, scene, w, h);
    in.glare_sources = {source_at(in, glm::dvec3(in.camera.world_from_eye[0]), 60.0, 1.0)};
    if (occluded) {  // a (black) vehicle 20 m ahead, across the line of sight
      TrafficBody b;
      b.world_from_vehicle[3] = glm::dvec4(20.0, 0.37, 0.0, 1.0);
      in.traffic.push_back(b);
    }
    in.variant = filter_variant(Variant{in.variant.bits | kGlare});
    EXPECT_TRUE(r.render(in, true));
    double m = 0;
    for (float v : r.read_linear_rgb()) m = std::max(m, double(v));
    return m;
  };
  EXPECT_GT(peak(false), 1e3);  // the veil next to the source and the source's own image
  EXPECT_EQ(peak(true), 0.0);
}

#include "roadlux/visual_server/airlight.hpp"

namespace {

// The single-scattering integral along a ray for any intensity function of the lamp-frame
// direction (midpoint rule on a fine non-uniform grid around the closest approach).
template <class Intensity>
double scattered_along(double beta, const glm::dvec3& lamp, const glm::dmat3& world_from_lamp, const glm::dvec3& dir,
                       double ray_len, Intensity&& intensity) {
  const double tc = glm::dot(lamp, dir), h = std::max(glm::length(lamp - tc * dir), 1e-6);
  // In theta (x = tc + h tan theta) the integrand is smooth: 20000 midpoints.
  const double ta = std::atan(-tc / h), tb = std::atan((ray_len - tc) / h);
  const int n = 20000;
  double s = 0;
  for (int k = 0; k < n; ++k) {
    const double th = ta + (tb - ta) * (k + 0.5) / n;
    const double x = tc + h * std::tan(th);
    const glm::dvec3 to_lamp = lamp - x * dir;
    const double d = glm::length(to_lamp);
    s += intensity(glm::transpose(world_from_lamp) * (-to_lamp / d)) * std::exp(-beta * (x + d));
  }
  return beta / (4.0 * kPi * h) * (tb - ta) / n * s;
}

double pixel_y(const std::vector<float>& rgb, int w, int i, int j) {
  const float* p = &rgb[(static_cast<size_t>(j) * w + i) * 3];
  return luminance({p[0], p[1], p[2]});
}

}  // namespace

TEST(AirlightGLTest, TrafficLampAirlightFollowsTheAnalyticModel) {
  constexpr int w = 160, h = 120;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  SceneDescription scene = black_scene();
  auto made = lit_renderer(w, h, scene);
  ASSERT_TRUE(made);
  Renderer& r = *made;
  r.set_airlight_target(w, h);  // every pixel evaluated: compared pixel by pixel
  View driver;
  for (double visibility : {30.0, 100.0, 1000.0}) {
    Lighting fog;  // night: no daylight, so the fog's own airlight is 0
    fog.fog_visibility_m = visibility;
    FrameInputs in = frame_inputs(driver, fog, scene, w, h);
    // An oncoming lamp 40 m ahead, 3 m left, 0.65 m high; 1000 cd towards the eye.
    hl::MountedLamp l = lamp(0);
    l.position_m = {41.5, 3.37, 0.65};
    LampInput li = lamp_input(lamps(), lamps().ego(), l, glm::dmat4(1.0), 0.0, 1.0);
    li.ego = false;
    li.intensity_towards_eye_cd = 1000.0;
    add_lamps(in, {li});
    in.variant = filter_variant(Variant{in.variant.bits | kHeadlampAirlight});
    ASSERT_TRUE(in.variant.has(kHeadlampAirlight));
    ASSERT_TRUE(r.render(in, true));
    const auto rgb = r.read_linear_rgb();
    // Sky pixels above the horizon around the lamp: the ray runs to the fog layer's top.
    const AirlightTable table = make_airlight_table(kAirlightTableS, kAirlightTableV);
    const glm::dvec3 lamp_rel = li.position_world - in.camera.eye_world;
    std::vector<double> rel;
    for (int j = 5; j < h / 2 - 3; j += 7)
      for (int i = 5; i < w; i += 11) {
        const glm::dvec3 dir = pixel_direction(in, i, j, w, h);
        const double gamma = std::acos(std::clamp(glm::dot(dir, glm::normalize(lamp_rel)), -1.0, 1.0));
        const double ray = kFogLayerDepthM / std::max(dir.z, 1e-3);
        const double beta = kKoschmiederContrastLog / visibility;
        const double want = point_airlight_quadrature(beta, 1000.0, glm::length(lamp_rel), gamma, ray);
        if (want < 1e-6) continue;
        rel.push_back(std::abs(pixel_y(rgb, w, i, j) - want) / want);
      }
    ASSERT_GT(rel.size(), 50u);
    std::sort(rel.begin(), rel.end());
    const double med = rel[rel.size() / 2], p95 = rel[static_cast<size_t>(0.95 * (rel.size() - 1))];
    std::printf("V %g m: %zu sky pixels, rendered against quadrature: median %.2e, p95 %.2e\n", visibility, rel.size(), med, p95);
    EXPECT_LT(med, 0.01);
    EXPECT_LT(p95, 0.03);
  }
}

TEST(AirlightGLTest, EgoBeamAirlightFollowsTheIntensityTable) {
  constexpr int w = 160, h = 120;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  SceneDescription scene = black_scene();
  auto made = lit_renderer(w, h, scene);
  ASSERT_TRUE(made);
  Renderer& r = *made;
  r.set_airlight_target(w, h);  // every pixel marched: compared pixel by pixel
  r.set_airlight_samples(64);
  View driver;
  Lighting fog;
  fog.fog_visibility_m = 100.0;
  FrameInputs in = frame_inputs(driver, fog, scene, w, h);
  const hl::MountedLamp& l = lamp(0);
  const LampInput li = lamp_input(lamps(), lamps().ego(), l, glm::dmat4(1.0), 0.0, 1.0);
  add_lamps(in, {li});
  ASSERT_TRUE(in.variant.has(kHeadlampAirlight));
  ASSERT_TRUE(r.render(in, true));
  const auto rgb = r.read_linear_rgb();
  const double beta = kKoschmiederContrastLog / 100.0;
  const glm::dvec3 lamp_rel = li.position_world - in.camera.eye_world;
  std::vector<double> rel;
  double brightest = 0;
  for (int j = 3; j < h / 2 - 2; j += 5)  // sky pixels: the ray ends at the fog layer's top
    for (int i = 3; i < w; i += 7) {
      const glm::dvec3 dir = pixel_direction(in, i, j, w, h);
      const double ray = kFogLayerDepthM / std::max(dir.z, 1e-3);
      const double want = scattered_along(beta, lamp_rel, li.world_from_lamp, dir, ray,
                                          [&](const glm::dvec3& d) { return l.photometry->intensity(d); });
      brightest = std::max(brightest, want);
      if (want < 1e-3) continue;
      rel.push_back(std::abs(pixel_y(rgb, w, i, j) - want) / want);
    }
  ASSERT_GT(rel.size(), 50u);
  std::sort(rel.begin(), rel.end());
  const double med = rel[rel.size() / 2], p95 = rel[static_cast<size_t>(0.95 * (rel.size() - 1))];
  std::printf("ego low beam, V 100 m: %zu sky pixels (brightest %.3g cd/m2), 64 samples against quadrature: median %.2e, p95 %.2e\n",
              rel.size(), brightest, med, p95);
  EXPECT_LT(med, 0.01);
  EXPECT_LT(p95, 0.03);
}

namespace {
// A night (sun 17 deg below the horizon) with the ego at x on the right lane, both low beams on,
// and oncoming vehicles at `vehicles` (x, y; facing -x) with their lamps on.
roadlux::v1::FrameState night_state(double ego_x, std::optional<double> fog, const std::vector<glm::dvec2>& vehicles) {
  roadlux::v1::FrameState s;
  roadlux::protocol::set_pose({ego_x, -1.75, 0}, {0, 0, 0}, s.mutable_ego_pose());
  s.mutable_sun()->mutable_direction()->set_azimuth_rad(4.7);
  s.mutable_sun()->mutable_direction()->set_elevation_rad(-0.3);
  if (fog) s.mutable_weather()->set_fog_visibility_m(*fog);
  for (uint32_t u : {0u, 1u}) {
    auto* l = s.add_headlamps();
    l->set_id(u);
    l->set_on(true);
  }
  for (size_t i = 0; i < vehicles.size(); ++i) {
    auto* t = s.add_traffic();
    t->set_id(static_cast<uint32_t>(i + 1));
    t->set_lamps_on(true);
    roadlux::protocol::set_pose({vehicles[i].x, vehicles[i].y, 0}, {kPi, 0, 0}, t->mutable_pose());
  }
  return s;
}
}  // namespace

TEST(HeadlampsGLTest, StiffNightsStayFinite) {
  // V = 1 m and unlimited, 200 oncoming vehicles with lamps, a vehicle's lamps 0.5 m from the
  // eye: every pixel finite and non-negative, and the dynamic range of one frame above 1e5.
  constexpr int w = 160, h = 120;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  auto made = lit_renderer(w, h, white_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  auto state = [](std::optional<double> fog, int vehicles, double first_x) {
    std::vector<glm::dvec2> at;
    for (int i = 0; i < vehicles; ++i) at.emplace_back(first_x + 6.0 * i, i == 0 ? -1.75 : 1.75);
    return night_state(0.0, fog, at);
  };
  struct Case {
    const char* name;
    std::optional<double> fog;
    int vehicles;
    double first_x;
  };
  for (const Case& c : {Case{"V 1 m", 1.0, 4, 30.0}, Case{"unlimited", std::nullopt, 4, 30.0}, Case{"200 vehicles", 150.0, 200, 30.0},
                        Case{"lamp 0.5 m from the eye", std::nullopt, 0, 0.0}}) {
    FrameInputs in = frame_inputs_from_state(state(c.fog, c.vehicles, c.first_x), r.scene(), lamps(), w, h);
    if (c.vehicles == 0) {  // a 20 000 cd lamp 0.5 m straight ahead, facing the eye: 80 klx at the eye
      GlareSource g = source_at(in, glm::dvec3(in.camera.world_from_eye[0]), 0.5, 20000.0 / 0.25);
      in.glare_sources = {g};
      in.variant = filter_variant(Variant{in.variant.bits | kGlare});
    }
    auto done = r.render(in, true);
    ASSERT_TRUE(done) << c.name << ": " << done.message();
    const auto rgb = r.read_linear_rgb();
    size_t bad = 0;
    double lo = 1e30, hi = 0;
    for (float v : rgb) {
      bad += !std::isfinite(v) || v < 0;
      if (v > 0) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
    }
    EXPECT_EQ(bad, 0u) << c.name;
    if (std::string(c.name) == "lamp 0.5 m from the eye") {
      EXPECT_GT(hi / lo, 1e5) << c.name;
    }
  }
}

TEST(HeadlampsGLTest, TileListsChangeNoPixelByMoreThanTheirBound) {
  // The built-in road at night (its Phong markings, verge and ground), two low beams and four
  // oncoming vehicles 55-235 m ahead, fog V = 100 m: the frame with the lamps' tile lists and the
  // one with every lamp on every pixel differ nowhere by more than the threshold times the lamps
  // (each lamp a tile leaves out gives its pixels less than the threshold), and the lists do
  // leave lamps out. At a 100 times coarser threshold more is left out and the difference grows,
  // still within its bound.
  constexpr int w = 320, h = 256;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  auto made = lit_renderer(w, h, builtin_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const FrameInputs in = frame_inputs_from_state(night_state(50.0, 100.0, {{110, 1.75}, {170, 1.75}, {230, 1.75}, {290, 1.75}}),
                                                 r.scene(), lamps(), w, h);
  ASSERT_EQ(in.lamps.size(), 10u);
  auto frame = [&](double threshold, double* kept) {
    r.set_lamp_cull_threshold(threshold);
    auto done = r.render(in, true);
    EXPECT_TRUE(done) << done.message();
    *kept = r.lamp_tile_fraction();
    return r.read_linear_rgb();
  };
  double kept_all = 0, kept = 0, kept_coarse = 0;
  const auto all = frame(0.0, &kept_all);
  const auto listed = frame(kDefaultLampCullCdM2, &kept);
  const auto coarse = frame(100 * kDefaultLampCullCdM2, &kept_coarse);
  EXPECT_EQ(kept_all, 1.0);
  EXPECT_LT(kept, 0.8);
  EXPECT_LT(kept_coarse, kept);
  double most = 0, most_coarse = 0, brightest = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    most = std::max(most, std::abs(double(listed[i]) - all[i]));
    most_coarse = std::max(most_coarse, std::abs(double(coarse[i]) - all[i]));
    brightest = std::max(brightest, double(all[i]));
  }
  EXPECT_GT(brightest, 1.0);  // the beams light the road
  EXPECT_LE(most, 10 * kDefaultLampCullCdM2);
  EXPECT_LE(most_coarse, 10 * 100 * kDefaultLampCullCdM2);
  EXPECT_GT(most_coarse, most);
  RecordProperty("max_abs_diff_cd_m2", std::to_string(most));
  RecordProperty("pairs_kept", std::to_string(kept));
}

// The airlight tests' night (fog V = 100 m, two oncoming vehicles: airlight and glare), and
// that frame with the airlight or the glare code left out.
namespace {
FrameInputs airlight_night(const Renderer& r, int w, int h) {
  return frame_inputs_from_state(night_state(50.0, 100.0, {{110, 1.75}, {170, 1.75}}), r.scene(), lamps(), w, h);
}
FrameInputs night_with(FrameInputs f, bool airlight, bool glare) {
  if (!airlight) f.variant.bits &= ~uint32_t(kHeadlampAirlight);
  if (!glare) f.variant.bits &= ~uint32_t(kGlare);
  return f;
}
}  // namespace

TEST(AirlightGLTest, AirlightAddsTheSameWhetherGlareTakesItsComposite) {
  // The airlight a frame gains with glare on equals what it gains with glare off, pixel by
  // pixel (both are added late: LateAdd).
  constexpr int w = 320, h = 256;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  auto made = lit_renderer(w, h, builtin_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const FrameInputs in = airlight_night(r, w, h);
  ASSERT_TRUE(in.variant.has(kHeadlampAirlight) && in.variant.has(kGlare));
  auto frame = [&](bool airlight, bool glare) {
    auto done = r.render(night_with(in, airlight, glare), true);
    EXPECT_TRUE(done) << done.message();
    return r.read_linear_rgb();
  };
  const auto both = frame(true, true), glare_only = frame(false, true), airlight_only = frame(true, false), neither = frame(false, false);
  double most = 0, gained = 0;
  for (size_t i = 0; i < both.size(); ++i) {
    const double with_glare = double(both[i]) - glare_only[i], without = double(airlight_only[i]) - neither[i];
    most = std::max(most, std::abs(with_glare - without) / std::max(1.0, std::abs(double(both[i]))));
    gained = std::max(gained, without);
  }
  EXPECT_GT(gained, 0.01);  // the airlight shows
  EXPECT_LT(most, 1e-5);    // float rounding of the sums (relative to the pixel, at least 1 cd/m2)
}

TEST(AirlightGLTest, ShownFrameAddsWhatTheFrameLeftAsTheHdrReadBackHasIt) {
  // A night frame leaves its airlight and its glare veil's far part to be added late: the tone
  // map adds them as it reads (a shown frame never blends them into the float target), and
  // read_linear_rgb blends them into the HDR colour first. Both must show the same frame: the
  // display bytes before the read-back equal those after it, where the tone map reads the
  // blended colour and adds nothing, for each combination of airlight and glare.
  constexpr int w = 320, h = 256;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  auto made = lit_renderer(w, h, builtin_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const FrameInputs in = airlight_night(r, w, h);
  std::vector<float> neither;
  for (int combo = 0; combo < 4; ++combo) {
    const bool airlight = (combo & 1) != 0, glare = (combo & 2) != 0;
    ASSERT_TRUE(r.render(night_with(in, airlight, glare), true));
    const std::vector<uint8_t> shown = r.read_display_rgba8();
    const std::vector<float> hdr = r.read_linear_rgb();
    const std::vector<uint8_t> after = r.read_display_rgba8();
    EXPECT_EQ(shown, after) << "airlight " << airlight << ", glare " << glare;
    EXPECT_EQ(hdr, r.read_linear_rgb()) << "a second read-back must not add it again";
    if (combo == 0) {
      neither = hdr;
    } else {
      double added = 0;  // what the late parts add at the brightest pixel
      for (size_t i = 0; i < hdr.size(); ++i) added = std::max(added, double(hdr[i]) - neither[i]);
      EXPECT_GT(added, 0.01) << "airlight " << airlight << ", glare " << glare;
    }
  }
  // Remaking the airlight's target between a frame and its read-back keeps that frame's airlight.
  ASSERT_TRUE(r.render(in, true));
  const std::vector<float> before = r.read_linear_rgb();
  ASSERT_TRUE(r.render(in, true));
  const auto [aw, ah] = Renderer::default_airlight_target(w, h);
  r.set_airlight_target(aw, ah);
  EXPECT_EQ(r.read_linear_rgb(), before);
}

TEST(AirlightGLTest, DefaultMarchTargetLosesLessThanSquareTexels) {
  // The march's default target (Renderer::default_airlight_target: 128 rows, texels four times
  // as wide as tall) upsampled, against the march at every pixel with the same samples, on the
  // airlight tests' night (the ego beams' cut-off and two oncoming vehicles' lamps): it loses
  // less than square texels of as many texels (the shape it replaced) and far less than a
  // target a quarter as fine each way.
  constexpr int w = 320, h = 256;
  ROADLUX_REQUIRE_GL(ctx, w, h);
  EXPECT_EQ(Renderer::default_airlight_target(1280, 1024), std::make_pair(40, 128));
  EXPECT_EQ(Renderer::default_airlight_target(640, 512), std::make_pair(40, 128));
  EXPECT_EQ(Renderer::default_airlight_target(1920, 1080), std::make_pair(57, 128));
  EXPECT_EQ(Renderer::default_airlight_target(64, 48), std::make_pair(16, 48));  // never more rows than the frame
  EXPECT_EQ(Renderer::default_airlight_target(1, 1), std::make_pair(1, 1));
  auto made = lit_renderer(w, h, builtin_scene());
  ASSERT_TRUE(made);
  Renderer& r = *made;
  const FrameInputs in = airlight_night(r, w, h);
  auto airlight = [&](int tw, int th) {  // the frame with its airlight less the frame without
    r.set_airlight_target(tw, th);
    EXPECT_EQ(r.airlight_target(), std::make_pair(tw, th));
    EXPECT_TRUE(r.render(in, true));
    std::vector<float> with = r.read_linear_rgb();
    EXPECT_TRUE(r.render(night_with(in, false, true), true));
    const std::vector<float> without = r.read_linear_rgb();
    for (size_t i = 0; i < with.size(); ++i) with[i] -= without[i];
    return with;
  };
  const std::vector<float> full = airlight(w, h);
  double brightest = 0;
  for (float v : full) brightest = std::max(brightest, double(v));
  // Median and p95 of the per-channel relative error where the airlight is above 1e-3 of its
  // peak (below, float rounding of the difference of two frames is most of it).
  auto errors = [&](int tw, int th) {
    const std::vector<float> got = airlight(tw, th);
    std::vector<double> rel;
    for (size_t i = 0; i < full.size(); ++i)
      if (full[i] > 1e-3 * brightest) rel.push_back(std::abs(double(got[i]) - full[i]) / full[i]);
    if (rel.empty()) return std::make_pair(HUGE_VAL, HUGE_VAL);  // no airlight: fails every comparison below
    std::sort(rel.begin(), rel.end());
    return std::make_pair(rel[rel.size() / 2], rel[static_cast<size_t>(0.95 * (rel.size() - 1))]);
  };
  const auto [dw, dh] = Renderer::default_airlight_target(w, h);
  ASSERT_EQ(dw * dh, 80 * 64);
  const auto [med, p95] = errors(dw, dh);
  const auto [square_med, square_p95] = errors(80, 64);
  const auto [coarse_med, coarse_p95] = errors(dw / 4, dh / 4);
  std::printf("airlight upsampled against every pixel marched: %dx%d median %.2e, p95 %.2e; 80x64 %.2e, %.2e; %dx%d %.2e, %.2e\n", dw, dh,
              med, p95, square_med, square_p95, dw / 4, dh / 4, coarse_med, coarse_p95);
  EXPECT_LT(med, square_med);
  EXPECT_LT(p95, square_p95);
  EXPECT_GT(coarse_med, 4 * med);  // the measure sees resolution
}
