// The lamps' tile lists (lamp_tiles.hpp): the luminance bound of a tile holds at every point the
// tile can show, for lamps near and far, in and out of fog, on tilted normals and shiny lobes;
// the binned intensity holds over its cone; tiles are classed by the horizon; and the lists
// leave out what is far and keep what is near.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>

#include "roadlux/headlamps/generate.hpp"
#include "roadlux/headlamps/lamp_table.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/lamp_tiles.hpp"

using namespace roadlux::visual_server;
namespace hl = roadlux::headlamps;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kW = 320, kH = 256;
constexpr double kEyeHeight = 1.2;

// Eye-relative world from clip for an eye 1.2 m above the ground looking along +x, pitched down.
glm::dmat4 eye_from_clip(double pitch_down_deg) {
  glm::dmat4 world_from_eye = glm::rotate(glm::dmat4(1.0), pitch_down_deg * kPi / 180.0, glm::dvec3(0, 1, 0));
  const glm::dmat4 clip_from_eye =
      reversed_z_infinite_perspective(45.0 * kPi / 180.0, double(kW) / kH, kNearPlaneM) * view_from_world_rotation(world_from_eye);
  return glm::inverse(clip_from_eye);
}

// The ray through pixel (x, y) (lower-left origin), from the eye at the origin.
glm::dvec3 pixel_ray(const glm::dmat4& inv, double x, double y) {
  const glm::dvec4 n = inv * glm::dvec4(2 * x / kW - 1, 2 * y / kH - 1, 1.0, 1.0);
  return glm::normalize(glm::dvec3(n) / n.w);
}

const hl::LampTable& low_beam_table() {
  static const hl::LampTable t = hl::sample_lamp_table(hl::generate_low_beam());
  return t;
}
const LampMaxGrid& low_beam_grid() {
  static const LampMaxGrid g = lamp_max_grid(low_beam_table());
  return g;
}

// A lamp facing along yaw (rad) about +z, as the shaders see it.
LampBoundSource lamp_at(glm::dvec3 p, double yaw, double scale) {
  LampBoundSource s;
  s.position = p;
  const glm::dmat3 world_from_lamp(glm::rotate(glm::dmat4(1.0), yaw, glm::dvec3(0, 0, 1)));
  s.lamp_from_world = glm::transpose(world_from_lamp);
  s.grid = &low_beam_grid();
  s.intensity_scale = scale;
  s.max_intensity_cd = low_beam_grid().overall * scale;
  return s;
}

// The luminance lamps.glsl and phong.glsl give the point p (eye-relative) of normal n and lobe.
double shaded(const LampBoundSource& lamp, const LampBoundSurfaces::Lobe& lobe, glm::dvec3 p, glm::dvec3 n, double beta) {
  const glm::dvec3 to_lamp = lamp.position - p;
  const double d2 = glm::dot(to_lamp, to_lamp), d = std::sqrt(d2);
  const glm::dvec3 l = to_lamp / d;
  const double I = low_beam_table().lookup(lamp.lamp_from_world * -l) * lamp.intensity_scale;
  const double E = I / std::max(d2, 1e-6) * std::exp(-beta * d);
  const double cos_i = glm::dot(n, l);
  if (cos_i <= 0 || E <= 0) return 0;
  const glm::dvec3 v = -p / glm::length(p);
  const double spec = lobe.specular * (lobe.shininess + 8) / (8 * kPi) * std::pow(std::max(glm::dot(n, glm::normalize(v + l)), 0.0), lobe.shininess);
  return (lobe.diffuse + spec) * E * cos_i;
}

LampBoundSurfaces wet_road(double tilt_deg) {
  LampBoundSurfaces s;
  s.z_lo = -kEyeHeight - 0.05;
  s.z_hi = -kEyeHeight + 0.05;
  s.tilt_rad = tilt_deg * kPi / 180.0;
  s.lobes = {{0.75 / kPi, 0.0, 16.0}, {0.08 / kPi, 0.4, 300.0}};  // marking paint; a wet, shiny asphalt
  return s;
}

}  // namespace

