#pragma once
// Which lamps light which part of the frame: the lamps' tile lists of the HEADLAMPS variant.
//
// The frame is cut into square tiles of kLampTilePx pixels. A lamp is left out of a tile's list
// only where an upper bound of the luminance it gives every road or ground point the tile can
// show is below a threshold (cd/m2), so a pixel's error is at most the threshold times the
// number of lamps its tile leaves out. The Phong road and the ground evaluate only their tile's
// lamps (phong.glsl phong_lamps); the traffic bodies and the BTF surfaces evaluate every lamp.
//
// The bound, for a tile region K (the points of the tile's view frustum with z in the surfaces'
// slab [z_lo, z_hi]; K is the convex hull of the 8 points where the tile's corner rays cross the
// slab's two planes, when the eye is above the slab and every corner ray goes down) and a lamp at
// a (eye-relative, m) of largest intensity I_max (its table's largest node times its dimming):
//   L <= f_max * I_max * cos_i_max / d_min^2 * exp(-beta d_min)
//   (or, with the lamp's binned table, the largest intensity within the cone from a that holds
//   a sphere around K);
// - d_min: the distance from a to the prism (K's footprint's convex hull) x [z_lo, z_hi], <= |a - p|;
// - cos_i_max: cos(max(acos(l_z max) - tilt, 0)), l_z max = (a_z - z_lo) / d_min, for normals
//   within `tilt` of +z;
// - f_max: the largest Phong BRDF of the surfaces' lobes, rho/pi + k_s (s + 8)/(8 pi) cos(th)^s, at
//   the smallest half-vector angle th the tile allows. With r the mirror direction of the lamp's
//   light about the normal, the half-turn about n maps l to r and the half-turn about h maps l to
//   v; their product, a rotation by 2 angle(n, h), maps v to r, so angle(v, r) <= 2 angle(n, h).
//   For the normal +z, r points from the lamp's mirror image a' (a reflected in the horizontal
//   plane through p, on the vertical segment S' at a's x, y) through p, and angle(v, r) is the angle
//   between the view ray d and a' - p, which is at least
//     angle(d_c, c_S' - c_K) - alpha_v - asin((R_K + R_S') / |c_S' - c_K|)
//   (d_c, alpha_v: the tile's view cone; c, R: centres and radii of spheres around K and S'), and
//   a normal tilted by `tilt` lowers the half-vector angle by at most `tilt`.
// A lamp's specular streak on a wet road (bright where its illuminance is a few hundredths of a
// lux) thus stays in the tiles it crosses, and a far lamp leaves the tiles far from it.

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace roadlux::headlamps {
struct LampTable;
}

