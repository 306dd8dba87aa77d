// Renderer tests against closed forms, then golden images. Need a GL context (llvmpipe here).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>

#include "../support/gl_test_context.hpp"
#include "../support/image_metrics.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/visual_server/image_io.hpp"
#include "roadlux/visual_server/renderer.hpp"
#include "../../visual_server/src/passes/passes.hpp"   // white-box: a tile's screen rectangle
#include "../../visual_server/src/program_cache.hpp"  // white-box: shader error messages

// After the protobuf headers: OpenImageIO's byte-swap macros break protobuf's port.h.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

using namespace roadlux::visual_server;
using namespace roadlux::scenarios;
namespace pr = roadlux::protocol;
constexpr double kDeg = std::numbers::pi / 180.0;

namespace {

SceneDescription test_scene(float albedo, bool sky_ambient) {
  SceneDescription s = builtin_scene();
  s.segments = {{RoadSegment::Kind::kStraight, 2000.0, 0.0}};
  s.materials[kAsphalt] = {{albedo, albedo, albedo}, 0.0f, 1.0f};  // pure Lambert
  s.sky_ambient = sky_ambient;
  return s;
}

// The eye 1.2 m above the right lane, looking straight down (pitch +90 deg = nose down).
View looking_down() {
  View v;
  roadlux::v1::Pose pose;
  // The eye at the vehicle origin: pitched nose-down, the vehicle's z axis points along world x.
  pr::set_pose({100.0, -1.75, 1.2}, {0.0, 90 * kDeg, 0.0}, &pose);
  v.world_from_vehicle = pr::matrix_from_pose(pose);
  v.eye_point_vehicle = {0.0, 0.0, 0.0};
  return v;
}

View driver(double yaw_deg) {
  View v;
  roadlux::v1::Pose pose;
  pr::set_pose({50.0, -1.75, 0.0}, {yaw_deg * kDeg, 0.0, 0.0}, &pose);
  v.world_from_vehicle = pr::matrix_from_pose(pose);
  v.eye_point_vehicle = {1.5, 0.37, 1.2};
  return v;
}

// Mean luminance Y of the central 4x4 pixels.
double centre_luminance(Renderer& r) {
  const auto rgb = r.read_linear_rgb();
  double sum = 0;
  for (int y = r.height() / 2 - 2; y < r.height() / 2 + 2; ++y)
    for (int x = r.width() / 2 - 2; x < r.width() / 2 + 2; ++x) {
      const float* p = &rgb[(static_cast<size_t>(y) * r.width() + x) * 3];
      sum += luminance({p[0], p[1], p[2]});
    }
  return sum / 16.0;
}

}  // namespace

TEST(RendererGLTest, LambertianRoadUnderTheSunGivesRhoEcosOverPi) {
  ROADLUX_REQUIRE_GL(ctx, 64, 48);
  const float rho = 0.3f;
  auto r_made = Renderer::create(64, 48, test_scene(rho, false));
  ASSERT_TRUE(r_made) << r_made.message();
  auto& r = *r_made;
  for (double el : {1.0, 10.0, 30.0, 60.0, 89.0}) {
    for (double az : {0.0, 135.0, 270.0}) {
      Lighting light;
      light.daylight = clear_sky_daylight({az * kDeg, el * kDeg});
      r->render(looking_down(), light);
      const double expected = rho * light.daylight.sun_illuminance_lx * std::sin(el * kDeg) / std::numbers::pi;
      // 1 %: the float32 framebuffer and float shader arithmetic are good to ~1e-6; the bound
      // is the acceptance tolerance.
      EXPECT_NEAR(centre_luminance(*r), expected, 0.01 * expected) << "elevation " << el << " azimuth " << az;
    }
  }
}

