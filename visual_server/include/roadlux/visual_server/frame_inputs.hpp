#pragma once
// FrameInputs: the pure-CPU step between a FrameState (plus the scene) and the render passes.
// Everything a pass needs — camera, daylight, fog, lamps, glare sources, wetness, exposure and
// the shader variant — is computed here, once per frame, in double, and unit-tested without
// a GL context. The passes only upload and draw.

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/v1/state.pb.h"
#include "roadlux/visual_server/sun.hpp"
#include "roadlux/visual_server/variant.hpp"
#include "roadlux/visual_server/vehicle_lamps.hpp"

namespace roadlux::visual_server {

using scenarios::SceneDescription;

// Koschmieder: with the 5 % contrast threshold of the meteorological optical range (WMO, as
// ASAM OSI), extinction beta = -ln(0.05) / V = 2.996 / V.
inline constexpr double kKoschmiederContrastLog = 2.995732273553991;  // -ln(0.05)
// Depth of the fog layer that sky rays cross, m (a radiation fog is tens to a few hundred
// metres deep; 1000 m makes the zenith sky almost white at V = 100 m, as it looks).
inline constexpr double kFogLayerDepthM = 1000.0;
// Fog lit from above scatters nearly without loss: its luminance is close to that of a white
// diffuser under the horizontal illuminance, 0.9 E/pi, tinted 30 % towards the sky colour.
inline constexpr double kFogAirlightAlbedo = 0.9;
// Near plane of the reversed-Z infinite projection, m: closer than the windscreen.
inline constexpr double kNearPlaneM = 0.1;
// A road tile in the frustum whose screen rectangle is under this many pixels each way is not
// drawn (Renderer::set_subpixel_tile_cull): it holds at most one pixel centre.
inline constexpr double kDefaultSubpixelTileCullPx = 1.0;
// Exposure: the eye adapts to the luminance of an 18 % grey card under the horizontal daylight
// illuminance E, 0.18 E / pi, shown as mid-grey; at night never below the mesopic key: the
// card under 10 lx, 0.57 cd/m2 (the mesopic range runs from about 0.005 to 5 cd/m2; a road
// under low beams is 0.5-2 cd/m2 near the car), so a night frame looks like night rather than
// being pushed up into day. `serve --exposure L` fixes the adaptation luminance instead.
inline constexpr double kMinExposureIlluminanceLx = 10.0;
inline constexpr double kGreyCardReflectance = 0.18;
// Lamps that light one frame (the shader's loop bound, ROADLUX_MAX_LAMPS): the ego lamps that
// are on first, then traffic lamps nearest the eye. Every traffic lamp still dazzles (glare).
inline constexpr size_t kMaxLitLamps = 16;

// A parallel projection (top-down illuminance maps): the eye's x axis is the view direction,
// the image spans +-half_width_m (eye y) by +-half_height_m (eye z) around the eye.
struct Orthographic {
  double half_width_m = 10, half_height_m = 10;
  double far_m = 1000;
};

struct View {
  glm::dmat4 world_from_vehicle{1.0};
  glm::dvec3 eye_point_vehicle{1.5, 0.37, 1.2};  // m
  // The eye's axes in the vehicle frame (columns x forward/view, y left, z up); identity for
  // a driver.
  glm::dmat3 vehicle_from_eye{1.0};
  std::optional<Orthographic> orthographic;
};

struct Lighting {
  Daylight daylight;
  std::optional<double> fog_visibility_m;  // meteorological optical range; empty = unlimited
};

struct Camera {
  glm::dvec3 eye_world{0.0};       // m, ENU
  glm::dmat4 world_from_eye{1.0};  // axes of the eye = vehicle axes (x forward, y left, z up)
  // Eye-relative world coordinates (world minus eye_world, ENU axes, m) to clip space: the
  // rotation and the projection only, so its float copy stays exact far from the origin.
  glm::dmat4 clip_from_eye{1.0};
  double vertical_fov_rad = 0.7854, aspect = 4.0 / 3.0, near_m = kNearPlaneM;
  double pixel_angle_rad = 0;      // vertical field of view over the image height
  double eye_height_m = 0;         // above the ground plane (the road's start height)
  bool orthographic = false;       // a parallel projection (View::orthographic)
};

struct FogInputs {
  bool enabled = false;
  double visibility_m = 0;         // meteorological optical range
  double beta_per_m = 0;           // extinction coefficient
  glm::dvec3 airlight_cd_m2{0.0};  // luminance of an infinitely deep fog (daylight airlight)
};

// A lamp that lights the frame, resolved in the world: its photometry's table layer, where it
// is and where it points (levelling and aim applied), and its dimming.
struct LampInput {
  bool ego = true;
  uint32_t vehicle_id = 0;       // traffic vehicle id (0 for the ego vehicle)
  int lamp_id = 0;               // the lamp set's id
  int layer = 0;                 // VehicleLamps::photometries() index
  glm::dvec3 position_world{0.0};
  glm::dmat3 world_from_lamp{1.0};
  double intensity_scale = 1.0;  // the set's dimming times the state's, [0, 1]
  // Traffic lamps: intensity towards the eye, cd (the analytic airlight takes the lamp as an
  // isotropic source of this intensity); ego lamps are ray-marched through their table.
  double intensity_towards_eye_cd = 0;
};

// A light that can dazzle the driver: an oncoming vehicle's headlamp, in world coordinates.
struct GlareSource {
  uint32_t vehicle_id = 0;
  int lamp_id = 0;
  glm::dvec3 position_world{0.0};  // m
  glm::dvec3 axis_world{1, 0, 0};  // the lamp's photometric axis (the vehicle's forward)
  double intensity_cd = 0;         // towards the eye (photometry, dimming)
  double distance_m = 0;           // from the eye
  // Illuminance at the eye on a plane facing the source, I T / d^2 with the fog's
  // transmittance T, lx (CIE 146's E_gl: at the angles where the veil matters, under 10 deg,
  // the plane facing the line of sight gets at most 1.5 % less).
  double e_eye_lx = 0;
  double angle_from_view_axis_deg = 0;
  bool in_view = false;            // inside the view frustum, in front of the eye (occlusion is the GPU's)
};

// CIE 146:2002 general disability glare equation: the veiling luminance per lux at the eye,
// L_veil / E = 10/theta^3 + (5/theta^2 + 0.1 p/theta) (1 + (A/62.5)^4) + 0.0025 p, theta in
// degrees (valid 0.1 to 100 deg; clamped to 0.1 below, 0 beyond 100), A the age in years, p the
// eye pigmentation factor. cd/m2 per lx.
double cie146_veil_per_lux(double theta_deg, double age_years, double pigmentation);
// Glare sources drawn with a veil (the GLARE pass): those in view with the largest E_eye.
inline constexpr size_t kMaxGlareSources = 32;

// A traffic vehicle's body: a box in its vehicle frame (ISO 8855, reference point on the
// ground under the rear axle), ending just behind its lamps so that they show.
struct TrafficBody {
  uint32_t vehicle_id = 0;
  glm::dmat4 world_from_vehicle{1.0};
};
inline constexpr double kBodyRearM = -0.9, kBodyFrontM = 3.65, kBodyHalfWidthM = 0.9;
inline constexpr double kBodyBottomM = 0.25, kBodyTopM = 1.45;
// Bodies drawn at most (nearest first); the validator bounds the state long before that.
inline constexpr size_t kMaxTrafficBodies = 1024;

struct Wetness {
  bool wet = false;
  double water_film_m = 0;          // m
  double rain_mm_per_h = 0;         // mm/h; 0 without rain
};

struct FrameInputs {
  Camera camera;
  SunPosition sun;          // azimuth clockwise from north, apparent elevation
  const char* sun_source = "given";  // "direction", "utc (SPA)", "default (south, 45 deg up)"
  Daylight daylight;
  FogInputs fog;
  std::vector<LampInput> lamps;            // lamps that are on and light the frame (<= kMaxLitLamps)
  size_t lamps_left_out = 0;               // traffic lamps beyond kMaxLitLamps (they still dazzle)
  std::vector<GlareSource> glare_sources;  // traffic lamps that are on
  std::vector<TrafficBody> traffic;        // every traffic vehicle, lamps on or off
  Wetness wetness;
  double exposure = 1.0;                   // 1/(cd/m2) before the tone curve
  // What the frame needs compiled in (before the renderer drops what it does not draw yet).
  Variant variant;
};

// Camera axes: GL view (x right, y up, looking down -z) from the eye (x forward, y left, z up).
glm::dmat4 view_from_world_rotation(const glm::dmat4& world_from_eye);
// Reversed-Z infinite perspective for glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE): depth 1 at
// the near plane, 0 at infinity, so visibility is unlimited and far precision stays high.
glm::dmat4 reversed_z_infinite_perspective(double vertical_fov_rad, double aspect, double near_m);
// Reversed-Z parallel projection: depth 1 at the near plane, 0 at far_m.
glm::dmat4 reversed_z_orthographic(double half_width_m, double half_height_m, double near_m, double far_m);
// Exposure that maps an 18 % grey card under the frame's horizontal illuminance to mid-grey.
double auto_exposure(const Daylight& d);
// Exposure for a fixed adaptation luminance L (cd/m2), shown as mid-grey: 0.18 / L.
double exposure_for_adaptation(double luminance_cd_m2);

// The core step: view and lighting given directly (tests, benchmarks).
FrameInputs frame_inputs(const View& view, const Lighting& lighting, const SceneDescription& scene, int width, int height);
// One lamp of a set on a vehicle at world_from_vehicle, with extra levelling (deg, positive
// down) and a dimming factor on top of the set's.
LampInput lamp_input(const VehicleLamps& lamps, const headlamps::LampSet& set, const headlamps::MountedLamp& lamp,
                     const glm::dmat4& world_from_vehicle, double extra_levelling_deg, double dimming);
// Adds lamps and sets the HEADLAMPS bit, and HEADLAMP_AIRLIGHT in fog (tests, assessment).
void add_lamps(FrameInputs& in, std::vector<LampInput> lamps);

// From a validated FrameState: pose, eye point, sun (direction, or SPA from UTC at the scene's
// geo-reference with the scene's or the state's pressure and temperature), weather, lamps (the state's units switched on the ego set) and traffic (the
// traffic set's low beams).
FrameInputs frame_inputs_from_state(const v1::FrameState& state, const SceneDescription& scene, const VehicleLamps& lamps,
                                    int width, int height);

}  // namespace roadlux::visual_server
