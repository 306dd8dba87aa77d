// FrameInputs: the pure-CPU step from a FrameState to what the passes need, and the variant
// table. No GL context.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/validate.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "../support/lamp_fixture.hpp"

using namespace roadlux::visual_server;
namespace pr = roadlux::protocol;
namespace v1 = roadlux::v1;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

const VehicleLamps& lamps() { return roadlux::testing::shipped_lamps(); }

v1::FrameState state_at(glm::dvec3 p, double yaw_deg) {
  v1::FrameState s;
  pr::set_pose(p, {yaw_deg * kDeg, 0.0, 0.0}, s.mutable_ego_pose());
  return s;
}
}  // namespace

TEST(FrameInputsTest, CameraIsTheEyePointOfThePoseAndLooksForward) {
  const SceneDescription scene = roadlux::scenarios::builtin_scene();
  v1::FrameState s = state_at({100.0, -1.75, 0.0}, 90.0);  // heading north
  s.mutable_eye_point()->set_x(1.5);
  s.mutable_eye_point()->set_y(0.4);
  s.mutable_eye_point()->set_z(1.2);
  const FrameInputs in = frame_inputs_from_state(s, scene, lamps(), 640, 480);
  // Yaw 90 deg: vehicle x is north, y is west.
  EXPECT_NEAR(in.camera.eye_world.x, 100.0 - 0.4, 1e-9);
  EXPECT_NEAR(in.camera.eye_world.y, -1.75 + 1.5, 1e-9);
  EXPECT_NEAR(in.camera.eye_height_m, 1.2, 1e-9);
  // A point straight ahead (north) projects to the image centre, in front of the near plane.
  const glm::dvec4 q = in.camera.clip_from_eye * glm::dvec4(0.0, 50.0, 0.0, 1.0);
  EXPECT_NEAR(q.x / q.w, 0.0, 1e-12);
  EXPECT_NEAR(q.y / q.w, 0.0, 1e-12);
  EXPECT_NEAR(q.z / q.w, kNearPlaneM / 50.0, 1e-12);  // reversed-Z: depth = near / distance
  EXPECT_NEAR(in.camera.aspect, 640.0 / 480.0, 1e-12);
  EXPECT_NEAR(in.camera.pixel_angle_rad, scene.vertical_fov_rad / 480.0, 1e-15);
}

TEST(FrameInputsTest, FogFollowsKoschmiederAndSwitchesTheVariant) {
  const SceneDescription scene = roadlux::scenarios::builtin_scene();
  v1::FrameState s = state_at({0, 0, 0}, 0);
  FrameInputs clear = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  EXPECT_FALSE(clear.fog.enabled);
  EXPECT_FALSE(clear.variant.has(kFog));
  EXPECT_TRUE(clear.variant.has(kSkyAmbient));
  s.mutable_weather()->set_fog_visibility_m(150.0);
  const FrameInputs fog = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  EXPECT_TRUE(fog.variant.has(kFog));
  // At the visibility the transmittance is the 5 % contrast threshold.
  EXPECT_NEAR(std::exp(-fog.fog.beta_per_m * 150.0), 0.05, 1e-12);
  EXPECT_GT(fog.fog.airlight_cd_m2.g, 0.0);
}

