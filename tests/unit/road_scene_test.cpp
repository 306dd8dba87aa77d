#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "roadlux/scenarios/road_scene.hpp"

using namespace roadlux::scenarios;

namespace {
std::string error_of(const std::string& json) {
  auto s = parse_scene(json, "scene.json");
  EXPECT_FALSE(s.ok()) << json;
  return s.ok() ? std::string() : s.message();
}
const char* kMinimal = R"({"geo_reference": {"lat_deg": 48.0, "lon_deg": 2.0},
  "road": {"segments": [{"type": "straight", "length_m": 100}]}})";
}  // namespace

TEST(SceneTest, CenterlineFollowsStraightThenArc) {
  const SceneDescription s = builtin_scene();
  EXPECT_DOUBLE_EQ(s.road_length_m(), 1200.0);
  const auto a = centerline_at(s, 400.0);
  EXPECT_NEAR(a.position_enu.x, 400.0, 1e-9);
  EXPECT_NEAR(a.position_enu.y, 0.0, 1e-9);
  // After 300 m of radius 400 m: heading 0.75 rad, centre of the circle at (400, 400).
  const auto b = centerline_at(s, 700.0);
  const double R = 400.0, phi = 300.0 / R;
  EXPECT_NEAR(b.heading_rad, phi, 1e-12);
  EXPECT_NEAR(b.position_enu.x, 400.0 + R * std::sin(phi), 1e-9);
  EXPECT_NEAR(b.position_enu.y, R * (1 - std::cos(phi)), 1e-9);
  // Every point of the arc is R from the centre.
  for (double sm = 400; sm <= 700; sm += 17)
    EXPECT_NEAR(glm::length(glm::dvec2(centerline_at(s, sm).position_enu) - glm::dvec2(400, 400)), R, 1e-9);
}

TEST(SceneTest, NearlyZeroCurvatureIsAStraightLine) {
  SceneDescription s = builtin_scene();
  s.segments = {{RoadSegment::Kind::kArc, 1000.0, 1e-15}};
  const auto p = centerline_at(s, 1000.0);
  EXPECT_NEAR(p.position_enu.x, 1000.0, 1e-9);
  EXPECT_NEAR(p.position_enu.y, 0.0, 1e-9);
}

TEST(SceneTest, MinimalSceneParsesWithDefaults) {
  auto s = parse_scene(kMinimal, "scene.json");
  ASSERT_TRUE(s) << s.message();
  EXPECT_EQ(s->lane_count, 2);
  EXPECT_DOUBLE_EQ(s->road_length_m(), 100.0);
}

TEST(SceneTest, StartGivenInWgs84IsPlacedInEnuByGeographicLib) {
  auto s = parse_scene(R"({"geo_reference": {"lat_deg": 48.0, "lon_deg": 2.0, "height_m": 100},
    "road": {"start": {"lat_deg": 48.001, "lon_deg": 2.0}, "segments": [{"type": "straight", "length_m": 10}]}})",
                       "scene.json");
  ASSERT_TRUE(s) << s.message();
  // 0.001 deg of latitude at 48 deg N is 111.2 m on the WGS84 ellipsoid.
  EXPECT_NEAR(s->road_start_enu.y, 111.22, 0.05);
  EXPECT_NEAR(s->road_start_enu.x, 0.0, 1e-6);
}