namespace roadlux::visual_server {

inline constexpr int kLampTilePx = 32;
// Lamps whose bound is below this luminance are left out of a tile (cd/m2): a tenth of a
// moonless night sky's (about 1e-3 cd/m2 with airglow), far below what the night frame's tone
// map shows (docs/benchmarks.md measures the largest difference a pixel).
inline constexpr double kDefaultLampCullCdM2 = 1e-4;

struct LampBoundSurfaces {
  double z_lo = 0, z_hi = 0;  // m, eye-relative: every road and ground point has z in [z_lo, z_hi]
  double tilt_rad = 0;        // the largest angle between a surface normal and +z
  struct Lobe {
    double diffuse = 0;    // the largest albedo channel / pi, 1/sr
    double specular = 0;   // k_s
    double shininess = 0;  // s
  };
  std::vector<Lobe> lobes;  // every Phong material the tile lists bound anywhere
  // Materials found only inside boxes (the marking paint, 8 times the asphalt's albedo): their
  // lobes count only in the tiles a box's projection reaches. The boxes come in groups (a road
  // tile's), each with the union of its boxes, so that a frame projects the boxes of the groups
  // in view only.
  struct Box {
    glm::dvec3 lo{0.0}, hi{0.0};  // m, in the frame of z_lo, z_hi
  };
  struct BoxGroup {
    Box bounds;
    size_t first = 0, count = 0;  // local_boxes[first, first + count)
  };
  std::vector<Lobe> local_lobes;
  std::vector<Box> local_boxes;
  std::vector<BoxGroup> local_groups;
  // Appends boxes as one group.
  void add_local_boxes(const std::vector<Box>& boxes);
};

// The largest intensity of a lamp's table (headlamps/lamp_table.hpp, as lamps.glsl looks it up)
// over bins of the Type A angles H = asin(-y), V = atan(z / x) in the lamp frame, 1/4 deg and
// 1 deg: a cell's bilinear value never exceeds its four nodes, so a bin holds every node within
// one grid step of it.
struct LampMaxGrid {
  struct Level {
    int bins = 0;                // over [-90, 90] deg in H and in V
    double bin_deg = 0;
    std::vector<float> max_cd;   // [v * bins + h]
  };
  std::array<Level, 2> levels;   // the fine one first
  double overall = 0;
  // The largest intensity towards any direction within theta (rad) of the unit lamp-frame
  // direction u (the overall largest where the cone is too wide to bin).
  double max_within(const glm::dvec3& u, double theta) const;
};
LampMaxGrid lamp_max_grid(const headlamps::LampTable& table);

struct LampBoundSource {
  glm::dvec3 position{0.0};    // m, eye-relative
  double max_intensity_cd = 0;  // the largest intensity the lamp sends anywhere, dimming included
  // Optional, for a tighter bound: the rotation from world to the lamp frame, its table's
  // binned largest intensities, and the dimming they are scaled by.
  glm::dmat3 lamp_from_world{1.0};
  const LampMaxGrid* grid = nullptr;
  double intensity_scale = 1;
};

// The part of the slab a tile can show.
struct LampTileRegion {
  enum class Kind { kEmpty, kBounded, kUnbounded } kind = Kind::kUnbounded;
  std::array<glm::dvec2, 8> footprint{};  // kBounded: convex hull of K's xy, counter-clockwise,
  int footprint_size = 0;                  // its first footprint_size points
  glm::dvec3 centre{0.0};             // a sphere around K
  double radius = 0;
  glm::dvec3 view_axis{0.0};          // the view rays' cone: unit axis, half angle (rad)
  double view_half_angle = 0;
};

// Pixels [x0, x1] x [y0, y1] (lower-left origin, as gl_FragCoord) of a width x height frame whose
// eye-relative world is eye_from_clip * clip (reversed Z: 1 at the near plane).
LampTileRegion lamp_tile_region(const glm::dmat4& eye_from_clip, int width, int height, double x0, double y0, double x1, double y1,
                                const LampBoundSurfaces& surfaces);
// The bound above (cd/m2); +infinity for an unbounded region, 0 for an empty one. A coarser bound
// (the overall largest intensity and the BRDF's peak) is returned as soon as it reaches `enough`.
// local: the tile may show the local lobes' materials too.
double lamp_luminance_bound(const LampTileRegion& region, const LampBoundSurfaces& surfaces, const LampBoundSource& lamp,
                            double beta_per_m, double enough = std::numeric_limits<double>::infinity(), bool local = true);
// The NDC rectangle of the part of an eye-relative box (corners lo..hi) in front of w = front_w:
// its corners there and the points where its edges cross that plane. False where nothing of it
// is in front or the rectangle misses the frame [-1, 1]^2. (The road pass's tiles, too.)
bool box_ndc_rect(const glm::dmat4& clip_from_eye, const glm::dvec3& lo, const glm::dvec3& hi, double front_w, glm::dvec2& ndc_lo,
                  glm::dvec2& ndc_hi);
// Which tiles of tile_px pixels the local boxes (`eye` subtracted: eye-relative) may show, by
// the projection of each box clipped to the front of the near plane: [ty * nx + tx] = 1. Only
// the boxes of the groups whose bounds project into the frame are projected.
std::vector<uint8_t> lamp_local_tiles(const glm::dmat4& clip_from_eye, int width, int height, int tile_px,
                                      const LampBoundSurfaces& surfaces, const glm::dvec3& eye);

struct LampTileMasks {
  int tile_px = kLampTilePx, nx = 0, ny = 0;
  std::vector<uint32_t> masks;  // [ty * nx + tx] (ty from the bottom): bit i, lamp i is evaluated there
  size_t pairs_kept = 0;        // set bits in the surface tiles
  size_t surface_tiles = 0;     // tiles that can show the road or the ground (not kEmpty)
};
// At most 32 lamps (bits). The surfaces in the world frame, with the eye at `eye` there (the
// origin of clip_from_eye's eye-relative world); the lamps' positions eye-relative.
LampTileMasks lamp_tile_masks(const glm::dmat4& clip_from_eye, int width, int height, int tile_px, const LampBoundSurfaces& surfaces,
                              const glm::dvec3& eye, const std::vector<LampBoundSource>& lamps, double beta_per_m,
                              double threshold_cd_m2);

}  // namespace roadlux::visual_server