TEST(RendererGLTest, UniformSkyAloneGivesRhoEOverPi) {
  ROADLUX_REQUIRE_GL(ctx, 64, 48);
  const float rho = 0.5f;
  auto r_made = Renderer::create(64, 48, test_scene(rho, true));
  ASSERT_TRUE(r_made) << r_made.message();
  auto& r = *r_made;
  Lighting light;
  light.daylight = clear_sky_daylight({0.0, -3 * kDeg});  // twilight: sky light only, no sun
  ASSERT_EQ(light.daylight.sun_illuminance_lx, 0.0);
  r->render(looking_down(), light);
  const double expected = rho * light.daylight.sky_illuminance_lx / std::numbers::pi;
  EXPECT_NEAR(centre_luminance(*r), expected, 0.01 * expected);
}

TEST(RendererGLTest, FogTransmittanceFollowsKoschmieder) {
  ROADLUX_REQUIRE_GL(ctx, 64, 48);
  // Two albedos at the same distance: the airlight cancels in the difference, which leaves
  // the transmittance T = exp(-2.996 d / V) times the fog-free difference.
  auto dark_made = Renderer::create(64, 48, test_scene(0.2f, false));
  ASSERT_TRUE(dark_made) << dark_made.message();
  auto& dark = *dark_made;
  auto bright_made = Renderer::create(64, 48, test_scene(0.6f, false));
  ASSERT_TRUE(bright_made) << bright_made.message();
  auto& bright = *bright_made;
  Lighting clear;
  clear.daylight = clear_sky_daylight({0.0, 50 * kDeg});
  dark->render(looking_down(), clear);
  bright->render(looking_down(), clear);
  EXPECT_FALSE(dark->last_variant().has(kFog));  // unlimited visibility: the fog code is left out
  const double d0 = centre_luminance(*bright) - centre_luminance(*dark);
  for (double V : {1.0, 3.0, 20.0, 1000.0}) {
    Lighting fog = clear;
    fog.fog_visibility_m = V;
    dark->render(looking_down(), fog);
    bright->render(looking_down(), fog);
    EXPECT_TRUE(dark->last_variant().has(kFog));
    // The centre pixels are ~1.2 m away (the eye height); the 4x4 block is within 0.1 % of it.
    const double T = std::exp(-2.996 * 1.2 / V);
    const double dT = centre_luminance(*bright) - centre_luminance(*dark);
    EXPECT_NEAR(dT / d0, T, 0.01 * T + 1e-6) << "V = " << V;
  }
}

TEST(RendererGLTest, SunAtTheHorizonAndLookingIntoItStaysFinite) {
  ROADLUX_REQUIRE_GL(ctx, 96, 64);
  auto r_made = Renderer::create(96, 64, builtin_scene());
  ASSERT_TRUE(r_made) << r_made.message();
  auto& r = *r_made;
  for (double el : {-0.5, 0.0, 0.3}) {
    Lighting light;
    light.daylight = clear_sky_daylight({90 * kDeg, el * kDeg});  // due east, straight ahead of yaw 0
    r->render(driver(0.0), light);
    const auto rgb = r->read_linear_rgb();
    double peak = 0;
    for (float v : rgb) {
      ASSERT_TRUE(std::isfinite(v)) << "elevation " << el;
      ASSERT_GE(v, 0.0f);
      peak = std::max(peak, double(v));
    }
    if (el > 0.1) {  // the disc's centre above the horizon by a fraction of a pixel
      // The disc carries E_perp ~ 90 lx over at most a pixel's solid angle, 1e5 cd/m2 or more.
      EXPECT_GT(peak, 1e4) << "the sun's disc should be far brighter than the sky";
    }
  }
}

