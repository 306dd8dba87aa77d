#include "roadlux/btf/synth.hpp"

#include "roadlux/btf/btf_file.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <thread>

#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

namespace roadlux::btf {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kTiles = 2;  // instances from -2 to +2 tiles in x and y: rays travel at most 2 tiles sideways

// PCG32 (O'Neill): small, fast, good enough for Monte Carlo; seeded per texel, view, sample.
struct Rng {
  uint64_t state, inc;
  Rng(uint64_t seed, uint64_t stream) : state(0), inc((stream << 1u) | 1u) {
    next();
    state += seed;
    next();
  }
  uint32_t next() {
    const uint64_t old = state;
    state = old * 6364136223846793005ull + inc;
    const uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((-rot) & 31));
  }
  double uniform() { return next() * (1.0 / 4294967296.0); }
};

uint64_t mix(uint64_t a, uint64_t b) {
  uint64_t z = a * 0x9E3779B97F4A7C15ull + b;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct Hit {
  bool found = false;
  double t = 0;
  glm::dvec3 p{0}, n{0, 0, 1}, ng{0, 0, 1};
  size_t cell = 0;
};

class Scene {
 public:
  explicit Scene(const Mesostructure& m) : m_(m) {
    device_ = rtcNewDevice(nullptr);
    tile_ = rtcNewScene(device_);
    const int n = m.n;
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                          static_cast<size_t>(n + 1) * (n + 1)));
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        float* p = v + 3 * (static_cast<size_t>(j) * (n + 1) + i);
        p[0] = static_cast<float>(i) / n;
        p[1] = static_cast<float>(j) / n;
        p[2] = m.h(i, j);
      }
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                               2 * static_cast<size_t>(n) * n));
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const unsigned v00 = j * (n + 1) + i, v10 = v00 + 1, v01 = v00 + (n + 1), v11 = v01 + 1;
        unsigned* t = idx + 6 * (static_cast<size_t>(j) * n + i);
        t[0] = v00, t[1] = v10, t[2] = v11;  // primID 2q: (v00, v10, v11)
        t[3] = v00, t[4] = v11, t[5] = v01;  // primID 2q+1: (v00, v11, v01)
      }
    rtcCommitGeometry(g);
    rtcAttachGeometry(tile_, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(tile_);
    scene_ = rtcNewScene(device_);
    for (int dy = -kTiles; dy <= kTiles; ++dy)
      for (int dx = -kTiles; dx <= kTiles; ++dx) {
        RTCGeometry inst = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
        rtcSetGeometryInstancedScene(inst, tile_);
        const float xfm[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, static_cast<float>(dx), static_cast<float>(dy), 0};
        rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
        rtcCommitGeometry(inst);
        rtcAttachGeometry(scene_, inst);
        rtcReleaseGeometry(inst);
      }
    rtcCommitScene(scene_);
    // Vertex normals by central differences of the periodic heightfield.
    normals_.resize(static_cast<size_t>(n) * n);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        normals_[static_cast<size_t>(j) * n + i] =
            glm::normalize(glm::dvec3(-(m.h(i + 1, j) - m.h(i - 1, j)) * n / 2.0, -(m.h(i, j + 1) - m.h(i, j - 1)) * n / 2.0, 1.0));
  }
  ~Scene() {
    rtcReleaseScene(scene_);
    rtcReleaseScene(tile_);
    rtcReleaseDevice(device_);
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  Hit intersect(const glm::dvec3& o, const glm::dvec3& d, double tmax = kInf) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = static_cast<float>(o.x), rh.ray.org_y = static_cast<float>(o.y), rh.ray.org_z = static_cast<float>(o.z);
    rh.ray.dir_x = static_cast<float>(d.x), rh.ray.dir_y = static_cast<float>(d.y), rh.ray.dir_z = static_cast<float>(d.z);
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = static_cast<float>(tmax);
    rh.ray.mask = 0xFFFFFFFF;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &ctx, &rh);
    Hit h;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
    h.found = true;
    h.t = rh.ray.tfar;
    h.p = o + d * h.t;
    h.ng = glm::normalize(glm::dvec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z));
    const int n = m_.n;
    const unsigned q = rh.hit.primID / 2;
    const int i = static_cast<int>(q % n), j = static_cast<int>(q / n);
    h.cell = static_cast<size_t>(j) * n + i;
    if (m_.smooth_normals) {
      auto N = [&](int a, int b) { return normals_[static_cast<size_t>(((b % n) + n) % n) * n + ((a % n) + n) % n]; };
      const double u = rh.hit.u, v = rh.hit.v;
      const glm::dvec3 n00 = N(i, j), n10 = N(i + 1, j), n01 = N(i, j + 1), n11 = N(i + 1, j + 1);
      h.n = (rh.hit.primID % 2 == 0) ? glm::normalize((1 - u - v) * n00 + u * n10 + v * n11)
                                     : glm::normalize((1 - u - v) * n00 + u * n11 + v * n01);
    } else {
      h.n = h.ng;
    }
    return h;
  }

  bool occluded(const glm::dvec3& o, const glm::dvec3& d, double tmax = kInf) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r{};
    r.org_x = static_cast<float>(o.x), r.org_y = static_cast<float>(o.y), r.org_z = static_cast<float>(o.z);
    r.dir_x = static_cast<float>(d.x), r.dir_y = static_cast<float>(d.y), r.dir_z = static_cast<float>(d.z);
    r.tnear = 0.0f;
    r.tfar = static_cast<float>(tmax);
    r.mask = 0xFFFFFFFF;
    rtcOccluded1(scene_, &ctx, &r);
    return r.tfar < 0.0f;
  }

 private:
  const Mesostructure& m_;
  RTCDevice device_;
  RTCScene tile_, scene_;
  std::vector<glm::dvec3> normals_;
};