TEST(LampTilesTest, BoundHoldsAtEveryPointItsTileCanShow) {
  // Random lamps (near, far, facing the eye or away, behind it), fog or none, pitches; random
  // points of every bounded tile at random heights in the slab with normals tilted up to the
  // bound: the shaded luminance never exceeds the tile's bound.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  size_t lit = 0, checked = 0, tight = 0;
  double worst = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const double pitch = 2.0 + 10.0 * u(rng), tilt_deg = trial % 2 ? 3.0 : 0.0;
    const glm::dmat4 inv = eye_from_clip(pitch);
    const LampBoundSurfaces s = wet_road(tilt_deg);
    const double beta = trial % 3 == 0 ? 0.03 : 0.0;
    const double dist = trial % 4 == 0 ? 3.0 * u(rng) : 200.0 * u(rng);
    const LampBoundSource lamp = lamp_at({dist - 2.0, 8.0 * (u(rng) - 0.5), -kEyeHeight + 0.1 + 0.7 * u(rng)},
                                         u(rng) < 0.5 ? kPi + 0.1 * (u(rng) - 0.5) : 2 * kPi * u(rng), 0.5 + 0.5 * u(rng));
    for (int ty = 0; ty < kH / 32; ++ty)
      for (int tx = 0; tx < kW / 32; ++tx) {
        const double x0 = tx * 32.0, y0 = ty * 32.0;
        const LampTileRegion region = lamp_tile_region(inv, kW, kH, x0, y0, x0 + 32, y0 + 32, s);
        if (region.kind != LampTileRegion::Kind::kBounded) continue;
        const double bound = lamp_luminance_bound(region, s, lamp, beta);
        double most = 0;
        for (int k = 0; k < 40; ++k) {
          const glm::dvec3 d = pixel_ray(inv, x0 + 32 * u(rng), y0 + 32 * u(rng));
          if (d.z >= 0) continue;
          const double z = s.z_lo + (s.z_hi - s.z_lo) * u(rng);
          const glm::dvec3 p = d * (z / d.z);
          // A normal within the tilt of +z.
          const double a = s.tilt_rad * std::sqrt(u(rng)), phi = 2 * kPi * u(rng);
          const glm::dvec3 n(std::sin(a) * std::cos(phi), std::sin(a) * std::sin(phi), std::cos(a));
          for (const LampBoundSurfaces::Lobe& lobe : s.lobes) {
            const double L = shaded(lamp, lobe, p, n, beta);
            most = std::max(most, L);
            lit += L > 0;
            ++checked;
            EXPECT_LE(L, bound * (1 + 1e-9)) << "trial " << trial << " tile " << tx << "," << ty << " lamp at " << lamp.position.x << ","
                                             << lamp.position.y << "," << lamp.position.z;
          }
        }
        if (most > 0) {
          worst = std::max(worst, bound / most);
          tight += bound < 100 * most;
        }
      }
  }
  EXPECT_GT(lit, checked / 4);  // the samples are lit, not a dark test
  EXPECT_GT(tight, 50u);        // and the bound is not vacuous where they are
  RecordProperty("largest_bound_over_sampled_max", std::to_string(worst));
}

TEST(LampTilesTest, BinnedIntensityHoldsOverItsCone) {
  const hl::LampTable& t = low_beam_table();
  const LampMaxGrid& g = low_beam_grid();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  size_t narrower = 0;
  for (int k = 0; k < 4000; ++k) {
    // Axes mostly in front of the lamp, near the cut-off, some anywhere.
    glm::dvec3 axis = k % 2 ? glm::dvec3(1.0, 0.4 * u(rng), 0.05 * u(rng)) : glm::dvec3(u(rng), u(rng), u(rng));
    if (glm::length(axis) < 1e-3) continue;
    axis = glm::normalize(axis);
    const double theta = 0.001 + 0.05 * std::abs(u(rng));
    const double m = g.max_within(axis, theta);
    narrower += m < g.overall;
    for (int j = 0; j < 20; ++j) {
      // A direction within theta of the axis.
      glm::dvec3 off = glm::cross(axis, glm::normalize(glm::dvec3(u(rng), u(rng), u(rng))));
      const double a = theta * std::abs(u(rng));
      const glm::dvec3 d = glm::length(off) > 1e-9 ? glm::normalize(axis * std::cos(a) + glm::normalize(off) * std::sin(a)) : axis;
      EXPECT_LE(t.lookup(d), m * (1 + 1e-6)) << "axis " << axis.x << "," << axis.y << "," << axis.z << " theta " << theta;
    }
  }
  EXPECT_GT(narrower, 1000u);  // the bins do narrow the bound
}