TEST(SceneTest, ErrorsNameTheFileAndTheKey) {
  EXPECT_EQ(error_of(R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2}, "road": {"segmnts": []}})"),
            "scene.json: road.segmnts: unknown key (expected one of: start, heading_deg, segments, lanes, "
            "shoulder_width_m, verge_width_m, markings)");
  EXPECT_NE(error_of(R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2},
     "road": {"segments": [{"type": "straight", "length_m": 5}, {"type": "straight", "length_m": -3}]}})")
                .find("scene.json: road.segments[1].length_m: expected a number in"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2},
     "road": {"segments": [{"type": "spiral", "length_m": 5}]}})")
                .find("road.segments[0].type: expected \"straight\" or \"arc\", got \"spiral\""),
            std::string::npos);
  EXPECT_NE(error_of(R"({"geo_reference": {"lat_deg": "48", "lon_deg": 2}, "road": {}})").find("geo_reference.lat_deg: expected a number"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2}, "road": {}})").find("road.segments: is required"),
            std::string::npos);
  EXPECT_NE(error_of("{not json").find("scene.json: not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2}, "road": {"segments": [{"type": "straight", "length_m": 5}]},
     "materials": {"asphalt": {"albedo": [0.1, 2.0, 0.1]}}})").find("materials.asphalt.albedo[1]"),
            std::string::npos);
}

TEST(SceneTest, MeshCoversTheRoadWithUpwardTriangles) {
  SceneDescription s = builtin_scene();
  s.segments = {{RoadSegment::Kind::kStraight, 120.0, 0.0}};
  const RoadMesh mesh = build_road_mesh(s, 1.0);
  double area[kMaterialCount] = {};
  for (const RoadTile& t : mesh.tiles) {
    ASSERT_EQ(t.vertices.size() % 3, 0u);
    for (size_t i = 0; i < t.vertices.size(); i += 3) {
      const auto& a = t.vertices[i].position;
      const auto& b = t.vertices[i + 1].position;
      const auto& c = t.vertices[i + 2].position;
      // z of the cross product: positive = counter-clockwise seen from above.
      const double cz = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
      EXPECT_GT(cz, 0.0);
      area[static_cast<int>(t.vertices[i].material)] += 0.5 * cz;
    }
  }
  const double carriageway = s.lane_count * s.lane_width_m;
  EXPECT_NEAR(area[kAsphalt] + area[kMarking], 120.0 * carriageway, 1e-3);
  EXPECT_NEAR(area[kShoulder], 120.0 * 2 * s.shoulder_width_m, 1e-3);
  EXPECT_NEAR(area[kVerge], 120.0 * 2 * s.verge_width_m, 1e-3);
  // Two solid edge lines plus one dashed lane line: 3 m dashes every 12 m (10 dashes in 120 m).
  const double mw = s.marking_width_m;
  EXPECT_NEAR(area[kMarking], 2 * 120.0 * mw + 10 * 3.0 * mw, 1e-3);
}

TEST(SceneTest, ShippedCountryRoadMatchesTheBuiltinScene) {
  auto s = load_scene_file(ROADLUX_SCENES_DIR "/country-road.json");
  ASSERT_TRUE(s) << s.message();
  const SceneDescription b = builtin_scene();
  EXPECT_DOUBLE_EQ(s->road_length_m(), b.road_length_m());
  for (double sm : {0.0, 450.0, 1200.0}) {
    EXPECT_NEAR(glm::length(centerline_at(*s, sm).position_enu - centerline_at(b, sm).position_enu), 0.0, 1e-6) << sm;
  }
}

TEST(SceneTest, MissingFileIsNamed) {
  auto s = load_scene_file("no/such/scene.json");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.message(), "no/such/scene.json: cannot open the scene file: No such file or directory");
}