glm::dvec3 refract_dir(const glm::dvec3& d, const glm::dvec3& n, double eta_ratio) {
  // d incident (unit, towards the surface), n facing the incident side, eta_ratio = n1 / n2.
  const double c = -glm::dot(n, d);
  const double k = 1 - eta_ratio * eta_ratio * (1 - c * c);
  if (k < 0) return glm::dvec3(0);
  return eta_ratio * d + (eta_ratio * c - std::sqrt(k)) * n;
}

struct Counters {
  uint64_t primary = 0, shadow = 0, bounce = 0;
};

// One path's contribution to every light at once: the geometry (primary hit, refraction,
// bounces) does not depend on the light; at each vertex every light is evaluated.
class Integrator {
 public:
  Integrator(const Mesostructure& m, const Scene& s, const std::vector<glm::dvec3>& lights, int bounces)
      : m_(m), s_(s), lights_(lights), bounces_(bounces) {
    const double half = m.source_half_angle_deg * kPi / 180.0;
    cos_source_ = std::cos(half);
    source_solid_angle_ = 2 * kPi * (1 - cos_source_);
    z_top_ = std::max<double>(m.max_height(), m.water_level.value_or(-1e30)) + 1e-3;
    eta_ = m.water_ior;
    for (const auto& wi : lights_) {
      // Light refracted into the water (pointing towards the light), and the irradiance it
      // brings onto a horizontal plane through the surface.
      glm::dvec3 t(wi.x / eta_, wi.y / eta_, 0.0);
      t.z = std::sqrt(std::max(0.0, 1 - t.x * t.x - t.y * t.y));
      in_water_.push_back(t);
      in_water_e_.push_back((1 - fresnel_dielectric(wi.z, eta_)) * wi.z);
    }
  }