TEST(RendererGLTest, YawMovesTheVanishingPointSideways) {
  ROADLUX_REQUIRE_GL(ctx, 160, 120);
  auto r_made = Renderer::create(160, 120, builtin_scene());
  ASSERT_TRUE(r_made) << r_made.message();
  auto& r = *r_made;
  Lighting light;
  light.daylight = clear_sky_daylight({180 * kDeg, 40 * kDeg});
  auto road_column = [&](double yaw) {
    r->render(driver(yaw), light);
    return roadlux::testing::grey_column(r->read_linear_rgb(), 160, 62, 70);  // just below the horizon
  };
  const double straight = road_column(0.0), left = road_column(5.0);
  ASSERT_GT(straight, 0.0);
  // Turning the car left (positive yaw) moves the road to the right in the image, by about
  // f tan(5 deg) = 60 / tan(22.5 deg) * 0.0875 = 12.7 px.
  EXPECT_GT(left - straight, 8.0);
  EXPECT_LT(left - straight, 18.0);
}

// Golden images: small, lossless, compared in display space. Regenerate with
// scripts/regenerate-golden.sh (sets ROADLUX_UPDATE_GOLDEN=1).
class GoldenGLTest : public ::testing::TestWithParam<const char*> {};

TEST_P(GoldenGLTest, MatchesReference) {
  ROADLUX_REQUIRE_GL(ctx, 96, 64);
  auto r_made = Renderer::create(96, 64, builtin_scene());
  ASSERT_TRUE(r_made) << r_made.message();
  auto& r = *r_made;
  const std::string name = GetParam();
  Lighting light;
  View view = driver(0.0);
  if (name == "day") {
    light.daylight = clear_sky_daylight({200 * kDeg, 45 * kDeg});
  } else if (name == "low-sun") {
    light.daylight = clear_sky_daylight({95 * kDeg, 3 * kDeg});
  } else if (name == "fog-100m") {
    light.daylight = clear_sky_daylight({200 * kDeg, 30 * kDeg});
    light.fog_visibility_m = 100.0;
  } else if (name == "bend") {
    light.daylight = clear_sky_daylight({200 * kDeg, 45 * kDeg});
    roadlux::v1::Pose pose;
    const auto c = centerline_at(builtin_scene(), 380.0);
    pr::set_pose(c.position_enu + glm::dvec3(0, -1.75, 0), {c.heading_rad, 0, 0}, &pose);
    view.world_from_vehicle = pr::matrix_from_pose(pose);
  }
  r->render(view, light);
  const std::string png = *encode_png_rgba8(r->read_display_rgba8(), 96, 64);
  const std::filesystem::path ref = std::filesystem::path(ROADLUX_GOLDEN_DIR) / (name + ".png");
  const std::filesystem::path got = std::filesystem::path(::testing::TempDir()) / (name + "-actual.png");
  ASSERT_TRUE(roadlux::support::write_file_atomically(got.string(), png));
  const std::string exr = *encode_exr_rgb(r->read_linear_rgb(), 96, 64);
  const std::filesystem::path ref_exr = std::filesystem::path(ROADLUX_GOLDEN_DIR) / (name + ".exr");
  if (std::getenv("ROADLUX_UPDATE_GOLDEN")) {
    ASSERT_TRUE(roadlux::support::write_file_atomically(ref.string(), png));
    ASSERT_TRUE(roadlux::support::write_file_atomically(ref_exr.string(), exr));
    GTEST_SKIP() << "wrote " << ref << " and " << ref_exr;
  }
  ASSERT_TRUE(std::filesystem::exists(ref)) << ref << " missing: run scripts/regenerate-golden.sh";
  OIIO::ImageBuf a(got.string()), b(ref.string());
  // Tolerances, in display values 0..1. Interior pixels differ only by 8-bit rounding between
  // rasterisers (llvmpipe here, NVIDIA elsewhere); the thin marking lines and the horizon can
  // shift by one pixel where their edges fall on pixel centres, which moves whole pixels.
  // So: RMS <= 0.01, and at most 1 % of pixels more than 0.1 off.
  const auto cmp = OIIO::ImageBufAlgo::compare(a, b, 0.1f, 0.1f);
  const double share_over = double(cmp.nfail) / (96.0 * 64.0);
  EXPECT_LE(cmp.rms_error, 0.01) << "actual image: " << got;
  EXPECT_LE(share_over, 0.01) << "actual image: " << got;

  // The same frame in HDR, cd/m2, against the EXR reference: what tone mapping could hide.
  // Per pixel, relative to the reference luminance: interior pixels agree to float rounding
  // (1e-5); pixels on a marking edge or the horizon can flip between two surfaces when the
  // edge falls on a pixel centre. So: median relative error <= 1e-4, and at most 2 % of the
  // pixels more than 5 % off (the goldens have 6144 pixels, the marking edges ~100).
  const std::filesystem::path got_exr = std::filesystem::path(::testing::TempDir()) / (name + "-actual.exr");
  ASSERT_TRUE(roadlux::support::write_file_atomically(got_exr.string(), exr));
  ASSERT_TRUE(std::filesystem::exists(ref_exr)) << ref_exr << " missing: run scripts/regenerate-golden.sh";
  auto want = read_image_linear(ref_exr.string());
  auto have = read_image_linear(got_exr.string());
  ASSERT_TRUE(want) << want.message();
  ASSERT_TRUE(have) << have.message();
  std::vector<double> rel;
  for (size_t i = 0; i < want->rgb.size(); i += 3) {
    const double lw = luminance({want->rgb[i], want->rgb[i + 1], want->rgb[i + 2]});
    const double lh = luminance({have->rgb[i], have->rgb[i + 1], have->rgb[i + 2]});
    rel.push_back(std::abs(lh - lw) / std::max(lw, 1e-6));
  }
  const double over = double(std::count_if(rel.begin(), rel.end(), [](double e) { return e > 0.05; })) / rel.size();
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  EXPECT_LE(rel[rel.size() / 2], 1e-4) << "HDR actual image: " << got_exr;
  EXPECT_LE(over, 0.02) << "HDR actual image: " << got_exr;
}

