#include "roadlux/support/read_file.hpp"
#include "roadlux/btf/mesostructure.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <set>

#include <OpenImageIO/imagebuf.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace roadlux::btf {
namespace {

using nlohmann::json;

struct Failure {
  std::string message;
};

// Reads a material's parameters, remembering which keys were used so that the rest can be
// reported as unknown.
class Params {
 public:
  Params(const json& j, std::string source) : j_(j), source_(std::move(source)) {
    if (!j_.is_null() && !j_.is_object()) throw Failure{source_ + ": material parameters must be a JSON object"};
  }
  double number(const std::string& key, double def, double lo, double hi) {
    used_.insert(key);
    if (!j_.is_object() || !j_.contains(key)) return def;
    const auto& v = j_[key];
    if (!v.is_number()) throw Failure{fmt::format("{}: {}: expected a number, got {}", source_, key, v.dump())};
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi)
      throw Failure{fmt::format("{}: {}: expected a number in [{}, {}], got {}", source_, key, lo, hi, d)};
    return d;
  }
  bool boolean(const std::string& key, bool def) {
    used_.insert(key);
    if (!j_.is_object() || !j_.contains(key)) return def;
    if (!j_[key].is_boolean()) throw Failure{fmt::format("{}: {}: expected true or false, got {}", source_, key, j_[key].dump())};
    return j_[key].get<bool>();
  }
  glm::vec3 colour(const std::string& key, glm::vec3 def) {
    used_.insert(key);
    if (!j_.is_object() || !j_.contains(key)) return def;
    const auto& v = j_[key];
    if (v.is_number()) {
      const double d = v.get<double>();
      if (d < 0 || d > 1) throw Failure{fmt::format("{}: {}: expected an albedo in [0, 1], got {}", source_, key, d)};
      return glm::vec3(static_cast<float>(d));
    }
    if (!v.is_array() || v.size() != 3) throw Failure{fmt::format("{}: {}: expected a number or [r, g, b], got {}", source_, key, v.dump())};
    glm::vec3 c;
    for (int k = 0; k < 3; ++k) {
      if (!v[k].is_number() || v[k].get<double>() < 0 || v[k].get<double>() > 1)
        throw Failure{fmt::format("{}: {}[{}]: expected a number in [0, 1], got {}", source_, key, k, v[k].dump())};
      c[k] = v[k].get<float>();
    }
    return c;
  }
  void finish(const std::set<std::string>& also_allowed = {}) const {
    if (!j_.is_object()) return;
    for (const auto& [k, v] : j_.items())
      if (!used_.contains(k) && !also_allowed.contains(k)) {
        std::string keys;
        for (const auto& u : used_) keys += (keys.empty() ? "" : ", ") + u;
        throw Failure{fmt::format("{}: {}: unknown parameter (this material takes: {})", source_, k, keys)};
      }
  }

 private:
  const json& j_;
  std::string source_;
  std::set<std::string> used_;
};

// Periodic value noise on an integer lattice of period `cells`, smoothly interpolated.
class PeriodicNoise {
 public:
  PeriodicNoise(int cells, uint64_t seed) : cells_(cells), v_(static_cast<size_t>(cells) * cells) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (auto& x : v_) x = u(rng);
  }
  float at(double x, double y) const {  // x, y in tile units
    const double fx = x * cells_, fy = y * cells_;
    const int i = static_cast<int>(std::floor(fx)), j = static_cast<int>(std::floor(fy));
    const double tx = fx - i, ty = fy - j;
    auto s = [](double t) { return t * t * (3 - 2 * t); };
    auto g = [&](int a, int b) { return v_[static_cast<size_t>(((b % cells_) + cells_) % cells_) * cells_ + ((a % cells_) + cells_) % cells_]; };
    const double a = g(i, j) + (g(i + 1, j) - g(i, j)) * s(tx);
    const double b = g(i, j + 1) + (g(i + 1, j + 1) - g(i, j + 1)) * s(tx);
    return static_cast<float>(a + (b - a) * s(ty));
  }

 private:
  int cells_;
  std::vector<float> v_;
};