  // Adds into out[light * 3 + c] the radiance towards wo seen through reference point (x, y).
  // With water_vis: the mirror reflection at the water surface is not added; *water_vis gains 1
  // where the path meets open water whose mirror direction is unblocked (the water layer's W).
  void trace(double x, double y, const glm::dvec3& wo, Rng& rng, std::vector<double>& out, Counters& k,
             double* water_vis = nullptr) const {
    glm::dvec3 o = glm::dvec3(x, y, 0.0) + wo * (z_top_ / wo.z);
    glm::dvec3 d = -wo;
    glm::dvec3 weight(1.0);
    const bool water = m_.water_level.has_value();
    const double w = water ? *m_.water_level : -1e30;
    bool in_water = false;
    for (int depth = 0; depth <= bounces_; ++depth) {
      // Next event: the water plane or the heightfield.
      double t_plane = kInf;
      if (water) {
        if (!in_water && d.z < 0 && o.z > w) t_plane = (o.z - w) / -d.z;
        if (in_water && d.z > 0) t_plane = (w - o.z) / d.z;
      }
      const Hit h = s_.intersect(o, d, t_plane);
      depth == 0 ? ++k.primary : ++k.bounce;
      if (!h.found) {
        if (t_plane == kInf) return;  // escapes: the acquisition room is black
        // The water surface.
        const glm::dvec3 q = o + d * t_plane;
        const glm::dvec3 up(0, 0, 1);
        if (!in_water) {
          const double cos_o = -d.z;
          const double F = fresnel_dielectric(cos_o, eta_);
          if (depth == 0) {
            // Mirror reflection of the acquisition light: E_perp spread over the source's solid
            // angle, so B = F / Omega_s inside the source's cone.
            const glm::dvec3 r = glm::reflect(d, up);
            if (water_vis) {
              ++k.shadow;
              if (!s_.occluded(q + up * 1e-6, r)) *water_vis += 1;
            } else {
              for (size_t li = 0; li < lights_.size(); ++li)
                if (glm::dot(r, lights_[li]) >= cos_source_ && !s_.occluded(q + up * 1e-6, lights_[li]))
                  for (int c = 0; c < 3; ++c) out[li * 3 + c] += weight[c] * F / source_solid_angle_;
            }
            // Into the water: radiance leaving water for air is scaled by (1 - F) / eta^2.
            weight *= (1 - F) / (eta_ * eta_);
          } else if (rng.uniform() < F) {
            d = glm::reflect(d, up);
            o = q;
            --depth;  // a reflection at the interface is not a bounce either
            continue;
          } else {
            weight *= 1.0 / (eta_ * eta_);
          }
          d = glm::normalize(refract_dir(d, up, 1.0 / eta_));
          o = q;
          in_water = true;
          --depth;  // crossing the interface is not a bounce
          continue;
        }
        // From below: total internal reflection beyond the critical angle.
        const double F = fresnel_dielectric(d.z, 1.0 / eta_);
        if (rng.uniform() < F) {
          d = glm::reflect(d, -up);
          o = q;
          --depth;
          continue;
        }
        weight *= eta_ * eta_;
        d = glm::normalize(refract_dir(d, -up, eta_));
        o = q;
        in_water = false;
        --depth;
        continue;
      }
      // A surface: direct light from every light, then perhaps a bounce.
      const glm::vec3 albedo = m_.albedo[h.cell];
      const SurfaceKind kind = m_.kind[h.cell];
      const glm::dvec3 n = glm::dot(h.n, -d) > 0 ? h.n : h.ng;
      const glm::dvec3 wo_local = -d;
      const glm::dvec3 p = h.p + h.ng * 1e-6;
      for (size_t li = 0; li < lights_.size(); ++li) {
        glm::dvec3 wi;
        double e = 0;  // irradiance on the surface, for E_perp = 1
        if (!in_water) {
          wi = lights_[li];
          const double c = glm::dot(n, wi);
          if (c <= 0 || glm::dot(h.ng, wi) <= 0) continue;
          ++k.shadow;
          if (s_.occluded(p, wi)) continue;
          e = c;
        } else {
          wi = in_water_[li];
          const double c = glm::dot(n, wi);
          if (c <= 0 || glm::dot(h.ng, wi) <= 0) continue;
          const double t_up = (w - p.z) / wi.z;
          ++k.shadow;
          if (s_.occluded(p, wi, t_up)) continue;
          const glm::dvec3 q = p + wi * t_up;
          ++k.shadow;
          if (s_.occluded(q + glm::dvec3(0, 0, 1e-6), lights_[li])) continue;
          // (1 - F) E cos(theta_i) through the surface, spread along the refracted beam.
          e = in_water_e_[li] * c / wi.z;
        }
        double f_diffuse = 1.0 / kPi;  // times albedo per channel
        double f_extra = 0.0;          // achromatic
        if (kind == SurfaceKind::kCoated && !in_water) {
          f_extra = ggx_water(n, wi, wo_local);
        } else if (kind == SurfaceKind::kBeads) {
          const double sigma = m_.bead_width_deg * kPi / 180.0;
          const double gamma = std::acos(std::clamp(glm::dot(wi, wo_local), -1.0, 1.0));
          const double cos_o = std::max(glm::dot(n, wo_local), 0.05);
          f_extra = m_.bead_retro * std::exp(-gamma * gamma / (2 * sigma * sigma)) / (2 * kPi * sigma * sigma) / cos_o;
        }
        for (int c = 0; c < 3; ++c) out[li * 3 + c] += weight[c] * e * (albedo[c] * f_diffuse + f_extra);
      }
      if (depth == bounces_) return;
      // Cosine-weighted bounce: f cos / pdf = albedo for the diffuse part.
      const double u1 = rng.uniform(), u2 = rng.uniform();
      const double r = std::sqrt(u1), phi = 2 * kPi * u2;
      const glm::dvec3 local(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1 - u1)));
      const glm::dvec3 tx = glm::normalize(std::abs(n.x) > 0.9 ? glm::cross(n, glm::dvec3(0, 1, 0)) : glm::cross(n, glm::dvec3(1, 0, 0)));
      const glm::dvec3 ty = glm::cross(n, tx);
      d = glm::normalize(tx * local.x + ty * local.y + n * local.z);
      if (glm::dot(d, h.ng) <= 0) return;
      weight *= glm::dvec3(albedo);
      o = p;
    }
  }

 private:
  double ggx_water(const glm::dvec3& n, const glm::dvec3& wi, const glm::dvec3& wo) const {
    const double ci = glm::dot(n, wi), co = glm::dot(n, wo);
    if (ci <= 0 || co <= 0) return 0;
    const glm::dvec3 hv = glm::normalize(wi + wo);
    const double a2 = m_.coat_roughness * m_.coat_roughness;
    const double nh = glm::dot(n, hv);
    const double den = nh * nh * (a2 - 1) + 1;
    const double D = a2 / (kPi * den * den);
    auto g1 = [&](double c) { return 2 * c / (c + std::sqrt(a2 + (1 - a2) * c * c)); };
    return fresnel_dielectric(glm::dot(hv, wi), eta_) * D * g1(ci) * g1(co) / (4 * ci * co);
  }

  const Mesostructure& m_;
  const Scene& s_;
  const std::vector<glm::dvec3>& lights_;
  int bounces_;
  double cos_source_ = 1, source_solid_angle_ = 1, z_top_ = 0, eta_ = 1.333;
  std::vector<glm::dvec3> in_water_;
  std::vector<double> in_water_e_;
};

}  // namespace