TEST(FrameInputsTest, LampsTrafficAndWetnessComeFromTheState) {
  const SceneDescription scene = roadlux::scenarios::builtin_scene();
  v1::FrameState s = state_at({0, 0, 0}, 0);
  auto* l0 = s.add_headlamps();
  l0->set_id(0);
  l0->set_on(true);
  l0->set_beam(v1::BEAM_HIGH);
  l0->set_dimming(0.5);
  auto* l1 = s.add_headlamps();
  l1->set_id(1);
  l1->set_on(false);
  auto* t = s.add_traffic();
  t->set_id(7);
  pr::set_pose({80.0, 1.75, 0.0}, {std::numbers::pi, 0.0, 0.0}, t->mutable_pose());  // oncoming, facing west
  t->set_lamps_on(true);
  s.mutable_weather()->set_road_surface(v1::ROAD_SURFACE_WET);
  s.mutable_weather()->set_water_film_depth_m(0.0005);
  const FrameInputs in = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  // Unit 0 on high beam: lampset-a's "left high" (id 2) alone; unit 1 is off. Then the two
  // low beams of the traffic vehicle.
  ASSERT_EQ(in.lamps.size(), 3u);
  EXPECT_TRUE(in.lamps[0].ego);
  EXPECT_EQ(in.lamps[0].lamp_id, 2);
  EXPECT_DOUBLE_EQ(in.lamps[0].intensity_scale, 0.5);
  EXPECT_NEAR(glm::length(in.lamps[0].position_world - glm::dvec3(3.7, 0.55, 0.68)), 0.0, 1e-12);
  EXPECT_NE(in.lamps[0].layer, in.lamps[1].layer);  // high beam and low beam photometries
  EXPECT_FALSE(in.lamps[1].ego);
  EXPECT_EQ(in.lamps[1].vehicle_id, 7u);
  // The oncoming vehicle's lamps point west: its lamp x axis is world -x.
  EXPECT_NEAR(in.lamps[1].world_from_lamp[0].x, -1.0, 1e-12);
  ASSERT_EQ(in.glare_sources.size(), 2u);
  // Facing west, the lamps are 3.7 m west of the reference point, 0.65 m either side.
  EXPECT_NEAR(in.glare_sources[0].position_world.x, 80.0 - 3.7, 1e-9);
  EXPECT_NEAR(std::abs(in.glare_sources[0].position_world.y - in.glare_sources[1].position_world.y), 2 * 0.65, 1e-9);
  EXPECT_NEAR(in.glare_sources[0].axis_world.x, -1.0, 1e-12);
  EXPECT_TRUE(in.wetness.wet);
  EXPECT_DOUBLE_EQ(in.wetness.water_film_m, 0.0005);
  EXPECT_TRUE(in.variant.has(kHeadlamps));
  EXPECT_TRUE(in.variant.has(kGlare));
  EXPECT_FALSE(in.variant.has(kHeadlampAirlight));  // no fog
  // Dimming absent is full intensity; an explicit 0 (protocol v1.1) is no light at all.
  l0->clear_dimming();
  EXPECT_DOUBLE_EQ(frame_inputs_from_state(s, scene, lamps(), 64, 48).lamps[0].intensity_scale, 1.0);
  l0->set_dimming(0.0);
  EXPECT_DOUBLE_EQ(frame_inputs_from_state(s, scene, lamps(), 64, 48).lamps[0].intensity_scale, 0.0);
  l0->clear_dimming();
  // Levelling turns the lamp's axis down by the angle given.
  l0->set_levelling_deg(2.0);
  const glm::dvec3 axis = frame_inputs_from_state(s, scene, lamps(), 64, 48).lamps[0].world_from_lamp[0];
  EXPECT_NEAR(std::asin(-axis.z), 2.0 * kDeg, 1e-12);
}

TEST(FrameInputsTest, TrafficLampsBeyondTheBoundStillDazzleButLightNothing) {
  const SceneDescription scene = roadlux::scenarios::builtin_scene();
  v1::FrameState s = state_at({0, 0, 0}, 0);
  for (uint32_t i = 0; i < 200; ++i) {
    auto* t = s.add_traffic();
    t->set_id(i);
    pr::set_pose({1000.0 - 4.0 * i, 1.75, 0.0}, {std::numbers::pi, 0.0, 0.0}, t->mutable_pose());
    t->set_lamps_on(true);
  }
  const FrameInputs in = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  EXPECT_EQ(in.glare_sources.size(), 400u);
  ASSERT_EQ(in.lamps.size(), kMaxLitLamps);
  EXPECT_EQ(in.lamps_left_out, 400u - kMaxLitLamps);
  // The nearest vehicles light the road: ids 199, 198, ... (closest to the ego at x = 0).
  EXPECT_EQ(in.lamps.front().vehicle_id, 199u);
  for (size_t i = 1; i < in.lamps.size(); ++i)
    EXPECT_LE(glm::length(in.lamps[i - 1].position_world - in.camera.eye_world),
              glm::length(in.lamps[i].position_world - in.camera.eye_world));
}

TEST(FrameInputsTest, ExposureHasANightFloor) {
  Daylight noon = clear_sky_daylight({std::numbers::pi, 60 * kDeg});
  Daylight night = clear_sky_daylight({std::numbers::pi, -30 * kDeg});
  EXPECT_NEAR(auto_exposure(noon), std::numbers::pi / noon.horizontal_illuminance_lx, 1e-15);
  EXPECT_NEAR(auto_exposure(night), std::numbers::pi / kMinExposureIlluminanceLx, 1e-15);
  // The mesopic floor is an adaptation to the grey card under 10 lx: 0.18 * 10 / pi cd/m2.
  EXPECT_NEAR(auto_exposure(night), exposure_for_adaptation(kGreyCardReflectance * kMinExposureIlluminanceLx / std::numbers::pi), 1e-12);
}