// Precision: the same view with the whole scene and the eye moved 1e6 m east and north (the
// validator accepts 1.2e6 m). Tiles carry double origins and eye_from_tile is formed in double,
// so the GPU sees the same small numbers and the images agree to float rounding. The views
// look down at the near lane markings (pitch 0.25 rad) from an eye at a fractional position,
// where float world coordinates (spacing 0.0625 m at 1e6 m) would shift the camera by up to
// 3 cm and move marking edges. Bound: a pixel counts as different beyond 1e-4 relative
// luminance; at most 2 of the 76 800 may differ (an edge pixel whose centre lies within float
// rounding of the edge). Measured: 0 in every view; with eye_from_tile formed from the float
// origin and eye instead, 6, 51 and 39 pixels differ, so the test fails as it should.
TEST(RendererGLTest, SameViewAMillionMetresAwayGivesTheSameImage) {
  constexpr int W = 320, H = 240;
  ROADLUX_REQUIRE_GL(ctx, W, H);
  const SceneDescription near = builtin_scene();
  SceneDescription far = near;
  far.road_start_enu += glm::dvec3(1e6, 1e6, 0.0);
  auto a_made = Renderer::create(W, H, near);
  ASSERT_TRUE(a_made) << a_made.message();
  auto b_made = Renderer::create(W, H, far);
  ASSERT_TRUE(b_made) << b_made.message();
  Lighting light;
  light.daylight = clear_sky_daylight({200 * kDeg, 40 * kDeg});
  for (double s_m : {30.0, 395.0, 650.0}) {
    const auto c = centerline_at(near, s_m);
    const glm::dvec3 fraction(0.0313, -0.0291, 0.0);  // far from a multiple of 0.0625 m
    View va, vb;
    roadlux::v1::Pose pose;
    pr::set_pose(c.position_enu + fraction, {c.heading_rad + 0.02, 0.25, 0.0}, &pose);
    va.world_from_vehicle = pr::matrix_from_pose(pose);
    pr::set_pose(c.position_enu + fraction + glm::dvec3(1e6, 1e6, 0), {c.heading_rad + 0.02, 0.25, 0.0}, &pose);
    vb.world_from_vehicle = pr::matrix_from_pose(pose);
    (*a_made)->render(va, light);
    (*b_made)->render(vb, light);
    const auto ia = (*a_made)->read_linear_rgb(), ib = (*b_made)->read_linear_rgb();
    size_t off = 0;
    for (size_t i = 0; i < ia.size(); i += 3) {
      const double la = luminance({ia[i], ia[i + 1], ia[i + 2]}), lb = luminance({ib[i], ib[i + 1], ib[i + 2]});
      if (std::abs(la - lb) > 1e-4 * std::max(la, 1e-6)) ++off;
    }
    EXPECT_LE(off, 2u) << "s = " << s_m << ": " << off << " pixels differ";
  }
}