double fresnel_dielectric(double cos_i, double eta) {
  cos_i = std::clamp(cos_i, 0.0, 1.0);
  const double sin_t2 = (1 - cos_i * cos_i) / (eta * eta);
  if (sin_t2 >= 1) return 1.0;
  const double cos_t = std::sqrt(1 - sin_t2);
  const double rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  const double rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

Result<SynthStats> synthesize(const Mesostructure& m, const SynthOptions& o, const TexelSink& sink) {
  if (o.size < 1 || o.lights.empty() || o.views.empty() || o.spp < 1 || o.bounces < 0) {
    return make_error("synth needs a size >= 1, light and view directions, spp >= 1, bounces >= 0");
  }
  for (const auto& v : o.views)
    if (v.theta_deg >= 89.0) {
      return make_error(fmt::format("view direction theta {} deg is too grazing for an orthographic view (< 89 deg)", v.theta_deg));
    }
  const auto t0 = std::chrono::steady_clock::now();
  const Scene scene(m);
  std::vector<glm::dvec3> lights;
  for (const auto& l : o.lights) lights.push_back(l.vector());
  const Integrator integ(m, scene, lights, o.bounces);
  const size_t nl = o.lights.size(), nv = o.views.size();
  const size_t per_texel = nl * nv * 3;
  const bool split = o.water && m.water_level.has_value();
  if (o.water) *o.water = WaterLayer{};
  if (split) {
    const uint64_t bytes = static_cast<uint64_t>(o.size) * o.size * nv * 4;
    if (bytes > kMaxWaterLayerBytes)
      return make_error(fmt::format("the water layer of {}x{} texels x {} views would take {:.1f} GB (at most 1 GiB): "
                                    "acquire a smaller size or write the full BTF (--water-layer off)",
                                    o.size, o.size, nv, bytes / 1e9));
    o.water->params.ior = m.water_ior;
    o.water->params.level_m = *m.water_level * m.tile_size_m;
    o.water->params.source_half_angle_deg = m.source_half_angle_deg;
    o.water->texels = static_cast<size_t>(o.size) * o.size;
    o.water->views = nv;
    o.water->visibility.assign(o.water->texels * nv, 0.0f);
  }
  const int rows_per_batch = std::max(2, static_cast<int>(std::thread::hardware_concurrency()) * 2);
  std::vector<float> batch;
  std::atomic<uint64_t> primary{0}, shadow{0}, bounce{0};
  for (int row0 = 0; row0 < o.size; row0 += rows_per_batch) {
    const int rows = std::min(rows_per_batch, o.size - row0);
    batch.assign(static_cast<size_t>(rows) * o.size * per_texel, 0.0f);
    tbb::parallel_for(0, rows * o.size, [&](int k) {
      const int y = row0 + k / o.size, x = k % o.size;
      const size_t texel = static_cast<size_t>(y) * o.size + x;
      std::vector<double> acc(nl * 3);
      Counters c;
      float* dst = &batch[static_cast<size_t>(k) * per_texel];
      for (size_t vi = 0; vi < nv; ++vi) {
        std::fill(acc.begin(), acc.end(), 0.0);
        const glm::dvec3 wo = o.views[vi].vector();
        double vis = 0;
        for (int s = 0; s < o.spp; ++s) {
          Rng rng(mix(o.seed, texel), mix(vi, static_cast<uint64_t>(s)));
          // Jittered position inside the texel; the texture's y runs with the tile's y.
          const double px = (x + rng.uniform()) / o.size, py = (y + rng.uniform()) / o.size;
          integ.trace(px, py, wo, rng, acc, c, split ? &vis : nullptr);
        }
        if (split) o.water->visibility[texel * nv + vi] = static_cast<float>(vis / o.spp);
        for (size_t li = 0; li < nl; ++li)
          for (int ch = 0; ch < 3; ++ch) dst[(li * nv + vi) * 3 + ch] = static_cast<float>(acc[li * 3 + ch] / o.spp);
      }
      primary += c.primary;
      shadow += c.shadow;
      bounce += c.bounce;
    });
    if (auto taken = sink(batch.data(), static_cast<size_t>(rows) * o.size); !taken) return taken.error();
    if (o.progress)
      o.progress(row0 + rows, o.size, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  SynthStats stats;
  stats.primary_rays = primary;
  stats.shadow_rays = shadow;
  stats.bounce_rays = bounce;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

double embree_baseline_rays_per_second(const Mesostructure& m, uint64_t rays, uint64_t seed, bool occlusion) {
  const Scene scene(m);
  const double z_top = m.max_height() + 1e-3;
  std::atomic<uint64_t> hits{0};
  const auto t0 = std::chrono::steady_clock::now();
  tbb::parallel_for(uint64_t(0), rays / 1024, [&](uint64_t block) {
    Rng rng(seed, block);
    uint64_t local = 0;
    for (int k = 0; k < 1024; ++k) {
      // Random directions in the upper hemisphere (cosine-weighted), aimed down through a
      // random point of the reference plane: the same kind of query as synth's primary rays.
      const double u1 = rng.uniform(), u2 = rng.uniform();
      const double r = std::sqrt(u1), phi = 2 * kPi * u2;
      const glm::dvec3 wo(r * std::cos(phi), r * std::sin(phi), std::max(std::sqrt(1 - u1), 0.26));
      const glm::dvec3 w = glm::normalize(wo);
      if (occlusion) {
        // From a point just above the heightfield's sample under (x, y), towards the sky.
        const double x = rng.uniform(), y = rng.uniform();
        const int i = static_cast<int>(x * m.n), j = static_cast<int>(y * m.n);
        local += scene.occluded(glm::dvec3(x, y, m.h(i, j) + 1e-4), w);
      } else {
        const glm::dvec3 o = glm::dvec3(rng.uniform(), rng.uniform(), 0) + w * (z_top / w.z);
        local += scene.intersect(o, -w).found;
      }
    }
    hits += local;
  });
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // The hit count keeps the queries from being optimised away.
  return hits.load() == ~0ull ? 0.0 : static_cast<double>(rays / 1024 * 1024) / s;
}

}  // namespace roadlux::btf