TEST(VariantTest, FilterDropsBitsWithoutTheirPrerequisites) {
  EXPECT_EQ(filter_variant({kHeadlampAirlight | kFog}).bits, uint32_t(kFog));
  EXPECT_EQ(filter_variant({kHeadlampAirlight | kFog | kHeadlamps}).bits, uint32_t(kHeadlampAirlight | kFog | kHeadlamps));
  EXPECT_EQ(filter_variant({kBtfWet | kBtfBlend}).bits, 0u);
  EXPECT_EQ(filter_variant({kBtf | kBtfBlend}).bits, uint32_t(kBtf));
  EXPECT_TRUE(is_valid_variant({kBtf | kBtfWet | kBtfBlend}));
  // The dry set's method needs a BTF, and is one of pca or raw; the textured Phong baseline is
  // not a BTF.
  EXPECT_EQ(filter_variant({kBtfPca | kBtfRaw}).bits, 0u);
  EXPECT_EQ(filter_variant({kBtf | kBtfPca | kBtfRaw}).bits, uint32_t(kBtf | kBtfPca));
  EXPECT_EQ(filter_variant({kBtf | kPhongTextured}).bits, uint32_t(kBtf));
  EXPECT_TRUE(is_valid_variant({kSkyAmbient | kPhongTextured}));
  // The factored road is a way of drawing a PCA set, and of nothing else.
  EXPECT_EQ(filter_variant({kBtf | kBtfFactored}).bits, uint32_t(kBtf));
  EXPECT_EQ(filter_variant({kBtf | kBtfRaw | kBtfFactored}).bits, uint32_t(kBtf | kBtfRaw));
  EXPECT_EQ(filter_variant({kBtfPca | kBtfFactored}).bits, 0u);
  EXPECT_TRUE(is_valid_variant({kBtf | kBtfPca | kBtfFactored | kHeadlamps}));
  // The factored wet set needs the wet set, and not the dry set's method.
  EXPECT_EQ(filter_variant({kBtf | kBtfWetFactored}).bits, uint32_t(kBtf));
  EXPECT_EQ(filter_variant({kBtfWet | kBtfWetFactored}).bits, 0u);
  EXPECT_TRUE(is_valid_variant({kBtf | kBtfWet | kBtfWetFactored}));
  EXPECT_TRUE(is_valid_variant({kBtf | kBtfWet | kBtfBlend | kBtfWetFactored}));
  EXPECT_FALSE(is_valid_variant({1u << 30}));  // unknown bits are not a variant
}

TEST(VariantTest, OneTableGivesNamesAndDefines) {
  const Variant v{kSkyAmbient | kFog | kGlare};
  EXPECT_EQ(variant_names(v), (std::vector<std::string>{"SKY_AMBIENT", "FOG", "GLARE"}));
  EXPECT_EQ(variant_defines(v), "#define ROADLUX_SKY_AMBIENT 1\n#define ROADLUX_FOG 1\n#define ROADLUX_GLARE 1\n");
  // Every bit has a distinct power of two, a name and a define.
  uint32_t seen = 0;
  for (const auto& b : variant_bits()) {
    EXPECT_EQ(b.bit & (b.bit - 1), 0u);
    EXPECT_EQ(seen & b.bit, 0u);
    seen |= b.bit;
    EXPECT_EQ(std::string(b.define), std::string("ROADLUX_") + b.name);
  }
  EXPECT_EQ(variant_bits().size(), 13u);
}

TEST(FrameInputsTest, Cie146VeilKnownValues) {
  // theta 1 deg, 40 years, p 0.5: 10 + (5 + 0.05) (1 + 0.64^4) + 0.00125.
  EXPECT_NEAR(cie146_veil_per_lux(1.0, 40.0, 0.5), 10.0 + 5.05 * (1.0 + std::pow(0.64, 4)) + 0.00125, 1e-12);
  // Young, dark eyes: close to Stiles-Holladay's 10/theta^2 at a few degrees (within 25 %).
  EXPECT_NEAR(cie146_veil_per_lux(3.0, 1.0, 0.0) / (10.0 / 9.0), 1.0, 0.25);
  // Below 0.1 deg the equation is held at 0.1 deg; beyond 100 deg there is no veil.
  EXPECT_EQ(cie146_veil_per_lux(0.01, 40, 0.5), cie146_veil_per_lux(0.1, 40, 0.5));
  EXPECT_EQ(cie146_veil_per_lux(120.0, 40, 0.5), 0.0);
  // Older eyes scatter more.
  EXPECT_GT(cie146_veil_per_lux(5.0, 70, 0.5), cie146_veil_per_lux(5.0, 20, 0.5));
}