// A road tile's screen rectangle (RoadPass's sub-pixel cull), against the pinhole's closed
// form: a box w wide across the view whose near face is at distance d spans w / d pixels of
// H / (2 tan(fov / 2)) each, centred on the screen.
TEST(RendererGLTest, TileScreenRectangleFollowsThePinhole) {
  constexpr int W = 1280, H = 1024;
  const double fov = 45 * kDeg, aspect = double(W) / H;
  // Eye axes: x forward, y left, z up (Camera::world_from_eye); the view looks along world x.
  const glm::dmat4 clip = reversed_z_infinite_perspective(fov, aspect, kNearPlaneM) * view_from_world_rotation(glm::dmat4(1.0));
  const double px_per_tan = H / (2 * std::tan(fov / 2));
  for (double d : {20.0, 500.0, 20000.0}) {
    // 10 m across, 0.2 m deep, 0.1 m high, centred on the view axis at distance d.
    const TileView v = view_of_box(clip, {d - 0.1, -5.0, -0.05}, {d + 0.1, 5.0, 0.05}, kNearPlaneM, W, H);
    EXPECT_FALSE(v.outside);
    // The near face is the widest: its tangents map to pixels.
    const double half_w = 5.0 / (d - 0.1) * px_per_tan, half_h = 0.05 / (d - 0.1) * px_per_tan;
    EXPECT_NEAR(v.lo_px.x, W / 2.0 - half_w, 1e-9 * W) << "d = " << d;
    EXPECT_NEAR(v.hi_px.x, W / 2.0 + half_w, 1e-9 * W) << "d = " << d;
    EXPECT_NEAR(v.lo_px.y, H / 2.0 - half_h, 1e-9 * H) << "d = " << d;
    EXPECT_NEAR(v.hi_px.y, H / 2.0 + half_h, 1e-9 * H) << "d = " << d;
  }
  // Behind the eye: outside. Across the near plane: unbounded. Beside the view: clipped to it.
  EXPECT_TRUE(view_of_box(clip, {-60.0, -5.0, -1.0}, {-50.0, 5.0, 1.0}, kNearPlaneM, W, H).outside);
  const TileView across = view_of_box(clip, {-1.0, -1.0, -1.0}, {1.0, 1.0, 1.0}, kNearPlaneM, W, H);
  EXPECT_FALSE(across.outside);
  EXPECT_TRUE(std::isinf(across.width_px()) && std::isinf(across.height_px()));
  const TileView wide = view_of_box(clip, {10.0, -1e4, -0.5}, {10.1, 1e4, 0.5}, kNearPlaneM, W, H);
  EXPECT_NEAR(wide.width_px(), W, 1e-6);
}

