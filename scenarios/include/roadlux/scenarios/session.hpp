#pragma once
// Headlight-assessment sessions (`roadlux session run SESSION.json --report DIR`): a scripted
// night drive on a scene's road, stopped at given distances, for two (or more) lamp sets and
// weather variants. Per stop, variant and set: the driver's view rendered by the server's
// renderer (EXR in cd/m2, PNG), the IIHS-style reach along the road edges, the illuminance at
// an oncoming driver's eye and the CIE 146 veil it causes, and the road illuminance rendered
// top-down beside the photometric model's. docs/formats.md#session-json states the file and
// the definitions.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "roadlux/headlamps/lamp_set.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::scenarios {

struct SessionVariant {
  std::string name;
  bool wet = false;
  double water_film_m = 0;               // m, when wet
  double rain_mm_per_h = 0;              // mm/h
  std::optional<double> fog_visibility_m;  // m; absent: clear air
};

struct SessionStop {
  double s_m = 0;                  // arc length along the scene's road where the ego stands
  std::optional<double> oncoming_m;  // an oncoming vehicle this far ahead (arc length), lamps on
};

struct Session {
  std::string name, source;  // source: the session file, for messages
  std::string scene_path;    // resolved against the session file's folder
  SceneDescription scene;
  std::vector<std::pair<std::string, std::string>> lamp_sets;  // tag ("A"), path (resolved)
  headlamps::BeamRole beam = headlamps::BeamRole::kLow;
  std::vector<SessionVariant> variants;
  std::vector<SessionStop> stops;
  double sun_azimuth_rad = 0, sun_elevation_rad = -0.35;  // clockwise from north; night
  int width = 640, height = 360;  // frame, px
  double reach_max_m = 300;       // how far ahead the edges are scanned
  double eye_height_m = 1.1;      // the oncoming driver's eye
  double edge_height_m = 0.25;    // the reach sensors
};

// Bounds: the work is sets x variants x stops frames.
inline constexpr size_t kMaxSessionSets = 4, kMaxSessionVariants = 8, kMaxSessionStops = 16;

// Errors name the file and the key ("night.json: variants[1].fog_visibility_m: ...").
Result<Session> load_session(const std::string& path);

// The numbers of one stop, variant and set, from the photometric model on the scene's road
// (definitions in report.json and docs/formats.md#session-json).
struct StopMetrics {
  double reach5_right_m = 0, reach5_left_m = 0, reach1_right_m = 0, reach1_left_m = 0;
  std::optional<double> oncoming_eye_lx, oncoming_veil_cd_m2;  // when the stop has an oncoming vehicle
};
StopMetrics measure_stop(const Session& session, const headlamps::LampSet& set, const SessionVariant& variant,
                         const SessionStop& stop);

struct SessionProgress {
  size_t done = 0, total = 0;
  std::string what;
};

// Writes DIR/report.json, report.md, report.html (self-contained) and DIR/frames/, DIR/road/.
// Needs an OpenGL 4.5 context (headless EGL: llvmpipe here, a GPU elsewhere). The same inputs
// give the same report.json, byte for byte.
Result<std::string> run_session(const Session& session, const std::string& report_dir,
                                const std::function<void(const SessionProgress&)>& progress = {});

}  // namespace roadlux::scenarios
