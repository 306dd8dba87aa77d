#include "roadlux/support/read_file.hpp"
#include "roadlux/scenarios/road_scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string_view>

#include <GeographicLib/LocalCartesian.hpp>
#include <glm/common.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace roadlux::scenarios {
namespace {

using nlohmann::json;

constexpr double kDeg = std::numbers::pi / 180.0;

// Thrown inside the parser only; parse_scene turns it into the Error it returns.
struct ParseFailure {
  std::string message;
};

// Reads typed values out of a JSON object, naming the file and key path in every error.
class Reader {
 public:
  Reader(const json& j, std::string source, std::string path) : j_(j), source_(std::move(source)), path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ParseFailure{fmt::format("{}: {}: {}", source_, join(key), what)};
  }
  std::string join(const std::string& key) const { return path_.empty() ? key : (key.empty() ? path_ : path_ + "." + key); }

  bool has(const std::string& key) const { return j_.is_object() && j_.contains(key); }

  double number(const std::string& key, double fallback, double lo, double hi, bool required = false) const {
    if (!has(key)) {
      if (required) fail(key, "is required (a number)");
      return fallback;
    }
    const json& v = j_.at(key);
    if (!v.is_number()) fail(key, fmt::format("expected a number, got {}", v.dump()));
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) fail(key, fmt::format("expected a number in [{}, {}], got {}", lo, hi, d));
    return d;
  }

  std::string string(const std::string& key, const std::string& fallback) const {
    if (!has(key)) return fallback;
    const json& v = j_.at(key);
    if (!v.is_string()) fail(key, fmt::format("expected a string, got {}", v.dump()));
    return v.get<std::string>();
  }

  bool boolean(const std::string& key, bool fallback) const {
    if (!has(key)) return fallback;
    const json& v = j_.at(key);
    if (!v.is_boolean()) fail(key, fmt::format("expected true or false, got {}", v.dump()));
    return v.get<bool>();
  }

  std::array<double, 3> triple(const std::string& key, std::array<double, 3> fallback, double lo, double hi) const {
    if (!has(key)) return fallback;
    const json& v = j_.at(key);
    if (!v.is_array() || v.size() != 3) fail(key, fmt::format("expected an array of 3 numbers, got {}", v.dump()));
    std::array<double, 3> out{};
    for (size_t i = 0; i < 3; ++i) {
      if (!v[i].is_number()) fail(fmt::format("{}[{}]", key, i), fmt::format("expected a number, got {}", v[i].dump()));
      out[i] = v[i].get<double>();
      if (out[i] < lo || out[i] > hi) fail(fmt::format("{}[{}]", key, i), fmt::format("expected a number in [{}, {}], got {}", lo, hi, out[i]));
    }
    return out;
  }

  Reader object(const std::string& key) const {
    static const json kEmpty = json::object();
    if (!has(key)) return Reader(kEmpty, source_, join(key));
    const json& v = j_.at(key);
    if (!v.is_object()) fail(key, fmt::format("expected an object, got {}", v.dump()));
    return Reader(v, source_, join(key));
  }

  const json& raw(const std::string& key) const { return j_.at(key); }
  // The keys of this object, in file order (nlohmann keeps them sorted: that order).
  std::vector<std::string> keys() const {
    std::vector<std::string> out;
    if (j_.is_object())
      for (const auto& [k, v] : j_.items()) out.push_back(k);
    return out;
  }
  const std::string& source() const { return source_; }

  // Every key present must be one of `allowed`: a misspelt key is an error, not a silent default.
  void only(std::initializer_list<const char*> allowed) const {
    if (!j_.is_object()) return;
    for (const auto& [k, v] : j_.items()) {
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; }))
        fail(k, fmt::format("unknown key (expected one of: {})", fmt::join(allowed, ", ")));
    }
  }

 private:
  const json& j_;
  std::string source_;
  std::string path_;
};