TEST(FrameInputsTest, GlareSourcesCarryTheIlluminanceAtTheEye) {
  const SceneDescription scene = roadlux::scenarios::builtin_scene();
  v1::FrameState s = state_at({0, -1.75, 0}, 0);
  auto* t = s.add_traffic();
  t->set_id(3);
  pr::set_pose({100.0, 1.75, 0.0}, {std::numbers::pi, 0.0, 0.0}, t->mutable_pose());
  t->set_lamps_on(true);
  const FrameInputs clear = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  ASSERT_EQ(clear.glare_sources.size(), 2u);
  for (const GlareSource& g : clear.glare_sources) {
    EXPECT_TRUE(g.in_view);
    EXPECT_GT(g.intensity_cd, 0.0);
    EXPECT_NEAR(g.e_eye_lx, g.intensity_cd / (g.distance_m * g.distance_m), 1e-12);
    EXPECT_LT(g.angle_from_view_axis_deg, 5.0);
  }
  EXPECT_TRUE(clear.variant.has(kGlare));
  s.mutable_weather()->set_fog_visibility_m(100.0);
  const FrameInputs fog = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  const GlareSource& g = fog.glare_sources[0];
  EXPECT_NEAR(g.e_eye_lx, clear.glare_sources[0].e_eye_lx * std::exp(-kKoschmiederContrastLog / 100.0 * g.distance_m), 1e-9);
  // Behind the eye: not in view, and no GLARE code.
  pr::set_pose({-100.0, 1.75, 0.0}, {0.0, 0.0, 0.0}, t->mutable_pose());
  const FrameInputs behind = frame_inputs_from_state(s, scene, lamps(), 64, 48);
  EXPECT_FALSE(behind.glare_sources[0].in_view);
  EXPECT_FALSE(behind.variant.has(kGlare));
}

TEST(FrameInputsTest, LampSetVersionsDifferAcrossSetsAndUploads) {
  auto a = VehicleLamps::load(ROADLUX_LAMPS_DIR "/lampset-a.json", ROADLUX_LAMPS_DIR "/lampset-a.json");
  auto b = VehicleLamps::load(ROADLUX_LAMPS_DIR "/lampset-b.json", ROADLUX_LAMPS_DIR "/lampset-a.json");
  ASSERT_TRUE(a && b);
  EXPECT_NE(a->version(), b->version());  // a renderer holding one must re-upload for the other
  const uint64_t before = a->version();
  auto ph = std::make_shared<const roadlux::headlamps::Photometry>(*a->ego().lamps[0].photometry);
  auto r = a->replace_photometry(0, roadlux::headlamps::BeamRole::kLow, ph, std::nullopt);
  ASSERT_TRUE(r) << r.message();
  EXPECT_NE(a->version(), before);
  // A unit without such a lamp and no mounting: refused, nothing changes.
  const uint64_t now = a->version();
  EXPECT_FALSE(a->replace_photometry(7, roadlux::headlamps::BeamRole::kLow, ph, std::nullopt));
  EXPECT_EQ(a->version(), now);
  EXPECT_EQ(a->ego_units(), (std::set<uint32_t>{0, 1}));
}

// Protocol v1.1: any finite azimuth is wrapped (-90 deg is west, 2 pi is north), and an
// explicit clearness 0 is honoured (no direct sun) while an absent one is a clear sky.
TEST(FrameInputsTest, SunAzimuthWrapsAndClearnessZeroIsHonoured) {
  const SceneDescription scene = roadlux::scenarios::builtin_scene();
  v1::FrameState s = state_at({0, 0, 0}, 0.0);
  auto* dir = s.mutable_sun()->mutable_direction();
  dir->set_elevation_rad(30 * kDeg);
  for (const auto& [given, wrapped] : {std::pair{-90.0, 270.0}, {360.0, 0.0}, {-720.0 + 45.0, 45.0}, {450.0, 90.0}}) {
    dir->set_azimuth_rad(given * kDeg);
    EXPECT_TRUE(pr::validate_state(s, {}).empty()) << given;
    const FrameInputs in = frame_inputs_from_state(s, scene, lamps(), 64, 48);
    EXPECT_NEAR(in.sun.azimuth_rad, wrapped * kDeg, 1e-12) << given;
    EXPECT_GE(in.sun.azimuth_rad, 0.0);
    EXPECT_LT(in.sun.azimuth_rad, 2 * std::numbers::pi);
  }
  dir->set_azimuth_rad(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(pr::validate_state(s, {}).empty());
  dir->set_azimuth_rad(1.0);
  const double clear = frame_inputs_from_state(s, scene, lamps(), 64, 48).daylight.sun_illuminance_lx;
  EXPECT_GT(clear, 1e4);
  s.mutable_sun()->set_clearness(0.0);
  EXPECT_TRUE(pr::validate_state(s, {}).empty());
  EXPECT_EQ(frame_inputs_from_state(s, scene, lamps(), 64, 48).daylight.sun_illuminance_lx, 0.0);
  s.mutable_sun()->clear_clearness();
  EXPECT_DOUBLE_EQ(frame_inputs_from_state(s, scene, lamps(), 64, 48).daylight.sun_illuminance_lx, clear);
}