TEST(LampTilesTest, TilesAreClassedByTheHorizon) {
  const LampBoundSurfaces s = wet_road(0.0);
  const glm::dmat4 level = eye_from_clip(0.0);  // the horizon across the middle row
  EXPECT_EQ(lamp_tile_region(level, kW, kH, 0, kH - 32, 32, kH, s).kind, LampTileRegion::Kind::kEmpty);
  EXPECT_EQ(lamp_tile_region(level, kW, kH, 0, kH / 2 - 16, 32, kH / 2 + 16, s).kind, LampTileRegion::Kind::kUnbounded);
  EXPECT_EQ(lamp_tile_region(level, kW, kH, 0, 0, 32, 32, s).kind, LampTileRegion::Kind::kBounded);
  EXPECT_TRUE(std::isinf(lamp_luminance_bound(lamp_tile_region(level, kW, kH, 0, kH / 2 - 16, 32, kH / 2 + 16, s), s,
                                              lamp_at({50, 0, -1}, kPi, 1), 0.0)));
  // An eye within the slab (a road that climbs to eye height): nothing can be bounded.
  LampBoundSurfaces hill = s;
  hill.z_hi = 2.0;
  EXPECT_EQ(lamp_tile_region(level, kW, kH, 0, 0, 32, 32, hill).kind, LampTileRegion::Kind::kUnbounded);
}

TEST(LampTilesTest, ListsLeaveOutWhatIsFarAndKeepWhatIsNear) {
  const LampBoundSurfaces s = wet_road(0.5);
  const glm::dmat4 inv = eye_from_clip(4.0);
  const std::vector<LampBoundSource> lamps = {lamp_at({2.0, 0.6, -0.55}, 0.0, 1.0),         // the ego's, forward
                                              lamp_at({2000.0, 3.0, -0.55}, kPi, 1.0),      // 2 km ahead, facing the eye
                                              lamp_at({120.0, 3.0, -0.55}, kPi, 1.0)};      // 120 m ahead, facing the eye
  const LampTileMasks fog = lamp_tile_masks(glm::inverse(inv), kW, kH, 32, s, glm::dvec3(0.0), lamps, 0.03, 1e-4);
  ASSERT_EQ(fog.masks.size(), size_t(10 * 8));
  size_t ego = 0, far = 0, mid = 0;
  for (uint32_t m : fog.masks) {
    ego += (m & 1u) != 0;
    far += (m & 2u) != 0;
    mid += (m & 4u) != 0;
  }
  EXPECT_GE(ego, fog.surface_tiles);  // every tile that shows the road keeps the ego lamp
  // The far lamp is kept only where a tile is unbounded (the horizon's row).
  size_t unbounded = 0;
  for (int ty = 0; ty < fog.ny; ++ty)
    for (int tx = 0; tx < fog.nx; ++tx)
      unbounded += lamp_tile_region(inv, kW, kH, tx * 32.0, ty * 32.0, tx * 32.0 + 32, ty * 32.0 + 32, s).kind ==
                   LampTileRegion::Kind::kUnbounded;
  EXPECT_EQ(far, unbounded);
  EXPECT_GT(mid, unbounded);  // the 120 m lamp lights the road around it
  // At 1e-3 cd/m2 the 120 m lamp's diffuse light leaves the bottom rows; its specular streak
  // (towards the eye, in the middle columns) stays, and leaves the sides.
  const LampTileMasks coarse = lamp_tile_masks(glm::inverse(inv), kW, kH, 32, s, glm::dvec3(0.0), lamps, 0.03, 1e-3);
  auto kept = [&](int tx, int ty) { return (coarse.masks[static_cast<size_t>(ty) * coarse.nx + tx] & 4u) != 0; };
  EXPECT_TRUE(kept(4, 3) || kept(5, 3));
  for (int ty = 0; ty < 4; ++ty) {
    EXPECT_FALSE(kept(0, ty)) << ty;
    EXPECT_FALSE(kept(9, ty)) << ty;
  }
  // Threshold 0 keeps every lamp in every tile.
  const LampTileMasks all = lamp_tile_masks(glm::inverse(inv), kW, kH, 32, s, glm::dvec3(0.0), lamps, 0.03, 0.0);
  for (uint32_t m : all.masks) EXPECT_EQ(m, 7u);
}