MarkingStyle marking_style(const Reader& r, const std::string& key, MarkingStyle fallback) {
  const std::string s = r.string(key, "");
  if (s.empty()) return fallback;
  if (s == "none") return MarkingStyle::kNone;
  if (s == "solid") return MarkingStyle::kSolid;
  if (s == "dashed") return MarkingStyle::kDashed;
  r.fail(key, fmt::format("expected \"none\", \"solid\" or \"dashed\", got \"{}\"", s));
}

// A file a scene names, beside or below the scene file only (a scene loaded inside the server's
// asset root cannot name a file outside it), or "roadlux:..." for a shipped file.
std::string scene_relative_path(const Reader& r, const std::string& key, const std::string& rel, const std::filesystem::path& dir) {
  if (rel.rfind("roadlux:", 0) == 0) {  // a shipped file, found by the renderer
    for (const auto& part : std::filesystem::path(rel.substr(8)))
      if (part == "..") r.fail(key, fmt::format("\"{}\": must not leave the shipped files", rel));
    return rel;
  }
  const std::filesystem::path p(rel);
  if (p.is_absolute()) r.fail(key, fmt::format("\"{}\": give a path relative to the scene file", rel));
  for (const auto& part : p)
    if (part == "..") r.fail(key, fmt::format("\"{}\": must not leave the scene file's folder", rel));
  return (dir / p).string();
}

BtfSurface read_btf(const Reader& r, const std::filesystem::path& dir) {
  BtfSurface b;
  r.only({"dry", "wet", "tile_m", "full_wet_film_mm"});
  for (const char* key : {"dry", "wet"}) {
    const std::string rel = r.string(key, "");
    if (r.has(key) && rel.empty()) r.fail(key, "expected the path of a .btfc");
    if (!rel.empty()) (std::string_view(key) == "dry" ? b.dry : b.wet) = scene_relative_path(r, key, rel, dir);
  }
  if (r.has("tile_m")) {
    const json& v = r.raw("tile_m");
    if (v.is_number()) {
      b.tile_along_m = b.tile_across_m = r.number("tile_m", 0, 1e-4, 100.0);
    } else if (v.is_array() && v.size() == 2 && v[0].is_number() && v[1].is_number()) {
      b.tile_along_m = v[0].get<double>(), b.tile_across_m = v[1].get<double>();
      for (double t : {b.tile_along_m, b.tile_across_m})
        if (!(t >= 1e-4 && t <= 100.0)) r.fail("tile_m", fmt::format("expected sizes in [0.0001, 100] m, got {}", v.dump()));
    } else {
      r.fail("tile_m", fmt::format("expected a size in metres or [along, across], got {}", v.dump()));
    }
  }
  b.full_wet_film_mm = r.number("full_wet_film_mm", b.full_wet_film_mm, 0.01, 100.0);
  if (!b.any()) r.fail("", "names neither a dry nor a wet .btfc");
  return b;
}

SurfaceMaterial read_material(const Reader& r, SurfaceMaterial m, const std::filesystem::path& dir, bool btf_allowed) {
  r.only({"albedo", "specular", "shininess", "btf"});
  if (r.has("btf")) {
    if (!btf_allowed) r.fail("btf", "only the road's surfaces (verge, shoulder, asphalt, marking) take a BTF");
    m.btf = read_btf(r.object("btf"), dir);
  }
  const auto a = r.triple("albedo", {m.albedo[0], m.albedo[1], m.albedo[2]}, 0.0, 1.0);
  m.albedo = {static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2])};
  m.specular = static_cast<float>(r.number("specular", m.specular, 0.0, 1.0));
  m.shininess = static_cast<float>(r.number("shininess", m.shininess, 1.0, 10000.0));
  return m;
}