// Far along a straight road every tile shrinks below a pixel near the horizon; those tiles are
// left out. A rectangle under a pixel each way holds at most one pixel centre, so every pixel
// the frame changes must be the centre held by a left-out tile's rectangle (the tiles and the
// camera as the renderer has them: the mesh and frame_inputs). Measured on this 60 km road:
// 1 112 of 1 199 tiles in view left out in the driver's view, no pixel changed; from 300 m up,
// 1 112 of 1 187 left out, 3 pixels changed, each inside a left-out tile's rectangle. It fails
// with every rectangle shrunk to a fifth of its size (the aerial view then leaves out 1 181
// tiles and changes 224 pixels, not all of them inside the shrunk rectangles).
TEST(RendererGLTest, SubpixelTilesLeftOutChangeOnlyTheirOwnPixel) {
  constexpr int W = 320, H = 240;
  ROADLUX_REQUIRE_GL(ctx, W, H);
  SceneDescription s = builtin_scene();
  s.segments = {{RoadSegment::Kind::kStraight, 30000.0, 0.0}, {RoadSegment::Kind::kArc, 2000.0, 1.0 / 20000.0},
                {RoadSegment::Kind::kStraight, 28000.0, 0.0}};
  auto made = Renderer::create(W, H, s);
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  const RoadMesh mesh = build_road_mesh(s);
  Lighting light;
  light.daylight = clear_sky_daylight({200 * kDeg, 20 * kDeg});
  // The driver's view, ahead and 8 deg to the left; and from 300 m up, 4 deg down, where the far
  // road stands high enough on the screen for its tiles to hold pixel centres.
  View aerial;
  roadlux::v1::Pose pose;
  pr::set_pose({50.0, -1.75, 300.0}, {0.0, 4 * kDeg, 0.0}, &pose);
  aerial.world_from_vehicle = pr::matrix_from_pose(pose);
  const std::pair<const char*, View> views[] = {{"ahead", driver(0.0)}, {"8 deg left", driver(8.0)}, {"aerial", aerial}};
  for (const auto& [name, v] : views) {
    // The pixel centre each left-out tile's rectangle holds (rows top first, as read back).
    const Camera cam = frame_inputs(v, light, s, W, H).camera;
    std::vector<char> held(static_cast<size_t>(W) * H, 0);
    size_t left_out = 0;
    for (const RoadTile& t : mesh.tiles) {
      const glm::dvec3 o = t.origin_enu - cam.eye_world;
      const TileView tv = view_of_box(cam.clip_from_eye, o + t.bounds_min, o + t.bounds_max, cam.near_m, W, H);
      if (tv.outside || std::max(tv.width_px(), tv.height_px()) >= kDefaultSubpixelTileCullPx) continue;
      ++left_out;
      const double cx = std::ceil(tv.lo_px.x - 0.5) + 0.5, cy = std::ceil(tv.lo_px.y - 0.5) + 0.5;  // first centre at or after lo
      if (cx <= tv.hi_px.x && cy <= tv.hi_px.y && cx < W && cy < H)
        held[static_cast<size_t>(H - 1 - static_cast<int>(cy)) * W + static_cast<size_t>(cx)] = 1;
    }
    r.set_subpixel_tile_cull(0.0);
    r.render(v, light);
    const size_t every = r.tiles_drawn();
    EXPECT_EQ(r.tiles_subpixel(), 0u);
    const auto all = r.read_linear_rgb();
    r.set_subpixel_tile_cull(kDefaultSubpixelTileCullPx);
    r.render(v, light);
    const auto culled = r.read_linear_rgb();
    EXPECT_EQ(r.tiles_subpixel(), left_out) << name;
    EXPECT_EQ(r.tiles_drawn() + r.tiles_subpixel(), every) << name;
    EXPECT_GT(left_out, every / 2) << name << ": the far tiles should fall below a pixel";
    size_t changed = 0, stray = 0;
    for (size_t p = 0; p < held.size(); ++p)
      if (all[3 * p] != culled[3 * p] || all[3 * p + 1] != culled[3 * p + 1] || all[3 * p + 2] != culled[3 * p + 2]) {
        ++changed;
        stray += !held[p];
      }
    EXPECT_EQ(stray, 0u) << name << ": " << stray << " of the " << changed << " pixels changed lie in no left-out tile's rectangle";
  }
}