// Tiles keep the GPU's numbers small: with the road 1e6 m east and north of the origin, every
// vertex is within a tile length of its tile's origin, and origin + vertex gives back the
// mesh of the road at the origin to float precision at tile scale (not at 1e6 m scale).
TEST(SceneTest, TilesHaveSmallCoordinatesFarFromTheOrigin) {
  SceneDescription near = builtin_scene(), far = builtin_scene();
  far.road_start_enu += glm::dvec3(1e6, 1e6, 0.0);
  const RoadMesh a = build_road_mesh(near, 1.0, 50.0), b = build_road_mesh(far, 1.0, 50.0);
  ASSERT_EQ(a.tiles.size(), b.tiles.size());
  ASSERT_GE(a.tiles.size(), 1200u / 50u);
  double worst = 0, largest = 0;
  for (size_t t = 0; t < a.tiles.size(); ++t) {
    ASSERT_EQ(a.tiles[t].vertices.size(), b.tiles[t].vertices.size());
    const glm::dvec3 shift = b.tiles[t].origin_enu - a.tiles[t].origin_enu;
    EXPECT_NEAR(shift.x, 1e6, 1e-6);
    EXPECT_NEAR(shift.y, 1e6, 1e-6);
    for (size_t i = 0; i < a.tiles[t].vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const float va = a.tiles[t].vertices[i].position[k], vb = b.tiles[t].vertices[i].position[k];
        worst = std::max(worst, double(std::abs(va - vb)));
        largest = std::max(largest, double(std::abs(vb)));
      }
    }
  }
  EXPECT_LT(largest, 80.0);  // a 50 m tile plus the half width of the road and verges
  EXPECT_LT(worst, 1e-5);    // float spacing at 64 m is 7.6e-6 m
}

// A valid but huge road (long segments, 0.2 m dash period) is refused before any mesh is built,
// naming the key and the count; the estimate bounds the real mesh from above.
TEST(SceneTest, AHugeRoadIsRefusedBeforeItIsBuilt) {
  std::string segs;
  for (int i = 0; i < 50; ++i) segs += std::string(i ? "," : "") + R"({"type": "straight", "length_m": 100000})";
  const std::string e = error_of(R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2}, "road": {"segments": [)" + segs +
                                 R"(], "markings": {"dash_m": 0.1, "gap_m": 0.1}}})");
  EXPECT_NE(e.find("scene.json: road: the road needs about"), std::string::npos) << e;
  EXPECT_NE(e.find("vertices"), std::string::npos) << e;
  for (const SceneDescription& s : {builtin_scene()}) {
    const double est = estimated_road_vertices(s);
    const double got = static_cast<double>(build_road_mesh(s).vertex_count());
    EXPECT_GE(est, got);
    EXPECT_LE(est, 3.0 * got);  // and not so loose that it refuses reasonable roads
  }
}