SceneDescription defaults() {
  SceneDescription s;
  s.materials[kGround] = {{0.08f, 0.14f, 0.05f}, 0.0f, 1.0f};   // grass seen from afar
  s.materials[kVerge] = {{0.10f, 0.17f, 0.06f}, 0.0f, 1.0f};    // mown grass
  s.materials[kShoulder] = {{0.16f, 0.15f, 0.14f}, 0.01f, 20.0f};  // lighter, worn asphalt
  s.materials[kAsphalt] = {{0.09f, 0.09f, 0.09f}, 0.02f, 30.0f};   // dry asphalt, ~0.07-0.12
  s.materials[kMarking] = {{0.75f, 0.75f, 0.72f}, 0.03f, 20.0f};   // white paint without beads
  s.materials[kVehicle] = {{0.05f, 0.05f, 0.06f}, 0.05f, 60.0f};   // dark car paint, clear-coat sheen
  return s;
}

}  // namespace

double SceneDescription::road_length_m() const {
  double l = 0;
  for (const auto& seg : segments) l += seg.length_m;
  return l;
}

Result<SceneDescription> parse_scene(const std::string& text, const std::string& source) {
  try {
    json j;
    try {
      j = json::parse(text);
    } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers like 1e999
      throw ParseFailure{fmt::format("{}: not valid JSON: {}", source, e.what())};
    }
    if (!j.is_object()) throw ParseFailure{fmt::format("{}: expected a JSON object at the top level", source)};
    Reader top(j, source, "");
    top.only({"name", "geo_reference", "road", "materials", "lighting", "eye_point_m", "camera", "lamps", "observer", "atmosphere"});
    SceneDescription s = defaults();
    s.source = source;
    s.name = top.string("name", s.name);

    Reader geo = top.object("geo_reference");
    geo.only({"lat_deg", "lon_deg", "height_m"});
    s.geo_reference = {geo.number("lat_deg", 0, -90, 90, true), geo.number("lon_deg", 0, -180, 180, true),
                       geo.number("height_m", 0, -500, 9000)};

    Reader road = top.object("road");
    road.only({"start", "heading_deg", "segments", "lanes", "shoulder_width_m", "verge_width_m", "markings"});
    Reader start = road.object("start");
    start.only({"east_m", "north_m", "lat_deg", "lon_deg", "height_m"});
    if (start.has("lat_deg") || start.has("lon_deg")) {
      // GeographicLib places the WGS84 start point in the scene's ENU frame.
      const GeographicLib::LocalCartesian lc(s.geo_reference.lat_deg, s.geo_reference.lon_deg,
                                             s.geo_reference.height_m);
      double e = 0, n = 0, u = 0;
      lc.Forward(start.number("lat_deg", 0, -90, 90, true), start.number("lon_deg", 0, -180, 180, true),
                 start.number("height_m", s.geo_reference.height_m, -500, 9000), e, n, u);
      s.road_start_enu = {e, n, u};
    } else {
      s.road_start_enu = {start.number("east_m", 0, -1e6, 1e6), start.number("north_m", 0, -1e6, 1e6), 0.0};
    }
    s.road_heading_rad = road.number("heading_deg", 0, -360, 360) * kDeg;

    if (!road.has("segments")) road.fail("segments", "is required (a list of {\"type\": \"straight\"|\"arc\", ...})");
    const json& segs = road.raw("segments");
    if (!segs.is_array() || segs.empty()) road.fail("segments", "expected a non-empty array");
    for (size_t i = 0; i < segs.size(); ++i) {
      Reader seg(segs[i], source, road.join(fmt::format("segments[{}]", i)));
      if (!segs[i].is_object()) seg.fail("", "expected an object");
      seg.only({"type", "length_m", "curvature_per_m", "radius_m"});
      RoadSegment rs;
      const std::string type = seg.string("type", "");
      rs.length_m = seg.number("length_m", 0, 1e-3, 1e5, true);
      if (type == "straight") {
        rs.kind = RoadSegment::Kind::kStraight;
      } else if (type == "arc") {
        rs.kind = RoadSegment::Kind::kArc;
        if (seg.has("radius_m")) {
          const double r = seg.number("radius_m", 0, -1e7, 1e7);
          if (std::abs(r) < 5.0) seg.fail("radius_m", fmt::format("expected |radius| >= 5 m, got {}", r));
          rs.curvature_per_m = 1.0 / r;
        } else {
          rs.curvature_per_m = seg.number("curvature_per_m", 0, -0.2, 0.2, true);
        }
      } else {
        seg.fail("type", fmt::format("expected \"straight\" or \"arc\", got \"{}\"", type));
      }
      s.segments.push_back(rs);
    }

    Reader lanes = road.object("lanes");
    lanes.only({"count", "width_m"});
    s.lane_count = static_cast<int>(lanes.number("count", s.lane_count, 1, 8));
    if (lanes.has("count") && !lanes.raw("count").is_number_integer()) lanes.fail("count", "expected an integer");
    s.lane_width_m = lanes.number("width_m", s.lane_width_m, 2.0, 6.0);
    s.shoulder_width_m = road.number("shoulder_width_m", s.shoulder_width_m, 0.0, 10.0);
    s.verge_width_m = road.number("verge_width_m", s.verge_width_m, 0.0, 50.0);

    Reader mk = road.object("markings");
    mk.only({"width_m", "edge", "lanes", "dash_m", "gap_m"});
    s.marking_width_m = mk.number("width_m", s.marking_width_m, 0.05, 0.5);
    s.edge_marking = marking_style(mk, "edge", s.edge_marking);
    s.lane_marking = marking_style(mk, "lanes", s.lane_marking);
    s.dash_length_m = mk.number("dash_m", s.dash_length_m, 0.1, 100.0);
    s.dash_gap_m = mk.number("gap_m", s.dash_gap_m, 0.1, 100.0);

    Reader mats = top.object("materials");
    mats.only({"ground", "verge", "shoulder", "asphalt", "marking", "vehicle"});
    const std::filesystem::path dir = std::filesystem::path(source).parent_path();
    for (int m = 0; m < kMaterialCount; ++m)
      s.materials[m] = read_material(mats.object(material_name(m)), s.materials[m], dir, m != kGround && m != kVehicle);

    const double vertices = estimated_road_vertices(s);
    if (vertices > static_cast<double>(kMaxRoadVertices))
      road.fail("", fmt::format("the road needs about {:.3g} vertices (length {:.0f} m, dashes every {} m, {} lanes), "
                                "more than the {} this renderer takes; use fewer or longer segments or longer dashes",
                                vertices, s.road_length_m(), s.dash_length_m + s.dash_gap_m, s.lane_count, kMaxRoadVertices));

    Reader light = top.object("lighting");
    light.only({"sky_ambient"});
    s.sky_ambient = light.boolean("sky_ambient", s.sky_ambient);

    const auto eye = top.triple("eye_point_m", {s.default_eye_point.x, s.default_eye_point.y, s.default_eye_point.z}, -10, 10);
    s.default_eye_point = {eye[0], eye[1], eye[2]};
    Reader cam = top.object("camera");
    cam.only({"vertical_fov_deg"});
    s.vertical_fov_rad = cam.number("vertical_fov_deg", 45.0, 5.0, 150.0) * kDeg;

    Reader atmosphere = top.object("atmosphere");
    atmosphere.only({"pressure_hpa", "temperature_c"});
    s.pressure_hpa = atmosphere.number("pressure_hpa", s.pressure_hpa, 300.0, 1100.0);
    s.temperature_c = atmosphere.number("temperature_c", s.temperature_c, -60.0, 60.0);

    Reader observer = top.object("observer");
    observer.only({"age_years", "eye_pigmentation"});
    s.observer_age_years = observer.number("age_years", s.observer_age_years, 1.0, 100.0);
    s.eye_pigmentation = observer.number("eye_pigmentation", s.eye_pigmentation, 0.0, 1.0);

    Reader lamps = top.object("lamps");
    lamps.only({"ego", "traffic", "ego_sets"});
    auto lamp_set = [&](const char* key) -> std::string {
      const std::string rel = lamps.string(key, "");
      return rel.empty() ? std::string() : scene_relative_path(lamps, key, rel, dir);
    };
    s.ego_lamp_set = lamp_set("ego");
    s.traffic_lamp_set = lamp_set("traffic");
    // Alternative ego sets a frame state may switch to (FrameState.ego_lamp_set = tag).
    const Reader sets = lamps.object("ego_sets");
    const auto tags = sets.keys();
    if (tags.size() > kMaxEgoLampSets)
      lamps.fail("ego_sets", fmt::format("{} sets, at most {}", tags.size(), kMaxEgoLampSets));
    for (const std::string& tag : tags) {
      const bool ok_tag = !tag.empty() && tag.size() <= 32 && std::all_of(tag.begin(), tag.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
      });
      if (!ok_tag) sets.fail(tag, "a tag is 1 to 32 letters, digits, - or _");
      const std::string rel = sets.string(tag, "");
      if (rel.empty()) sets.fail(tag, "expected the path of a lamp set");
      s.ego_lamp_sets.emplace_back(tag, scene_relative_path(sets, tag, rel, dir));
    }
    return s;
  } catch (const ParseFailure& e) {
    return make_error(e.message);
  } catch (const json::exception& e) {  // no JSON error may cross the module
    return make_error(fmt::format("{}: {}", source, e.what()));
  }
}