float fbm(const std::vector<PeriodicNoise>& octaves, double x, double y) {
  float sum = 0, amp = 1, norm = 0;
  for (const auto& o : octaves) {
    sum += amp * o.at(x, y);
    norm += amp;
    amp *= 0.5f;
  }
  return sum / norm;
}

std::vector<PeriodicNoise> octaves(int base_cells, int count, uint64_t seed) {
  std::vector<PeriodicNoise> o;
  for (int k = 0; k < count; ++k) o.emplace_back(base_cells << k, seed + 7919 * k);
  return o;
}

Mesostructure blank(const std::string& name, int n, double tile_size_m) {
  Mesostructure m;
  m.name = name;
  m.n = n;
  m.tile_size_m = tile_size_m;
  m.height.assign(static_cast<size_t>(n) * n, 0.0f);
  m.albedo.assign(static_cast<size_t>(n) * n, glm::vec3(0.5f));
  m.kind.assign(static_cast<size_t>(n) * n, SurfaceKind::kLambert);
  return m;
}

struct Stone {
  double x, y, r, top;  // tile units
  glm::vec3 albedo;
};

// Aggregate stones in a dark binder: periodic dart throwing of discs, each a flattened dome.
Mesostructure asphalt(const std::string& name, Params& p, int n, uint64_t seed, bool wet) {
  const double tile = p.number("tile_size_m", 0.04, 0.001, 10.0);
  Mesostructure m = blank(name, n, tile);
  const double rmin = p.number("stone_radius_min_m", 0.0015, 1e-5, 1.0) / tile;
  const double rmax = p.number("stone_radius_max_m", 0.005, 1e-5, 1.0) / tile;
  const double cover = p.number("stone_cover", 0.55, 0.0, 0.9);
  const double stone_h = p.number("stone_height_m", 0.002, 0.0, 1.0) / tile;
  const double binder_rough = p.number("binder_roughness_m", 0.0002, 0.0, 1.0) / tile;
  const glm::vec3 binder = p.colour("binder_albedo", glm::vec3(0.045f));
  const double amin = p.number("stone_albedo_min", 0.08, 0.0, 1.0);
  const double amax = p.number("stone_albedo_max", 0.25, 0.0, 1.0);
  m.source_half_angle_deg = p.number("source_half_angle_deg", 1.0, 0.05, 20.0);
  m.smooth_normals = p.boolean("smooth_normals", true);
  double water_fill = 0, darkening = 1;
  if (wet) {
    water_fill = p.number("water_fill", 0.6, 0.0, 1.0);
    darkening = p.number("wet_darkening", 0.6, 0.05, 1.0);
    m.coat_roughness = p.number("coat_roughness", 0.08, 0.005, 1.0);
    m.water_ior = p.number("water_ior", 1.333, 1.0, 2.0);
  }
  p.finish({"material"});
  if (rmin > rmax) throw Failure{fmt::format("{}: stone_radius_min_m is larger than stone_radius_max_m", name)};

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Stone> stones;
  double area = 0;
  for (int attempt = 0; attempt < 200000 && area < cover; ++attempt) {
    Stone s{u01(rng), u01(rng), rmin + (rmax - rmin) * std::pow(u01(rng), 1.5), 0, {}};
    bool ok = true;
    for (const auto& o : stones) {
      double dx = std::abs(s.x - o.x), dy = std::abs(s.y - o.y);
      dx = std::min(dx, 1 - dx), dy = std::min(dy, 1 - dy);  // periodic distance
      if (dx * dx + dy * dy < std::pow(0.92 * (s.r + o.r), 2)) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    s.top = stone_h * (0.6 + 0.8 * u01(rng)) * (s.r / rmax);
    const float a = static_cast<float>(amin + (amax - amin) * u01(rng));
    s.albedo = glm::vec3(a * (0.95f + 0.1f * static_cast<float>(u01(rng))), a, a * (0.92f + 0.1f * static_cast<float>(u01(rng))));
    area += 3.14159265 * s.r * s.r;
    stones.push_back(s);
  }
  const auto noise = octaves(8, 4, seed ^ 0x9e3779b97f4a7c15ull);
  const auto tint = octaves(4, 3, seed ^ 0x51ed27ull);
  std::vector<int> owner(m.height.size(), -1);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = (i + 0.5) / n, y = (j + 0.5) / n;
      const size_t c = static_cast<size_t>(j) * n + i;
      m.height[c] = static_cast<float>(binder_rough * fbm(noise, static_cast<double>(i) / n, static_cast<double>(j) / n));
      const float t = 1.0f + 0.25f * fbm(tint, x, y);
      m.albedo[c] = binder * t;
    }
  // Stamp each stone (periodic images), keeping the highest surface.
  for (size_t s = 0; s < stones.size(); ++s) {
    const Stone& st = stones[s];
    const int r_cells = static_cast<int>(std::ceil(st.r * n)) + 1;
    const int ci = static_cast<int>(st.x * n), cj = static_cast<int>(st.y * n);
    for (int dj = -r_cells; dj <= r_cells; ++dj)
      for (int di = -r_cells; di <= r_cells; ++di) {
        const int i = ((ci + di) % n + n) % n, j = ((cj + dj) % n + n) % n;
        double dx = std::abs(static_cast<double>(i) / n - st.x), dy = std::abs(static_cast<double>(j) / n - st.y);
        dx = std::min(dx, 1 - dx), dy = std::min(dy, 1 - dy);
        const double q = 1.0 - (dx * dx + dy * dy) / (st.r * st.r);
        if (q <= 0) continue;
        const float z = static_cast<float>(st.top * std::pow(q, 0.35));
        const size_t c = static_cast<size_t>(j) * n + i;
        if (z > m.height[c]) {
          m.height[c] = z;
          owner[c] = static_cast<int>(s);
        }
      }
  }
  for (size_t c = 0; c < owner.size(); ++c)
    if (owner[c] >= 0) m.albedo[c] = stones[static_cast<size_t>(owner[c])].albedo;
  if (wet) {
    std::vector<float> sorted = m.height;
    std::sort(sorted.begin(), sorted.end());
    const size_t q = std::min(sorted.size() - 1, static_cast<size_t>(water_fill * (sorted.size() - 1)));
    if (water_fill > 0) m.water_level = sorted[q] + 1e-6;
    for (size_t c = 0; c < m.albedo.size(); ++c) {
      m.albedo[c] *= static_cast<float>(darkening);  // wetted pores absorb: darker under and over the film
      if (!m.water_level || m.height[c] > *m.water_level) m.kind[c] = SurfaceKind::kCoated;
    }
  }
  return m;
}