// The pipeline leaves out what the frame does not need: no fog code without fog (the FOG
// variant); and every variant the scene can reach was compiled at scene load, so a state that
// turns fog on never waits for a compile.
TEST(RendererGLTest, FogVariantOnlyWithFogAndCompiledAhead) {
  ROADLUX_REQUIRE_GL(ctx, 64, 48);
  auto made = Renderer::create(64, 48, builtin_scene());
  ASSERT_TRUE(made) << made.message();
  Renderer& r = **made;
  const size_t compiled_at_load = r.program_timings().size();
  bool fog_program = false;
  for (const auto& p : r.program_timings()) fog_program |= p.name.find("surface.frag") != std::string::npos && p.variant.has(kFog);
  EXPECT_TRUE(fog_program);
  Lighting clear;
  clear.daylight = clear_sky_daylight({200 * kDeg, 40 * kDeg});
  for (int i = 0; i < 3; ++i) r.render(driver(0.0), clear);
  auto has_pass = [&](const char* name) {
    for (const auto& p : r.pass_timings())
      if (p.name == name) return true;
    return false;
  };
  EXPECT_TRUE(has_pass("road"));
  EXPECT_TRUE(has_pass("sky"));
  EXPECT_FALSE(r.last_variant().has(kFog));
  Lighting fog = clear;
  fog.fog_visibility_m = 200.0;
  r.render(driver(0.0), fog);
  EXPECT_TRUE(r.last_variant().has(kFog));
  EXPECT_EQ(r.program_timings().size(), compiled_at_load) << "a program was compiled mid-run";
  for (const auto& p : r.pass_timings()) EXPECT_GE(p.gpu_ms, 0.0) << p.name;
  // The displayed frame's tone map (bench frame counts it in the frame) is a timed pass too.
  EXPECT_FALSE(has_pass("tonemap"));
  auto shown = r.display(true);
  ASSERT_TRUE(shown) << shown.message();
  EXPECT_GT(shown->cpu_ms, 0.0);
  EXPECT_TRUE(has_pass("tonemap"));
}

INSTANTIATE_TEST_SUITE_P(Frames, GoldenGLTest, ::testing::Values("day", "low-sun", "fog-100m", "bend"),
                         [](const auto& param_info) {
                           std::string n = param_info.param;
                           for (auto& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// A shader that does not compile names the files and the variant; a file that is not embedded
// is named. (White-box: the program cache is internal to visual_server.)
TEST(RendererGLTest, ShaderErrorsNameTheFileAndTheVariant) {
  ROADLUX_REQUIRE_GL(ctx, 16, 16);
  roadlux::visual_server::ProgramCache cache;
  // surface.frag without phong.glsl: phong_luminance is undefined.
  auto broken = cache.get({{"surface.vert"}, {"surface.frag"}}, Variant{kSkyAmbient | kFog});
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.message().find("surface.frag"), std::string::npos) << broken.message();
  EXPECT_NE(broken.message().find("SKY_AMBIENT|FOG"), std::string::npos) << broken.message();
  auto missing = cache.get({{"fullscreen.vert"}, {"no-such.frag"}}, Variant{});
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.message().find("no-such.frag"), std::string::npos) << missing.message();
  // A good program compiles once per variant and is then served from the cache.
  auto good = cache.get({{"fullscreen.vert"}, {"flat.frag"}}, Variant{});
  ASSERT_TRUE(good) << good.message();
  auto again = cache.get({{"fullscreen.vert"}, {"flat.frag"}}, Variant{});
  ASSERT_TRUE(again);
  EXPECT_EQ(*good, *again);
  EXPECT_EQ(cache.compiled().size(), 1u);
}
