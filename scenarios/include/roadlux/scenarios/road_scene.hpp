#pragma once
// The road model: a geo-referenced road described by a JSON file (docs/formats.md#scene), and
// the triangle mesh built from it in the ENU world frame, cut into tiles with a double origin
// each so that the GPU only sees small coordinates (DESIGN.md, Precision). It lives in
// scenarios/ because recorded drives need road geometry too; the renderer draws it.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "roadlux/support/error.hpp"

namespace roadlux::scenarios {

struct GeoPoint {
  double lat_deg = 0, lon_deg = 0, height_m = 0;  // WGS84
};

struct RoadSegment {
  enum class Kind { kStraight, kArc };
  Kind kind = Kind::kStraight;
  double length_m = 0;
  double curvature_per_m = 0;  // 1/m, positive = turning left (counter-clockwise)
};

enum class MarkingStyle { kNone, kSolid, kDashed };

// A surface's BTF material (docs/formats.md#scene): a dry and a wet compressed BTF (cmf .btfc),
// tiled over the surface with the BTF's x axis along the road (tangent = direction of travel),
// y to its left, z up.
struct BtfSurface {
  std::string dry, wet;        // .btfc paths, resolved like lamp sets ("roadlux:" = shipped); either may be empty
  double tile_along_m = 0;     // the tile's physical size along the road, m; 0: the file's provenance
  double tile_across_m = 0;    // across the road, m; 0: as along
  // Film depth at which the wet BTF alone is drawn, mm: below it (and above 0) the renderer
  // blends dry and wet (visual_server/src/btf_blend.hpp).
  double full_wet_film_mm = 1.0;
  bool any() const { return !dry.empty() || !wet.empty(); }
};

// What a surface of the scene is made of: the Phong baseline's parameters, and optionally a BTF
// (which replaces Phong for that surface where the renderer draws BTFs).
struct SurfaceMaterial {
  std::array<float, 3> albedo{0.1f, 0.1f, 0.1f};  // linear Rec.709 reflectance
  float specular = 0.0f;                           // Blinn-Phong specular reflectance
  float shininess = 16.0f;                         // Blinn-Phong exponent
  BtfSurface btf;
};

// Material slots, in the order the shader's material table holds them.
// kVehicle: the bodies of traffic vehicles (not part of the road mesh).
enum MaterialId : int { kGround = 0, kVerge, kShoulder, kAsphalt, kMarking, kVehicle, kMaterialCount };
// The slot's key in a scene file's "materials": "ground", "verge", ...
const char* material_name(int id);

struct SceneDescription {
  std::string name = "unnamed";
  std::string source;  // file it came from, for messages
  GeoPoint geo_reference;
  glm::dvec3 road_start_enu{0.0};  // m
  double road_heading_rad = 0;     // direction of travel at the start, counter-clockwise from east
  std::vector<RoadSegment> segments;
  int lane_count = 2;
  double lane_width_m = 3.5;
  double shoulder_width_m = 1.0;
  double verge_width_m = 3.0;
  double marking_width_m = 0.15;
  MarkingStyle edge_marking = MarkingStyle::kSolid;
  MarkingStyle lane_marking = MarkingStyle::kDashed;
  double dash_length_m = 3.0;
  double dash_gap_m = 9.0;
  std::array<SurfaceMaterial, kMaterialCount> materials{};
  bool sky_ambient = true;                // false: sun only (for known-answer tests)
  glm::dvec3 default_eye_point{1.5, 0.37, 1.2};  // m, vehicle frame
  double vertical_fov_rad = 0.7854;       // 45 deg
  // Annual mean air pressure and temperature at the site, for the sun's refraction (SPA).
  double pressure_hpa = 1013.25;
  double temperature_c = 12.0;
  // The driver whose eye the glare veil is for (CIE 146:2002 general disability glare).
  double observer_age_years = 40.0;
  double eye_pigmentation = 0.5;          // 0 very dark eyes, 0.5 brown, 1.0 light blue
  // Lamp sets (docs/formats.md#lamp-set-json), paths resolved against the scene file's
  // folder; empty: the shipped lampset-a.json.
  std::string ego_lamp_set, traffic_lamp_set;
  // Further ego sets, by tag, that a frame state may switch to (FrameState.ego_lamp_set).
  std::vector<std::pair<std::string, std::string>> ego_lamp_sets;

  double road_length_m() const;
};

inline constexpr size_t kMaxEgoLampSets = 4;

// Parses a scene from JSON text; `source` names the file in messages ("file: key: what was
// expected").
Result<SceneDescription> parse_scene(const std::string& json_text, const std::string& source);
// A scene file is read only if it is a regular file of at most kMaxSceneFileBytes.
inline constexpr uint64_t kMaxSceneFileBytes = 16u << 20;
Result<SceneDescription> load_scene_file(const std::string& path);
// The scene used when none is given: a 1.2 km two-lane road, straight then a left bend.
SceneDescription builtin_scene();

// A point of the road's centreline at arc length s.
struct CenterlinePoint {
  glm::dvec3 position_enu;  // m
  double heading_rad;       // counter-clockwise from east
};
CenterlinePoint centerline_at(const SceneDescription& scene, double s_m);

// Interleaved vertex: position relative to its tile's origin (m), normal, material id, and the
// surface frame a BTF needs: arc length along the road from the tile's start_s_m and lateral
// offset from the centreline (m, positive left), and the road's direction (cos, sin of the
// heading; the tangent t, with n = +z and b = n x t).
struct RoadVertex {
  float position[3];
  float normal[3];
  float material;
  float surface[2];
  float tangent[2];
};

// A piece of the road mesh. Its origin is a world position in double; its vertices are small
// floats relative to it, so they keep sub-millimetre precision anywhere within the validator's
// 1.2e6 m (float spacing at 100 m is 8 um, at 1e6 m 0.06 m).
struct RoadTile {
  glm::dvec3 origin_enu{0.0};          // m, world
  glm::dvec3 bounds_min{0.0}, bounds_max{0.0};  // m, relative to the origin
  double start_s_m = 0;                // arc length of the tile's start (vertex surface[0] counts from it)
  std::vector<RoadVertex> vertices;    // triangle list, grouped by material (ascending)
  // vertices[material_first[m], material_first[m + 1]) are material m's triangles.
  std::array<uint32_t, kMaterialCount + 1> material_first{};
};

struct RoadMesh {
  std::vector<RoadTile> tiles;
  double length_m = 0;
  size_t vertex_count() const;
};

// Bound on the mesh a scene may ask for: 8 million vertices, 224 MB (the built-in 1.2 km road
// needs about 12 000). parse_scene refuses a scene whose estimate is larger, before anything
// is built: a long road with millimetre dashes must not exhaust memory on load-scene.
inline constexpr size_t kMaxRoadVertices = 8'000'000;
// An upper bound on build_road_mesh's vertex count, from the sample and band counts alone.
double estimated_road_vertices(const SceneDescription& scene, double max_step_m = 4.0, double tile_length_m = 50.0);

// Tessellates the road: cross-section bands (verge, shoulder, edge lines, lanes, lane lines),
// sampled along arcs at most every `max_step_m` (closer where the chord would leave the arc
// by more than 2 mm), at every dash, segment and tile boundary, in tiles of about
// `tile_length_m` along the road.
RoadMesh build_road_mesh(const SceneDescription& scene, double max_step_m = 4.0, double tile_length_m = 50.0);

}  // namespace roadlux::scenarios