TEST(LampTilesTest, LocalBoxesMarkEveryTileTheyCanShow) {
  // Random boxes in front of the eye, beside it across the near plane, behind it and off the
  // frame: every point of a box that projects into the frame in front of the near plane lies
  // in a marked tile, and a box behind the eye marks none. The boxes in groups of three, in a
  // world far from the origin (the eye at E there).
  const glm::dmat4 inv = eye_from_clip(5.0), clip = glm::inverse(inv);
  const glm::dvec3 E(12000.0, -3000.0, 40.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  size_t seen = 0;
  for (int k = 0; k < 200; ++k) {
    LampBoundSurfaces s;
    std::vector<LampBoundSurfaces::Box> boxes;
    for (int b = 0; b < 3; ++b) {
      // Every other group beside the eye, across its near plane (the road's paint under the car).
      const bool near = k % 2 == 0;
      const glm::dvec3 c(near ? -1.0 + 3.0 * u(rng) : -20.0 + 140.0 * u(rng), (near ? 6.0 : 30.0) * (u(rng) - 0.5),
                         -kEyeHeight + 0.5 * (u(rng) - 0.5));
      const glm::dvec3 half(0.05 + 3.0 * u(rng), 0.05 + (near ? 2.0 : 0.3) * u(rng), 0.002 + 0.01 * u(rng));
      boxes.push_back({E + c - half, E + c + half});
    }
    s.add_local_boxes(boxes);
    const std::vector<uint8_t> marked = lamp_local_tiles(clip, kW, kH, 32, s, E);
    ASSERT_EQ(marked.size(), size_t(10 * 8));
    for (int j = 0; j < 600; ++j) {
      const LampBoundSurfaces::Box& box = boxes[static_cast<size_t>(j % 3)];
      const glm::dvec3 p = box.lo - E + (box.hi - box.lo) * glm::dvec3(u(rng), u(rng), u(rng));
      const glm::dvec4 q = clip * glm::dvec4(p, 1.0);
      if (q.w < kNearPlaneM) continue;
      const double x = (q.x / q.w + 1) * 0.5 * kW, y = (q.y / q.w + 1) * 0.5 * kH;
      if (x < 0 || x >= kW || y < 0 || y >= kH) continue;
      ++seen;
      EXPECT_TRUE(marked[static_cast<size_t>(int(y) / 32) * 10 + int(x) / 32]) << "box " << k << " point " << p.x << "," << p.y << "," << p.z;
    }
  }
  EXPECT_GT(seen, 15000u);
  LampBoundSurfaces behind;
  behind.add_local_boxes({{glm::dvec3(-30, -5, -1.3), glm::dvec3(-5, 5, -1.1)}});
  const std::vector<uint8_t> none = lamp_local_tiles(clip, kW, kH, 32, behind, glm::dvec3(0.0));
  EXPECT_EQ(std::count(none.begin(), none.end(), 1), 0);
  // And the bound leaves a local lobe out only where no box reaches: the marking paint's 0.75
  // albedo raises the bound where it counts.
  LampBoundSurfaces road = wet_road(0.0);
  road.local_lobes = {road.lobes[0]};
  road.lobes.erase(road.lobes.begin());
  const LampTileRegion region = lamp_tile_region(inv, kW, kH, 128, 0, 160, 32, road);
  const LampBoundSource lamp = lamp_at({40.0, 3.0, -0.55}, kPi, 1.0);
  EXPECT_GT(lamp_luminance_bound(region, road, lamp, 0.0, std::numeric_limits<double>::infinity(), true),
            2 * lamp_luminance_bound(region, road, lamp, 0.0, std::numeric_limits<double>::infinity(), false));
}