Result<SceneDescription> load_scene_file(const std::string& path) {
  auto text = support::read_regular_file(path, kMaxSceneFileBytes, "scene file");
  if (!text) return text.error();
  return parse_scene(*text, path);
}

SceneDescription builtin_scene() {
  SceneDescription s = defaults();
  s.name = "builtin-country-road";
  s.source = "<builtin>";
  s.geo_reference = {48.7764, 2.0810, 160.0};  // near Guyancourt, France
  s.road_heading_rad = 0.0;                    // heading east
  s.segments = {{RoadSegment::Kind::kStraight, 400.0, 0.0},
                {RoadSegment::Kind::kArc, 300.0, 1.0 / 400.0},
                {RoadSegment::Kind::kStraight, 500.0, 0.0}};
  return s;
}

CenterlinePoint centerline_at(const SceneDescription& scene, double s_m) {
  glm::dvec3 p = scene.road_start_enu;
  double h = scene.road_heading_rad;
  double left = std::max(s_m, 0.0);
  for (size_t i = 0; i < scene.segments.size(); ++i) {
    const auto& seg = scene.segments[i];
    const bool last = i + 1 == scene.segments.size();
    const double ds = last ? left : std::min(left, seg.length_m);  // the last one extends past its end
    const double k = seg.kind == RoadSegment::Kind::kArc ? seg.curvature_per_m : 0.0;
    // Chord of a constant-curvature arc: |chord| = ds * sinc(k ds / 2), direction h + k ds / 2.
    // The sinc form stays exact as k -> 0, unlike (sin(h + k ds) - sin h) / k.
    const double half = 0.5 * k * ds;
    const double sinc = std::abs(half) < 1e-6 ? 1.0 - half * half / 6.0 : std::sin(half) / half;
    p.x += ds * sinc * std::cos(h + half);
    p.y += ds * sinc * std::sin(h + half);
    h += k * ds;
    left -= ds;
    if (left <= 0) break;
  }
  return {p, h};
}