Mesostructure marking_paint(Params& p, int n, uint64_t seed) {
  const double tile = p.number("tile_size_m", 0.01, 0.001, 10.0);
  Mesostructure m = blank("marking-paint", n, tile);
  const glm::vec3 paint = p.colour("paint_albedo", glm::vec3(0.8f, 0.8f, 0.78f));
  const double rough = p.number("roughness_m", 0.00005, 0.0, 1.0) / tile;
  const bool beads = p.boolean("beads", true);
  const double count = p.number("bead_count", 30, 0, 10000);
  const double radius = p.number("bead_radius_m", 0.0003, 1e-6, 1.0) / tile;
  // Calibrated against EN 1436: at its 30 m geometry (illumination 1.24 deg, observation 2.29 deg
  // above the road) the default paint's R_L is 250-320 mcd m^-2 lx^-1 at 64 texels (seeds 1-7),
  // a new white marking (classes R4-R5); 0.3, the first default, gave 5 500.
  m.bead_retro = p.number("bead_retro", 0.016, 0.0, 1.0);
  m.bead_width_deg = p.number("bead_width_deg", 2.0, 0.1, 45.0);
  m.source_half_angle_deg = p.number("source_half_angle_deg", 1.0, 0.05, 20.0);
  m.smooth_normals = p.boolean("smooth_normals", true);
  p.finish({"material"});
  const auto noise = octaves(16, 3, seed);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const size_t c = static_cast<size_t>(j) * n + i;
      m.height[c] = static_cast<float>(rough * fbm(noise, static_cast<double>(i) / n, static_cast<double>(j) / n));
      m.albedo[c] = paint;
    }
  if (beads) {
    std::mt19937_64 rng(seed + 1);
    std::uniform_real_distribution<double> u01(0, 1);
    for (int b = 0; b < static_cast<int>(count); ++b) {
      const double bx = u01(rng), by = u01(rng);
      const int rc = static_cast<int>(std::ceil(radius * n)) + 1;
      for (int dj = -rc; dj <= rc; ++dj)
        for (int di = -rc; di <= rc; ++di) {
          const int i = ((static_cast<int>(bx * n) + di) % n + n) % n, j = ((static_cast<int>(by * n) + dj) % n + n) % n;
          double dx = std::abs(static_cast<double>(i) / n - bx), dy = std::abs(static_cast<double>(j) / n - by);
          dx = std::min(dx, 1 - dx), dy = std::min(dy, 1 - dy);
          const double q = radius * radius - dx * dx - dy * dy;
          if (q <= 0) continue;
          const size_t c = static_cast<size_t>(j) * n + i;
          m.height[c] = std::max(m.height[c], static_cast<float>(0.5 * std::sqrt(q)));  // half-embedded spheres
          m.kind[c] = SurfaceKind::kBeads;
          m.albedo[c] = glm::vec3(0.9f);
        }
    }
  }
  return m;
}

