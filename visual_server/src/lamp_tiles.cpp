#include "roadlux/visual_server/lamp_tiles.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <tbb/parallel_for.h>

#include "roadlux/headlamps/lamp_table.hpp"

namespace roadlux::visual_server {

namespace {

struct Ray {
  glm::dvec3 origin{0.0}, dir{0.0};  // from the near plane, unit direction
};

// The ray through NDC (x, y): from its near-plane point through its point at half depth
// (reversed Z: the near plane is at 1, infinity or the far plane at 0).
Ray ndc_ray(const glm::dmat4& eye_from_clip, double x, double y) {
  const glm::dvec4 n = eye_from_clip * glm::dvec4(x, y, 1.0, 1.0);
  const glm::dvec4 m = eye_from_clip * glm::dvec4(x, y, 0.5, 1.0);
  Ray r;
  r.origin = glm::dvec3(n) / n.w;
  r.dir = glm::normalize(glm::dvec3(m) / m.w - r.origin);
  return r;
}

double cross2(glm::dvec2 o, glm::dvec2 a, glm::dvec2 b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }

// Andrew's monotone chain over n <= 8 points: the convex hull, counter-clockwise, without
// collinear points, into hull; returns its size.
int convex_hull(std::array<glm::dvec2, 8> p, int n, std::array<glm::dvec2, 8>& hull) {
  std::sort(p.begin(), p.begin() + n, [](glm::dvec2 a, glm::dvec2 b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  if (n < 3) {
    std::copy(p.begin(), p.begin() + n, hull.begin());
    return n;
  }
  std::array<glm::dvec2, 17> h{};
  int k = 0;
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (int i = n - 2, t = k + 1; i >= 0; --i) {
    while (k >= t && cross2(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  const int m = std::min(k - 1, 8);
  std::copy(h.begin(), h.begin() + m, hull.begin());
  return m;
}

// Distance from q to a convex polygon of n points (counter-clockwise); 0 inside.
double distance_to_polygon(glm::dvec2 q, const std::array<glm::dvec2, 8>& poly, int n) {
  if (n == 0) return std::numeric_limits<double>::infinity();
  if (n == 1) return glm::length(q - poly[0]);
  bool inside = n >= 3;
  double best2 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const glm::dvec2 a = poly[i], b = poly[(i + 1) % n];
    if (cross2(a, b, q) < 0) inside = false;
    const glm::dvec2 ab = b - a;
    const double len2 = glm::dot(ab, ab);
    const double t = len2 > 0 ? std::clamp(glm::dot(q - a, ab) / len2, 0.0, 1.0) : 0.0;
    const glm::dvec2 e = q - (a + t * ab);
    best2 = std::min(best2, glm::dot(e, e));
  }
  return inside ? 0.0 : std::sqrt(best2);
}

double angle_between(glm::dvec3 a, glm::dvec3 b) {  // unit vectors
  // atan2 of |a x b| and a . b: accurate at small angles, where acos is not.
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

// Margins for the float arithmetic of the shaders against this double bound: 1 mm on the slab,
// 1e-4 rad on the view cone.
constexpr double kSlabMarginM = 1e-3;
constexpr double kConeMarginRad = 1e-4;
// A lamp whose coarsest bound (its overall largest intensity, the BRDF's peak) exceeds the
// threshold this many times is kept without the finer steps (the binned intensity and the
// half vector's angle), which cost more of the frame's CPU time than they could save there.
constexpr double kEnoughOverThreshold = 1e4;

}  // namespace

LampMaxGrid lamp_max_grid(const headlamps::LampTable& table) {
  LampMaxGrid g;
  for (size_t k = 0; k < g.levels.size(); ++k) {
    LampMaxGrid::Level& lv = g.levels[k];
    lv.bin_deg = k == 0 ? 0.25 : 1.0;
    lv.bins = static_cast<int>(std::lround(180.0 / lv.bin_deg));
    lv.max_cd.assign(static_cast<size_t>(lv.bins) * static_cast<size_t>(lv.bins), 0.0f);
    const int n = lv.bins;
    auto bin = [&](double deg) { return std::clamp(static_cast<int>(std::floor((deg + 90.0) / lv.bin_deg)), 0, n - 1); };
    auto add = [&](const std::vector<float>& nodes, const headlamps::AngularGrid& a) {
      for (int v = 0; v < a.nv; ++v) {
        const double vd = a.v0_deg + v * a.step_v_deg;
        const int b0 = bin(vd - a.step_v_deg), b1 = bin(vd + a.step_v_deg);
        for (int h = 0; h < a.nh; ++h) {
          const float c = nodes[static_cast<size_t>(v) * a.nh + h];
          if (!(c > 0.0f)) continue;
          const double hd = a.h0_deg + h * a.step_h_deg;
          const int a0 = bin(hd - a.step_h_deg), a1 = bin(hd + a.step_h_deg);
          for (int bv = b0; bv <= b1; ++bv)
            for (int bh = a0; bh <= a1; ++bh) {
              float& m = lv.max_cd[static_cast<size_t>(bv) * n + bh];
              m = std::max(m, c);
            }
          g.overall = std::max(g.overall, static_cast<double>(c));
        }
      }
    };
    add(table.core, headlamps::kLampTableCore);
    add(table.periphery, headlamps::kLampTablePeriphery);
  }
  return g;
}

// A wider cone reads the next coarser level, then the overall largest: the bins' loop would
// cost more than it saves.
constexpr int kMaxBins = 64;

double LampMaxGrid::max_within(const glm::dvec3& u, double theta) const {
  constexpr double kDeg = 180.0 / std::numbers::pi;
  if (u.x < -std::sin(theta) && theta < 0.5 * std::numbers::pi) return 0.0;  // the cone lies behind the lamp
  // Latitude H about the y axis, longitude V; the cone's longitudes spread by theta / cos(H).
  const double h_c = std::asin(std::clamp(-u.y, -1.0, 1.0)) * kDeg, t = theta * kDeg;
  const double h_far = std::abs(h_c) + t;
  if (h_far >= 80.0 || u.x < std::sin(theta)) return overall;  // near the y axis or the lamp plane
  const double v_c = std::atan(u.z / u.x) * kDeg, spread = t / std::cos(h_far / kDeg);
  for (const Level& lv : levels) {
    const int n = lv.bins;
    auto bin = [&](double deg) { return std::clamp(static_cast<int>(std::floor((deg + 90.0) / lv.bin_deg)), 0, n - 1); };
    const int h0 = bin(h_c - t), h1 = bin(h_c + t), v0 = bin(v_c - spread), v1 = bin(v_c + spread);
    if ((h1 - h0 + 1) * (v1 - v0 + 1) > kMaxBins) continue;
    float m = 0.0f;
    for (int v = v0; v <= v1; ++v)
      for (int h = h0; h <= h1; ++h) m = std::max(m, lv.max_cd[static_cast<size_t>(v) * n + h]);
    return m;
  }
  return overall;
}

namespace {

// The region of the tile whose corner rays are `rays` (counter-clockwise).
LampTileRegion region_from_rays(const std::array<Ray, 4>& rays, const LampBoundSurfaces& s) {
  LampTileRegion r;
  const double z_lo = s.z_lo - kSlabMarginM, z_hi = s.z_hi + kSlabMarginM;
  int down = 0, up = 0;
  for (const Ray& ray : rays) {
    if (!(ray.origin.z > z_hi)) return r;  // the near plane within or below the slab: unbounded
    if (ray.dir.z < -1e-9) ++down;
    else if (ray.dir.z >= 0) ++up;
  }
  if (up == 4) {  // every ray leaves the slab behind, and so does every ray between them
    r.kind = LampTileRegion::Kind::kEmpty;
    return r;
  }
  if (down < 4) return r;  // the tile holds the horizon (or a ray along it): K reaches infinity
  std::array<glm::dvec3, 8> pts;
  std::array<glm::dvec2, 8> xy;
  glm::dvec3 axis(0.0), lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  int k = 0;
  for (const Ray& ray : rays) {
    for (double z : {z_hi, z_lo}) {
      const glm::dvec3 p = ray.origin + ray.dir * ((z - ray.origin.z) / ray.dir.z);
      pts[static_cast<size_t>(k)] = p;
      xy[static_cast<size_t>(k++)] = glm::dvec2(p.x, p.y);
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
    axis += ray.dir;
  }
  r.kind = LampTileRegion::Kind::kBounded;
  r.footprint_size = convex_hull(xy, 8, r.footprint);
  r.centre = 0.5 * (lo + hi);
  double r2 = 0;
  for (const glm::dvec3& p : pts) r2 = std::max(r2, glm::dot(p - r.centre, p - r.centre));
  r.radius = std::sqrt(r2);
  r.view_axis = glm::normalize(axis);
  // acos is coarse near 1: from the chord instead, 2 asin(|a - d| / 2).
  double chord = 0;
  for (const Ray& ray : rays) chord = std::max(chord, glm::length(r.view_axis - ray.dir));
  r.view_half_angle = 2.0 * std::asin(std::min(0.5 * chord, 1.0)) + kConeMarginRad;
  return r;
}

}  // namespace

LampTileRegion lamp_tile_region(const glm::dmat4& eye_from_clip, int width, int height, double x0, double y0, double x1, double y1,
                                const LampBoundSurfaces& s) {
  const std::array<glm::dvec2, 4> px = {glm::dvec2(x0, y0), glm::dvec2(x1, y0), glm::dvec2(x1, y1), glm::dvec2(x0, y1)};
  std::array<Ray, 4> rays;
  for (size_t k = 0; k < 4; ++k) rays[k] = ndc_ray(eye_from_clip, 2.0 * px[k].x / width - 1.0, 2.0 * px[k].y / height - 1.0);
  return region_from_rays(rays, s);
}

double lamp_luminance_bound(const LampTileRegion& r, const LampBoundSurfaces& s, const LampBoundSource& lamp, double beta,
                            double enough, bool local) {
  if (r.kind == LampTileRegion::Kind::kEmpty || lamp.max_intensity_cd <= 0) return 0.0;
  if (r.kind == LampTileRegion::Kind::kUnbounded) return std::numeric_limits<double>::infinity();
  const double z_lo = s.z_lo - kSlabMarginM, z_hi = s.z_hi + kSlabMarginM;
  const glm::dvec3 a = lamp.position;
  const double d_xy = distance_to_polygon(glm::dvec2(a.x, a.y), r.footprint, r.footprint_size);
  const double d_z = std::max({0.0, z_lo - a.z, a.z - z_hi});
  const double d_min = std::sqrt(d_xy * d_xy + d_z * d_z);
  // The lamp's direction from every point makes at least this angle with +z.
  const double lz_max = a.z <= z_lo ? 0.0 : d_min > 0 ? std::min(1.0, (a.z - z_lo) / d_min) : 1.0;
  const double cos_i = s.tilt_rad > 0 ? std::cos(std::max(std::acos(lz_max) - s.tilt_rad, 0.0)) : lz_max;
  // As the shader: E = I / max(d^2, 1e-6), with the lamp leg's extinction.
  const double geometry = cos_i / std::max(d_min * d_min, 1e-6) * std::exp(-beta * d_min);
  double f_peak = 0;
  auto each_lobe = [&](auto&& f) {
    for (const LampBoundSurfaces::Lobe& l : s.lobes) f(l);
    if (local)
      for (const LampBoundSurfaces::Lobe& l : s.local_lobes) f(l);
  };
  each_lobe([&](const LampBoundSurfaces::Lobe& l) { f_peak = std::max(f_peak, l.diffuse + l.specular * (l.shininess + 8.0) / (8.0 * std::numbers::pi)); });
  double E = lamp.max_intensity_cd * geometry;
  if (!(f_peak * E < enough)) return f_peak * E;
  if (lamp.grid && f_peak * E > 0) {
    // Every point of K lies within the cone from a around the sphere (centre, radius).
    const glm::dvec3 to_k = r.centre - a;
    const double dk = glm::length(to_k);
    if (dk > r.radius)
      E = std::min(E, lamp.grid->max_within(lamp.lamp_from_world * (to_k / dk), std::asin(r.radius / dk)) * lamp.intensity_scale * geometry);
  }
  const double peak = f_peak * E;
  if (peak == 0) return 0.0;
  // The half vector's smallest angle from the normal over the tile.
  const glm::dvec3 mirror_centre(a.x, a.y, z_lo + z_hi - a.z);
  const glm::dvec3 c = mirror_centre - r.centre;
  const double dist = glm::length(c), reach = r.radius + (z_hi - z_lo);
  if (dist <= reach) return peak;
  const double beta_min = angle_between(r.view_axis, c / dist) - r.view_half_angle - std::asin(reach / dist);
  const double th = std::max(0.5 * beta_min - s.tilt_rad, 0.0);
  if (th == 0) return peak;
  const double cos_th = std::cos(th);
  double f = 0;
  each_lobe([&](const LampBoundSurfaces::Lobe& l) {
    const double spec = l.specular > 0 ? l.specular * (l.shininess + 8.0) / (8.0 * std::numbers::pi) * std::pow(cos_th, l.shininess) : 0.0;
    f = std::max(f, l.diffuse + spec);
  });
  return f * E;
}

void LampBoundSurfaces::add_local_boxes(const std::vector<Box>& boxes) {
  if (boxes.empty()) return;
  BoxGroup g{boxes.front(), local_boxes.size(), boxes.size()};
  for (const Box& b : boxes) {
    g.bounds.lo = glm::min(g.bounds.lo, b.lo);
    g.bounds.hi = glm::max(g.bounds.hi, b.hi);
  }
  local_boxes.insert(local_boxes.end(), boxes.begin(), boxes.end());
  local_groups.push_back(g);
}

bool box_ndc_rect(const glm::dmat4& clip_from_eye, const glm::dvec3& blo, const glm::dvec3& bhi, double front_w, glm::dvec2& lo,
                  glm::dvec2& hi) {
  std::array<glm::dvec4, 8> c;
  for (int k = 0; k < 8; ++k) {
    const glm::dvec3 p((k & 1) ? bhi.x : blo.x, (k & 2) ? bhi.y : blo.y, (k & 4) ? bhi.z : blo.z);
    c[static_cast<size_t>(k)] = clip_from_eye * glm::dvec4(p, 1.0);
  }
  lo = glm::dvec2(std::numeric_limits<double>::infinity());
  hi = glm::dvec2(-std::numeric_limits<double>::infinity());
  auto take = [&](const glm::dvec4& q) {
    const glm::dvec2 ndc(q.x / q.w, q.y / q.w);
    lo = glm::min(lo, ndc);
    hi = glm::max(hi, ndc);
  };
  for (int k = 0; k < 8; ++k) {
    if (c[static_cast<size_t>(k)].w >= front_w) take(c[static_cast<size_t>(k)]);
    for (int axis = 1; axis < 8; axis <<= 1) {
      const int j = k | axis;
      if (j == k) continue;
      const glm::dvec4 &p = c[static_cast<size_t>(k)], &q = c[static_cast<size_t>(j)];
      if ((p.w < front_w) != (q.w < front_w)) take(glm::mix(p, q, (front_w - p.w) / (q.w - p.w)));
    }
  }
  return lo.x <= hi.x && hi.x >= -1 && lo.x <= 1 && hi.y >= -1 && lo.y <= 1;
}

std::vector<uint8_t> lamp_local_tiles(const glm::dmat4& clip_from_eye, int width, int height, int tile_px,
                                      const LampBoundSurfaces& s, const glm::dvec3& eye) {
  const int nx = (width + tile_px - 1) / tile_px, ny = (height + tile_px - 1) / tile_px;
  std::vector<uint8_t> out(static_cast<size_t>(nx) * static_cast<size_t>(ny), 0);
  // Points in front of w = kFrontW only: every drawn point has w >= the near plane's 0.1 m (a
  // parallel projection: w = 1).
  constexpr double kFrontW = 0.05;
  glm::dvec2 lo, hi;
  for (const LampBoundSurfaces::BoxGroup& g : s.local_groups) {
    if (!box_ndc_rect(clip_from_eye, g.bounds.lo - eye, g.bounds.hi - eye, kFrontW, lo, hi)) continue;  // no box of it in view
    for (size_t i = g.first; i < g.first + g.count && i < s.local_boxes.size(); ++i) {
      const LampBoundSurfaces::Box& b = s.local_boxes[i];
      if (!box_ndc_rect(clip_from_eye, b.lo - eye, b.hi - eye, kFrontW, lo, hi)) continue;
      const int x0 = std::clamp(static_cast<int>(std::floor((lo.x + 1) * 0.5 * width / tile_px)), 0, nx - 1);
      const int x1 = std::clamp(static_cast<int>(std::floor((hi.x + 1) * 0.5 * width / tile_px)), 0, nx - 1);
      const int y0 = std::clamp(static_cast<int>(std::floor((lo.y + 1) * 0.5 * height / tile_px)), 0, ny - 1);
      const int y1 = std::clamp(static_cast<int>(std::floor((hi.y + 1) * 0.5 * height / tile_px)), 0, ny - 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) out[static_cast<size_t>(y) * nx + x] = 1;
    }
  }
  return out;
}

LampTileMasks lamp_tile_masks(const glm::dmat4& clip_from_eye, int width, int height, int tile_px, const LampBoundSurfaces& world,
                              const glm::dvec3& eye, const std::vector<LampBoundSource>& lamps, double beta, double threshold) {
  const glm::dmat4 eye_from_clip = glm::inverse(clip_from_eye);
  // The slab eye-relative (the boxes stay in the world: lamp_local_tiles subtracts the eye).
  LampBoundSurfaces surfaces;
  surfaces.z_lo = world.z_lo - eye.z;
  surfaces.z_hi = world.z_hi - eye.z;
  surfaces.tilt_rad = world.tilt_rad;
  surfaces.lobes = world.lobes;
  surfaces.local_lobes = world.local_lobes;
  LampTileMasks out;
  out.tile_px = std::max(tile_px, 1);
  out.nx = (width + out.tile_px - 1) / out.tile_px;
  out.ny = (height + out.tile_px - 1) / out.tile_px;
  out.masks.assign(static_cast<size_t>(out.nx) * static_cast<size_t>(out.ny), 0u);
  const size_t n = std::min<size_t>(lamps.size(), 32);
  // The corner rays, shared between neighbouring tiles.
  const int cx = out.nx + 1;
  std::vector<Ray> corners(static_cast<size_t>(cx) * static_cast<size_t>(out.ny + 1));
  for (int y = 0; y <= out.ny; ++y)
    for (int x = 0; x <= out.nx; ++x) {
      const double px = std::min(x * out.tile_px, width), py = std::min(y * out.tile_px, height);
      corners[static_cast<size_t>(y) * cx + x] = ndc_ray(eye_from_clip, 2.0 * px / width - 1.0, 2.0 * py / height - 1.0);
    }
  const std::vector<uint8_t> local =
      surfaces.local_lobes.empty() ? std::vector<uint8_t>() : lamp_local_tiles(clip_from_eye, width, height, out.tile_px, world, eye);
  // Rows in parallel (llvmpipe's threads wait for the frame's first draw meanwhile).
  std::vector<size_t> kept(static_cast<size_t>(out.ny), 0), shown(static_cast<size_t>(out.ny), 0);
  tbb::parallel_for(0, out.ny, [&](int ty) {
    for (int tx = 0; tx < out.nx; ++tx) {
      const size_t c = static_cast<size_t>(ty) * cx + tx;
      const LampTileRegion region = region_from_rays({corners[c], corners[c + 1], corners[c + cx + 1], corners[c + cx]}, surfaces);
      uint32_t mask = 0;
      const bool here = !local.empty() && local[static_cast<size_t>(ty) * out.nx + tx];
      for (size_t i = 0; i < n; ++i)
        if (!(lamp_luminance_bound(region, surfaces, lamps[i], beta, kEnoughOverThreshold * threshold, here) < threshold)) mask |= 1u << i;
      out.masks[static_cast<size_t>(ty) * out.nx + tx] = mask;
      if (region.kind != LampTileRegion::Kind::kEmpty) {
        kept[static_cast<size_t>(ty)] += static_cast<size_t>(std::popcount(mask));
        ++shown[static_cast<size_t>(ty)];
      }
    }
  });
  for (int ty = 0; ty < out.ny; ++ty) {
    out.pairs_kept += kept[static_cast<size_t>(ty)];
    out.surface_tiles += shown[static_cast<size_t>(ty)];
  }
  return out;
}

}  // namespace roadlux::visual_server