namespace {
// Along arcs a step that keeps the chord within kChordToleranceM of the arc (sagitta s^2 k / 8),
// at most max_step_m; straights need none but the tile boundaries.
constexpr double kChordToleranceM = 0.002;
double sample_step(const RoadSegment& seg, double max_step_m, double tile_length_m) {
  const double k = seg.kind == RoadSegment::Kind::kArc ? std::abs(seg.curvature_per_m) : 0.0;
  return k > 0 ? std::min(max_step_m, std::sqrt(8.0 * kChordToleranceM / k)) : tile_length_m;
}
}  // namespace

double estimated_road_vertices(const SceneDescription& scene, double max_step_m, double tile_length_m) {
  double samples = 2;
  for (const auto& seg : scene.segments) samples += seg.length_m / sample_step(seg, max_step_m, tile_length_m) + 2;
  const double length = scene.road_length_m();
  samples += 2 * length / (scene.dash_length_m + scene.dash_gap_m) + 2 + length / tile_length_m + 1;
  const double bands = 7 + 2 * scene.lane_count;  // verges, shoulders, edge lines, lanes, lane lines
  return samples * bands * 6;
}

RoadMesh build_road_mesh(const SceneDescription& scene, double max_step_m, double tile_length_m) {
  struct Band {
    double left, right;  // lateral offsets, m, positive = left of the direction of travel
    int material;
    bool dashed;
  };
  std::vector<Band> bands;
  const double half = 0.5 * scene.lane_count * scene.lane_width_m;
  const double mw = scene.marking_width_m;
  const double sh = scene.shoulder_width_m;
  const double vg = scene.verge_width_m;
  const bool edge = scene.edge_marking != MarkingStyle::kNone;
  if (vg > 0) {
    bands.push_back({half + sh + vg, half + sh, kVerge, false});
  }
  if (sh > 0) bands.push_back({half + sh, half, kShoulder, false});
  // Lanes from left to right, with the edge lines inside the outer lanes and lane lines centred
  // on the lane boundaries.
  std::vector<double> cuts{half};
  std::vector<std::pair<int, bool>> kinds;  // material and dashed for the band starting at cuts[i]
  if (edge) {
    cuts.push_back(half - mw);
    kinds.push_back({kMarking, scene.edge_marking == MarkingStyle::kDashed});
  }
  for (int lane = 1; lane < scene.lane_count; ++lane) {
    const double b = half - lane * scene.lane_width_m;
    if (scene.lane_marking == MarkingStyle::kNone) continue;
    cuts.push_back(b + 0.5 * mw);
    kinds.push_back({kAsphalt, false});
    cuts.push_back(b - 0.5 * mw);
    kinds.push_back({kMarking, scene.lane_marking == MarkingStyle::kDashed});
  }
  if (edge) {
    cuts.push_back(-half + mw);
    kinds.push_back({kAsphalt, false});
    cuts.push_back(-half);
    kinds.push_back({kMarking, scene.edge_marking == MarkingStyle::kDashed});
  } else {
    cuts.push_back(-half);
    kinds.push_back({kAsphalt, false});
  }
  for (size_t i = 0; i + 1 < cuts.size(); ++i) bands.push_back({cuts[i], cuts[i + 1], kinds[i].first, kinds[i].second});
  if (sh > 0) bands.push_back({-half, -half - sh, kShoulder, false});
  if (vg > 0) bands.push_back({-half - sh, -half - sh - vg, kVerge, false});

  // Sample positions: sample_step() along each segment, then every dash, segment and tile
  // boundary. Fewer, longer triangles on straights cost the rasteriser less and change no
  // pixel: the road is flat.
  const double length = scene.road_length_m();
  std::vector<double> s_samples;
  double seg_start = 0;
  for (const auto& seg : scene.segments) {
    const double step = sample_step(seg, max_step_m, tile_length_m);
    const int n = std::max(1, static_cast<int>(std::ceil(seg.length_m / step)));
    for (int i = 0; i <= n; ++i) s_samples.push_back(seg_start + seg.length_m * i / n);
    seg_start += seg.length_m;
  }
  for (double s0 = 0; s0 < length; s0 += tile_length_m) s_samples.push_back(s0);
  const double period = scene.dash_length_m + scene.dash_gap_m;
  for (double s0 = 0; s0 < length; s0 += period) {
    s_samples.push_back(s0);
    if (s0 + scene.dash_length_m < length) s_samples.push_back(s0 + scene.dash_length_m);
  }
  double acc = 0;
  for (const auto& seg : scene.segments) s_samples.push_back(acc += seg.length_m);
  std::sort(s_samples.begin(), s_samples.end());
  s_samples.erase(std::unique(s_samples.begin(), s_samples.end(), [](double a, double b) { return b - a < 1e-6; }),
                  s_samples.end());

  RoadMesh mesh;
  mesh.length_m = length;
  auto at = [&](const CenterlinePoint& c, double offset) {
    // Left of the heading h is the direction h + 90 deg.
    return glm::dvec3(c.position_enu.x - std::sin(c.heading_rad) * offset,
                      c.position_enu.y + std::cos(c.heading_rad) * offset, c.position_enu.z);
  };
  RoadTile* tile = nullptr;
  double tile_start_s = -1e300;
  // A vertex at lateral offset `offset` of centreline point c (at arc length s).
  auto push = [&](const CenterlinePoint& c, double s, double offset, int material) {
    const glm::dvec3 rel = at(c, offset) - tile->origin_enu;  // in double, then small enough for float
    tile->bounds_min = glm::min(tile->bounds_min, rel);
    tile->bounds_max = glm::max(tile->bounds_max, rel);
    tile->vertices.push_back({{static_cast<float>(rel.x), static_cast<float>(rel.y), static_cast<float>(rel.z)},
                              {0.0f, 0.0f, 1.0f},
                              static_cast<float>(material),
                              {static_cast<float>(s - tile->start_s_m), static_cast<float>(offset)},
                              {static_cast<float>(std::cos(c.heading_rad)), static_cast<float>(std::sin(c.heading_rad))}});
  };
  CenterlinePoint c0 = centerline_at(scene, s_samples.front());
  for (size_t i = 0; i + 1 < s_samples.size(); ++i) {
    if (s_samples[i] - tile_start_s >= tile_length_m - 1e-9) {
      tile_start_s = s_samples[i];
      RoadTile t;
      t.origin_enu = c0.position_enu;
      t.start_s_m = s_samples[i];
      t.bounds_min = glm::dvec3(1e300);
      t.bounds_max = glm::dvec3(-1e300);
      mesh.tiles.push_back(std::move(t));
      tile = &mesh.tiles.back();
    }
    const CenterlinePoint c1 = centerline_at(scene, s_samples[i + 1]);
    const double mid = 0.5 * (s_samples[i] + s_samples[i + 1]);
    const bool in_dash = std::fmod(mid, period) < scene.dash_length_m;
    for (const Band& b : bands) {
      const int m = (b.dashed && !in_dash) ? kAsphalt : b.material;
      // Counter-clockwise seen from above (+z): left edge is at larger offset.
      const double s0 = s_samples[i], s1 = s_samples[i + 1];
      push(c0, s0, b.right, m); push(c1, s1, b.right, m); push(c1, s1, b.left, m);
      push(c0, s0, b.right, m); push(c1, s1, b.left, m); push(c0, s0, b.left, m);
    }
    c0 = c1;
  }
  // Each tile's triangles grouped by material, so that a renderer draws one material's range
  // with that material's program (a stable sort keeps the triangles' own order).
  for (RoadTile& t : mesh.tiles) {
    const size_t tris = t.vertices.size() / 3;
    std::vector<uint32_t> order(tris);
    for (size_t k = 0; k < tris; ++k) order[k] = static_cast<uint32_t>(k);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return t.vertices[3 * a].material < t.vertices[3 * b].material; });
    std::vector<RoadVertex> sorted;
    sorted.reserve(t.vertices.size());
    for (uint32_t k : order) sorted.insert(sorted.end(), t.vertices.begin() + 3 * k, t.vertices.begin() + 3 * k + 3);
    t.vertices = std::move(sorted);
    t.material_first.fill(0);
    for (const RoadVertex& v : t.vertices) ++t.material_first[static_cast<size_t>(v.material + 0.5f) + 1];
    for (size_t m = 1; m < t.material_first.size(); ++m) t.material_first[m] += t.material_first[m - 1];
  }
  return mesh;
}

const char* material_name(int id) {
  static const char* kNames[kMaterialCount] = {"ground", "verge", "shoulder", "asphalt", "marking", "vehicle"};
  return id >= 0 && id < kMaterialCount ? kNames[id] : "unknown";
}

size_t RoadMesh::vertex_count() const {
  size_t n = 0;
  for (const auto& t : tiles) n += t.vertices.size();
  return n;
}

}  // namespace roadlux::scenarios