Mesostructure pavement(Params& p, int n, uint64_t seed) {
  const double tile = p.number("tile_size_m", 0.2, 0.01, 10.0);
  Mesostructure m = blank("pavement-puddles", n, tile);
  const int per_side = static_cast<int>(p.number("stones_per_side", 2, 1, 16));
  const double joint = p.number("joint_width_m", 0.012, 0.0, 1.0) / tile;
  const double depth = p.number("joint_depth_m", 0.006, 0.0, 1.0) / tile;
  const double bevel = p.number("bevel_m", 0.004, 0.0, 1.0) / tile;
  const double water = p.number("water_depth_m", 0.005, 0.0, 1.0) / tile;
  const double a_stone = p.number("stone_albedo", 0.28, 0.0, 1.0);
  const double a_var = p.number("stone_albedo_variation", 0.06, 0.0, 0.5);
  const glm::vec3 joint_albedo = p.colour("joint_albedo", glm::vec3(0.12f, 0.11f, 0.09f));
  const double darkening = p.number("wet_darkening", 0.6, 0.05, 1.0);
  m.coat_roughness = p.number("coat_roughness", 0.08, 0.005, 1.0);
  m.water_ior = p.number("water_ior", 1.333, 1.0, 2.0);
  m.source_half_angle_deg = p.number("source_half_angle_deg", 1.0, 0.05, 20.0);
  m.smooth_normals = p.boolean("smooth_normals", true);
  p.finish({"material"});
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<float> stone_albedo(static_cast<size_t>(per_side) * per_side);
  for (auto& a : stone_albedo) a = static_cast<float>(std::clamp(a_stone + a_var * u(rng), 0.0, 1.0));
  const auto noise = octaves(8, 3, seed + 3);
  const double cell = 1.0 / per_side;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = static_cast<double>(i) / n, y = static_cast<double>(j) / n;
      const int sx = std::min(static_cast<int>(x / cell), per_side - 1), sy = std::min(static_cast<int>(y / cell), per_side - 1);
      // Distance to the stone's edge (joints centred on the cell borders).
      const double ex = std::min(x - sx * cell, (sx + 1) * cell - x), ey = std::min(y - sy * cell, (sy + 1) * cell - y);
      const double e = std::min(ex, ey) - 0.5 * joint;
      const size_t c = static_cast<size_t>(j) * n + i;
      if (e <= 0) {
        m.height[c] = static_cast<float>(-depth);
        m.albedo[c] = joint_albedo * static_cast<float>(darkening);
      } else {
        const double bev = bevel > 0 ? std::min(e / bevel, 1.0) : 1.0;
        m.height[c] = static_cast<float>(-depth * (1 - std::sqrt(std::max(0.0, 1 - (1 - bev) * (1 - bev)))) +
                                         0.02 * depth * fbm(noise, x, y));
        const float a = stone_albedo[static_cast<size_t>(sy) * per_side + sx];
        m.albedo[c] = glm::vec3(a, a * 0.97f, a * 0.93f) * static_cast<float>(darkening);
        m.kind[c] = SurfaceKind::kCoated;
      }
    }
  if (water > 0) m.water_level = -depth + water;
  for (size_t c = 0; c < m.height.size(); ++c)
    if (m.water_level && m.height[c] <= *m.water_level) m.kind[c] = SurfaceKind::kLambert;
  return m;
}

}  // namespace

float Mesostructure::min_height() const { return height.empty() ? 0.0f : *std::min_element(height.begin(), height.end()); }
float Mesostructure::max_height() const { return height.empty() ? 0.0f : *std::max_element(height.begin(), height.end()); }

std::vector<std::string> material_names() {
  return {"lambert", "asphalt-dry", "asphalt-wet", "marking-paint", "pavement-puddles"};
}

Result<Mesostructure> make_material(const std::string& name, const json& params, int n, uint64_t seed,
                                    const std::string& source) {
  try {
    if (n < 2 || n > 4096) throw Failure{fmt::format("{}: heightfield resolution {} is outside 2..4096", source, n)};
    Params p(params, source);
    if (name == "lambert") {
      Mesostructure m = blank("lambert", 2, p.number("tile_size_m", 0.01, 1e-4, 100.0));
      const glm::vec3 a = p.colour("albedo", glm::vec3(0.5f));
      for (auto& c : m.albedo) c = a;
      m.smooth_normals = false;
      p.finish({"material"});
      return m;
    }
    if (name == "asphalt-dry") return asphalt(name, p, n, seed, false);
    if (name == "asphalt-wet") return asphalt(name, p, n, seed, true);
    if (name == "marking-paint") return marking_paint(p, n, seed);
    if (name == "pavement-puddles") return pavement(p, n, seed);
    std::string names;
    for (const auto& k : material_names()) names += (names.empty() ? "" : ", ") + k;
    throw Failure{fmt::format("{}: unknown material \"{}\" (known: {})", source, name, names)};
  } catch (const Failure& f) {
    return make_error(f.message);
  }
}

Result<Mesostructure> load_material_file(const std::string& path, int n, uint64_t seed) {
  auto text = support::read_regular_file(path, 1u << 20, "material file");
  if (!text) return text.error();
  json j;
  try {
    j = json::parse(*text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers like 1e999
    return make_error(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
  if (!j.is_object() || !j.contains("material") || !j["material"].is_string()) {
    return make_error(path + ": material: is required (a material name, e.g. \"asphalt-wet\")");
  }
  try {
    return make_material(j["material"].get<std::string>(), j, n, seed, path);
  } catch (const json::exception& e) {  // no JSON error may cross the module
    return make_error(fmt::format("{}: {}", path, e.what()));
  }
}

Result<Mesostructure> heightfield_from_image(const std::string& path, double height_scale_m, double albedo,
                                                    double tile_size_m) {
  OIIO::ImageBuf buf(path);
  if (!buf.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
    return make_error(fmt::format("{}: cannot read the height map: {}", path, buf.geterror()));
  }
  const auto& spec = buf.spec();
  if (spec.width != spec.height || spec.width < 2) {
    return make_error(fmt::format("{}: the height map must be square (it is {}x{})", path, spec.width, spec.height));
  }
  const int n = spec.width;
  Mesostructure m = blank("heightfield:" + path, n, tile_size_m);
  std::vector<float> px(static_cast<size_t>(n) * n);
  buf.get_pixels(OIIO::ROI(0, n, 0, n, 0, 1, 0, 1), OIIO::TypeDesc::FLOAT, px.data());
  for (size_t c = 0; c < px.size(); ++c) {
    if (!std::isfinite(px[c])) {
      return make_error(fmt::format("{}: pixel ({}, {}) is not finite", path, c % n, c / n));
    }
    // Image rows run top-down; the heightfield's j runs along +y (up in the texture).
    const size_t i = c % n, jrow = c / n;
    m.height[(static_cast<size_t>(n) - 1 - jrow) * n + i] = static_cast<float>(px[c] * height_scale_m / tile_size_m);
  }
  for (auto& a : m.albedo) a = glm::vec3(static_cast<float>(albedo));
  return m;
}

}  // namespace roadlux::btf