TEST(SceneTest, NumbersOutOfRangeAreErrorsNotAborts) {
  // nlohmann throws out_of_range (not parse_error) for 1e999: it must come back as an error.
  auto r = roadlux::scenarios::parse_scene(R"({"name": 1e999})", "huge.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("huge.json"), std::string::npos) << r.message();
}

TEST(SceneTest, BtfMaterialsResolveBesideTheSceneAndRefuseWhatCannotBeDrawn) {
  const std::string head = R"({"geo_reference": {"lat_deg": 48, "lon_deg": 2}, "road": {"segments": [{"type": "straight", "length_m": 5}]},
     "materials": )";
  auto parse = [&](const std::string& mats) { return parse_scene(head + mats + "}", "/data/scenes/road.json"); };
  auto s = parse(R"({"asphalt": {"btf": {"dry": "m/dry.btfc", "wet": "roadlux:materials/asphalt-wet.btfc", "tile_m": [0.05, 0.04],
                                       "full_wet_film_mm": 2}}})");
  ASSERT_TRUE(s) << s.message();
  const BtfSurface& b = s->materials[kAsphalt].btf;
  EXPECT_EQ(b.dry, "/data/scenes/m/dry.btfc");
  EXPECT_EQ(b.wet, "roadlux:materials/asphalt-wet.btfc");
  EXPECT_EQ(b.tile_along_m, 0.05);
  EXPECT_EQ(b.tile_across_m, 0.04);
  EXPECT_EQ(b.full_wet_film_mm, 2.0);
  EXPECT_FALSE(s->materials[kMarking].btf.any());
  auto one = parse(R"({"marking": {"btf": {"dry": "paint.btfc", "tile_m": 0.01}}})");
  ASSERT_TRUE(one) << one.message();
  EXPECT_EQ(one->materials[kMarking].btf.tile_along_m, 0.01);
  EXPECT_EQ(one->materials[kMarking].btf.tile_across_m, 0.01);
  auto error = [&](const std::string& mats) {
    auto r = parse(mats);
    return r ? std::string("(parsed)") : r.message();
  };
  EXPECT_NE(error(R"({"asphalt": {"btf": {"dry": "../outside.btfc"}}})").find("materials.asphalt.btf.dry: \"../outside.btfc\": must not leave"),
            std::string::npos);
  EXPECT_NE(error(R"({"asphalt": {"btf": {"dry": "/abs.btfc"}}})").find("give a path relative to the scene file"), std::string::npos);
  EXPECT_NE(error(R"({"asphalt": {"btf": {}}})").find("materials.asphalt.btf: names neither a dry nor a wet"), std::string::npos);
  EXPECT_NE(error(R"({"asphalt": {"btf": {"dry": "a.btfc", "tile_m": 0}}})").find("materials.asphalt.btf.tile_m"), std::string::npos);
  EXPECT_NE(error(R"({"asphalt": {"btf": {"dry": "a.btfc", "tile_m": [1, "x"]}}})").find("tile_m"), std::string::npos);
  EXPECT_NE(error(R"({"asphalt": {"btf": {"dry": "a.btfc", "tyle_m": 1}}})").find("unknown key"), std::string::npos);
  EXPECT_NE(error(R"({"ground": {"btf": {"dry": "a.btfc"}}})").find("materials.ground.btf: only the road's surfaces"), std::string::npos);
  EXPECT_NE(error(R"({"vehicle": {"btf": {"dry": "a.btfc"}}})").find("materials.vehicle.btf"), std::string::npos);
}

TEST(SceneTest, MeshVerticesCarryTheSurfaceFrameAndTilesGroupTheirMaterials) {
  SceneDescription s = builtin_scene();
  s.road_start_enu = {100.0, -50.0, 3.0};
  s.road_heading_rad = 0.4;
  s.segments = {{RoadSegment::Kind::kStraight, 80.0, 0.0}, {RoadSegment::Kind::kArc, 60.0, 1.0 / 150.0}};
  const RoadMesh mesh = build_road_mesh(s, 2.0, 50.0);
  ASSERT_GE(mesh.tiles.size(), 2u);
  for (const RoadTile& t : mesh.tiles) {
    // Grouped by material, and the ranges say where each group is.
    EXPECT_EQ(t.material_first[0], 0u);
    EXPECT_EQ(t.material_first[kMaterialCount], t.vertices.size());
    for (int m = 0; m < kMaterialCount; ++m)
      for (uint32_t i = t.material_first[m]; i < t.material_first[m + 1]; ++i) EXPECT_EQ(t.vertices[i].material, float(m));
    for (const RoadVertex& v : t.vertices) {
      // The arc length and offset name the vertex's place: centreline point at s, offset left.
      const double sm = t.start_s_m + v.surface[0], off = v.surface[1];
      const CenterlinePoint c = centerline_at(s, sm);
      const glm::dvec3 want = c.position_enu + off * glm::dvec3(-std::sin(c.heading_rad), std::cos(c.heading_rad), 0.0);
      const glm::dvec3 got = t.origin_enu + glm::dvec3(v.position[0], v.position[1], v.position[2]);
      ASSERT_NEAR(glm::length(got - want), 0.0, 1e-4) << "s " << sm << " offset " << off;
      EXPECT_NEAR(v.tangent[0], std::cos(c.heading_rad), 1e-6);
      EXPECT_NEAR(v.tangent[1], std::sin(c.heading_rad), 1e-6);
      EXPECT_GE(v.surface[0], -1e-6);
      EXPECT_LE(v.surface[0], 50.0 + 2.0);
    }
  }
}
