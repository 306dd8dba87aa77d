// Renderer tests against closed forms, then golden images. Need a GL context (llvmpipe here).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>

#include "../support/gl_test_context.hpp"
#include "../support/image_metrics.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/visual_server/image_io.hpp"
#include "roadlux/visual_server/renderer.hpp"

// After the protobuf headers: OpenImageIO's byte-swap macros break protobuf's port.h.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

using namespace roadlux::visual_server;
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
double centre_luminance(const Renderer& r) {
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
  std::string err;
  const float rho = 0.3f;
  auto r = Renderer::create(64, 48, test_scene(rho, false), &err);
  ASSERT_TRUE(r) << err;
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
  std::string err;
  const float rho = 0.5f;
  auto r = Renderer::create(64, 48, test_scene(rho, true), &err);
  ASSERT_TRUE(r) << err;
  Lighting light;
  light.daylight = clear_sky_daylight({0.0, -3 * kDeg});  // twilight: sky light only, no sun
  ASSERT_EQ(light.daylight.sun_illuminance_lx, 0.0);
  r->render(looking_down(), light);
  const double expected = rho * light.daylight.sky_illuminance_lx / std::numbers::pi;
  EXPECT_NEAR(centre_luminance(*r), expected, 0.01 * expected);
}

TEST(RendererGLTest, FogTransmittanceFollowsKoschmieder) {
  ROADLUX_REQUIRE_GL(ctx, 64, 48);
  std::string err;
  // Two albedos at the same distance: the airlight cancels in the difference, which leaves
  // the transmittance T = exp(-2.996 d / V) times the fog-free difference.
  auto dark = Renderer::create(64, 48, test_scene(0.2f, false), &err);
  ASSERT_TRUE(dark) << err;
  auto bright = Renderer::create(64, 48, test_scene(0.6f, false), &err);
  ASSERT_TRUE(bright) << err;
  Lighting clear;
  clear.daylight = clear_sky_daylight({0.0, 50 * kDeg});
  dark->render(looking_down(), clear);
  bright->render(looking_down(), clear);
  EXPECT_FALSE(dark->last_features().fog);  // unlimited visibility: the fog code is left out
  const double d0 = centre_luminance(*bright) - centre_luminance(*dark);
  for (double V : {1.0, 3.0, 20.0, 1000.0}) {
    Lighting fog = clear;
    fog.fog_visibility_m = V;
    dark->render(looking_down(), fog);
    bright->render(looking_down(), fog);
    EXPECT_TRUE(dark->last_features().fog);
    // The centre pixels are ~1.2 m away (the eye height); the 4x4 block is within 0.1 % of it.
    const double T = std::exp(-2.996 * 1.2 / V);
    const double dT = centre_luminance(*bright) - centre_luminance(*dark);
    EXPECT_NEAR(dT / d0, T, 0.01 * T + 1e-6) << "V = " << V;
  }
}

TEST(RendererGLTest, SunAtTheHorizonAndLookingIntoItStaysFinite) {
  ROADLUX_REQUIRE_GL(ctx, 96, 64);
  std::string err;
  auto r = Renderer::create(96, 64, builtin_scene(), &err);
  ASSERT_TRUE(r) << err;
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
  std::string err;
  auto r = Renderer::create(160, 120, builtin_scene(), &err);
  ASSERT_TRUE(r) << err;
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
  std::string err;
  auto r = Renderer::create(96, 64, builtin_scene(), &err);
  ASSERT_TRUE(r) << err;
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
  const std::string png = *encode_png_rgba8(r->read_display_rgba8(), 96, 64, &err);
  const std::filesystem::path ref = std::filesystem::path(ROADLUX_GOLDEN_DIR) / (name + ".png");
  const std::filesystem::path got = std::filesystem::path(::testing::TempDir()) / (name + "-actual.png");
  ASSERT_TRUE(write_file_atomically(got.string(), png, &err)) << err;
  if (std::getenv("ROADLUX_UPDATE_GOLDEN")) {
    ASSERT_TRUE(write_file_atomically(ref.string(), png, &err)) << err;
    GTEST_SKIP() << "wrote " << ref;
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
}

INSTANTIATE_TEST_SUITE_P(Frames, GoldenGLTest, ::testing::Values("day", "low-sun", "fog-100m", "bend"),
                         [](const auto& param_info) {
                           std::string n = param_info.param;
                           for (auto& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });
