#include "roadlux/visual_server/frame_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/common.hpp>

#include "roadlux/protocol/pose.hpp"

namespace roadlux::visual_server {

namespace pr = roadlux::protocol;

glm::dmat4 view_from_world_rotation(const glm::dmat4& world_from_eye) {
  // Rows of viewFromEye: camera x = -vehicle y, camera y = vehicle z, camera z = -vehicle x.
  glm::dmat4 view_from_eye(0.0);
  view_from_eye[0] = {0, 0, -1, 0};  // column 0: image of eye x
  view_from_eye[1] = {-1, 0, 0, 0};  // column 1: image of eye y
  view_from_eye[2] = {0, 1, 0, 0};   // column 2: image of eye z
  view_from_eye[3] = {0, 0, 0, 1};
  glm::dmat4 rot = world_from_eye;
  rot[3] = {0, 0, 0, 1};
  return view_from_eye * glm::transpose(rot);  // inverse of a rotation is its transpose
}

glm::dmat4 reversed_z_infinite_perspective(double fovy, double aspect, double near_m) {
  const double f = 1.0 / std::tan(0.5 * fovy);
  glm::dmat4 m(0.0);
  m[0][0] = f / aspect;
  m[1][1] = f;
  m[2][3] = -1.0;    // w_clip = -z_view
  m[3][2] = near_m;  // z_clip = near, so depth = near / -z_view
  return m;
}

glm::dmat4 reversed_z_orthographic(double half_w, double half_h, double near_m, double far_m) {
  glm::dmat4 m(1.0);
  m[0][0] = 1.0 / half_w;
  m[1][1] = 1.0 / half_h;
  // z_ndc = (-z_view - far) / (near - far): 1 at the near plane, 0 at far.
  m[2][2] = -1.0 / (near_m - far_m);
  m[3][2] = -far_m / (near_m - far_m);
  return m;
}

double exposure_for_adaptation(double l) { return kGreyCardReflectance / std::max(l, 1e-6); }

double auto_exposure(const Daylight& d) {
  // Mid-grey card (18 %) at luminance 0.18 E/pi maps to 0.18 before the curve: exposure = pi/E.
  return std::numbers::pi / std::max(d.horizontal_illuminance_lx, kMinExposureIlluminanceLx);
}

FrameInputs frame_inputs(const View& view, const Lighting& lighting, const SceneDescription& scene, int width, int height) {
  FrameInputs in;
  Camera& c = in.camera;
  glm::dmat4 eye_offset(1.0);
  eye_offset[3] = glm::dvec4(view.eye_point_vehicle, 1.0);
  c.world_from_eye = view.world_from_vehicle * eye_offset * glm::dmat4(view.vehicle_from_eye);
  c.eye_world = glm::dvec3(c.world_from_eye[3]);
  c.vertical_fov_rad = scene.vertical_fov_rad;
  c.aspect = double(width) / double(height);
  c.near_m = kNearPlaneM;
  const glm::dmat4 projection =
      view.orthographic ? reversed_z_orthographic(view.orthographic->half_width_m, view.orthographic->half_height_m, c.near_m,
                                                  view.orthographic->far_m)
                        : reversed_z_infinite_perspective(c.vertical_fov_rad, c.aspect, c.near_m);
  c.clip_from_eye = projection * view_from_world_rotation(c.world_from_eye);
  c.pixel_angle_rad = scene.vertical_fov_rad / height;
  c.orthographic = view.orthographic.has_value();
  c.eye_height_m = c.eye_world.z - scene.road_start_enu.z;

  in.daylight = lighting.daylight;
  if (lighting.fog_visibility_m) {
    FogInputs& f = in.fog;
    f.enabled = true;
    f.visibility_m = *lighting.fog_visibility_m;
    f.beta_per_m = kKoschmiederContrastLog / f.visibility_m;
    f.airlight_cd_m2 = glm::dvec3(kFogAirlightAlbedo * in.daylight.horizontal_illuminance_lx / std::numbers::pi) *
                       glm::mix(glm::dvec3(1.0), in.daylight.sky_tint_rgb, 0.3);
  }
  in.exposure = auto_exposure(in.daylight);
  Variant v;
  if (scene.sky_ambient) v.bits |= kSkyAmbient;
  if (in.fog.enabled) v.bits |= kFog;
  in.variant = filter_variant(v);
  return in;
}

double cie146_veil_per_lux(double theta_deg, double age_years, double p) {
  if (theta_deg > 100.0) return 0.0;
  const double t = std::max(theta_deg, 0.1);
  const double age = 1.0 + std::pow(age_years / 62.5, 4.0);
  return 10.0 / (t * t * t) + (5.0 / (t * t) + 0.1 * p / t) * age + 0.0025 * p;
}

LampInput lamp_input(const VehicleLamps& lamps, const headlamps::LampSet& set, const headlamps::MountedLamp& lamp,
                     const glm::dmat4& world_from_vehicle, double extra_levelling_deg, double dimming) {
  LampInput li;
  li.lamp_id = lamp.id;
  li.layer = std::max(lamps.layer_of(lamp.photometry.get()), 0);
  li.position_world = glm::dvec3(world_from_vehicle * glm::dvec4(lamp.position_m, 1.0));
  li.world_from_lamp = glm::dmat3(world_from_vehicle) * lamp.vehicle_from_lamp(set.levelling_pitch_deg + extra_levelling_deg);
  li.intensity_scale = lamp.dimming * dimming;
  return li;
}

void add_lamps(FrameInputs& in, std::vector<LampInput> lamps) {
  in.lamps.insert(in.lamps.end(), lamps.begin(), lamps.end());
  if (in.lamps.empty()) return;
  uint32_t bits = in.variant.bits | kHeadlamps;
  if (in.fog.enabled) bits |= kHeadlampAirlight;
  in.variant = filter_variant(Variant{bits});
}

FrameInputs frame_inputs_from_state(const v1::FrameState& s, const SceneDescription& scene, const VehicleLamps& lamps,
                                    int width, int height) {
  View view;
  view.world_from_vehicle = pr::matrix_from_pose(s.ego_pose());
  view.eye_point_vehicle = s.has_eye_point() ? pr::to_glm(s.eye_point()) : scene.default_eye_point;
  SunPosition sun{std::numbers::pi, std::numbers::pi / 4};  // no sun given: south, 45 deg up
  const char* sun_source = "default (south, 45 deg up)";
  double clearness = 1.0;
  if (s.has_sun()) {
    if (s.sun().has_direction()) {
      // Any finite azimuth is taken and wrapped into [0, 2 pi): -90 deg is west.
      double az = std::fmod(s.sun().direction().azimuth_rad(), 2.0 * std::numbers::pi);
      if (az < 0) az += 2.0 * std::numbers::pi;
      sun = {az, s.sun().direction().elevation_rad()};
      sun_source = "direction";
    } else if (s.sun().source_case() == v1::Sun::kUtcUnixS) {
      SpaAtmosphere atm;
      atm.elevation_m = scene.geo_reference.height_m;
      atm.pressure_hpa = s.sun().has_pressure_hpa() ? s.sun().pressure_hpa() : scene.pressure_hpa;
      atm.temperature_c = s.sun().has_temperature_c() ? s.sun().temperature_c() : scene.temperature_c;
      sun = sun_position_spa(s.sun().utc_unix_s(), scene.geo_reference.lat_deg, scene.geo_reference.lon_deg, atm);
      sun_source = "utc (SPA)";
    }
    if (s.sun().has_clearness()) clearness = s.sun().clearness();
  }
  Lighting lighting;
  lighting.daylight = clear_sky_daylight(sun, clearness);
  if (s.has_weather() && s.weather().has_fog_visibility_m()) lighting.fog_visibility_m = s.weather().fog_visibility_m();
  FrameInputs in = frame_inputs(view, lighting, scene, width, height);
  in.sun = sun;
  in.sun_source = sun_source;

  const glm::dvec3 eye = in.camera.eye_world;
  std::vector<LampInput> lit;
  for (const v1::Headlamp& h : s.headlamps()) {
    if (!h.on()) continue;
    const headlamps::BeamRole role = h.beam() == v1::BEAM_HIGH ? headlamps::BeamRole::kHigh : headlamps::BeamRole::kLow;
    // Dimming 0 is the field's absence (proto3), read as full intensity.
    const double dimming = h.has_dimming() ? h.dimming() : 1.0;
    const double levelling = h.has_levelling_deg() ? h.levelling_deg() : 0.0;
    for (const headlamps::MountedLamp& l : lamps.ego().lamps)
      if (static_cast<uint32_t>(l.unit) == h.id() && l.role == role)
        lit.push_back(lamp_input(lamps, lamps.ego(), l, view.world_from_vehicle, levelling, dimming));
  }
  const size_t ego_lit = lit.size();
  std::vector<LampInput> traffic;
  for (const v1::TrafficVehicle& t : s.traffic()) {
    const glm::dmat4 world_from_vehicle = pr::matrix_from_pose(t.pose());
    in.traffic.push_back({t.id(), world_from_vehicle});
    if (!t.lamps_on()) continue;
    const glm::dvec3 forward = glm::dvec3(world_from_vehicle[0]);
    for (const headlamps::MountedLamp& l : lamps.traffic().lamps) {
      if (l.role != headlamps::BeamRole::kLow) continue;
      LampInput li = lamp_input(lamps, lamps.traffic(), l, world_from_vehicle, 0.0, 1.0);
      li.ego = false;
      li.vehicle_id = t.id();
      GlareSource g;
      g.vehicle_id = t.id();
      g.lamp_id = l.id;
      g.position_world = li.position_world;
      g.axis_world = forward;
      const glm::dvec3 to_eye = eye - li.position_world;
      g.distance_m = std::max(glm::length(to_eye), 1e-3);
      g.intensity_cd = l.photometry->intensity(glm::transpose(li.world_from_lamp) * to_eye) * li.intensity_scale;
      const double transmittance = in.fog.enabled ? std::exp(-in.fog.beta_per_m * g.distance_m) : 1.0;
      g.e_eye_lx = g.intensity_cd * transmittance / (g.distance_m * g.distance_m);
      const glm::dvec3 view_axis = glm::dvec3(in.camera.world_from_eye[0]);
      const glm::dvec3 from_eye = -to_eye / g.distance_m;
      g.angle_from_view_axis_deg = 2.0 * std::asin(std::min(0.5 * glm::length(from_eye - view_axis), 1.0)) * 180.0 / std::numbers::pi;
      const glm::dvec4 clip = in.camera.clip_from_eye * glm::dvec4(-to_eye, 1.0);
      g.in_view = clip.w > in.camera.near_m * 0.5 && std::abs(clip.x) <= clip.w && std::abs(clip.y) <= clip.w;
      in.glare_sources.push_back(g);
      li.intensity_towards_eye_cd = g.intensity_cd;
      traffic.push_back(li);
    }
  }
  if (in.traffic.size() > kMaxTrafficBodies) {
    std::stable_sort(in.traffic.begin(), in.traffic.end(), [&](const TrafficBody& a, const TrafficBody& b) {
      return glm::length(glm::dvec3(a.world_from_vehicle[3]) - eye) < glm::length(glm::dvec3(b.world_from_vehicle[3]) - eye);
    });
    in.traffic.resize(kMaxTrafficBodies);
  }
  // Nearest traffic lamps first; ties keep the state's order.
  std::stable_sort(traffic.begin(), traffic.end(), [&](const LampInput& a, const LampInput& b) {
    return glm::length(a.position_world - eye) < glm::length(b.position_world - eye);
  });
  const size_t room = kMaxLitLamps > ego_lit ? kMaxLitLamps - ego_lit : 0;
  in.lamps_left_out = traffic.size() > room ? traffic.size() - room : 0;
  if (traffic.size() > room) traffic.resize(room);
  lit.insert(lit.end(), traffic.begin(), traffic.end());
  if (lit.size() > kMaxLitLamps) {  // a set with more than 16 lamps of one beam
    lit.resize(kMaxLitLamps);
  }
  add_lamps(in, std::move(lit));
  if (s.has_weather()) {
    const v1::Weather& w = s.weather();
    in.wetness.wet = w.road_surface() == v1::ROAD_SURFACE_WET;
    in.wetness.water_film_m = in.wetness.wet ? w.water_film_depth_m() : 0.0;
    in.wetness.rain_mm_per_h = w.precipitation() == v1::PRECIPITATION_RAIN ? w.precipitation_rate_mm_per_h() : 0.0;
  }
  Variant v = in.variant;
  if (std::any_of(in.glare_sources.begin(), in.glare_sources.end(), [](const GlareSource& g) { return g.in_view && g.e_eye_lx > 0; }))
    v.bits |= kGlare;
  in.variant = filter_variant(v);
  return in;
}

}  // namespace roadlux::visual_server
