#pragma once
// A periodic heightfield mesostructure with per-cell reflectance, optionally under a flat water
// film: what `roadlux btf synth` ray-traces. Lengths are in tile units (the tile's side is 1);
// tile_size_m converts to metres.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json_fwd.hpp>

#include "roadlux/support/error.hpp"

namespace roadlux::btf {

enum class SurfaceKind : uint8_t {
  kLambert = 0,  // rho / pi
  kCoated = 1,   // rho / pi under a thin water film: plus a GGX specular coat (wet surfaces above water)
  kBeads = 2,    // rho / pi plus a retroreflective lobe (glass beads in road paint)
};

struct Mesostructure {
  std::string name;
  int n = 0;                       // n x n height samples, periodic
  double tile_size_m = 0.05;
  std::vector<float> height;       // tile units, [j * n + i]
  std::vector<glm::vec3> albedo;   // per cell (the square from sample (i, j) to (i+1, j+1))
  std::vector<SurfaceKind> kind;   // per cell
  std::optional<double> water_level;  // tile units: a flat water surface z = level
  double water_ior = 1.333;
  double coat_roughness = 0.08;    // GGX alpha of the wet film on surfaces above the water
  double bead_retro = 0.016;       // share of light the beads send back towards the source (EN 1436-calibrated)
  double bead_width_deg = 2.0;     // angular width (sigma) of the retroreflected lobe
  double source_half_angle_deg = 1.0;  // the acquisition light's angular radius (mirror peaks)
  bool smooth_normals = true;      // interpolate vertex normals (false: flat facets, for checks)

  float h(int i, int j) const {
    i = ((i % n) + n) % n;
    j = ((j % n) + n) % n;
    return height[static_cast<size_t>(j) * n + i];
  }
  float min_height() const;
  float max_height() const;
};

// Built-in procedural materials: "lambert", "asphalt-dry", "asphalt-wet", "marking-paint",
// "pavement-puddles". `params` overrides the defaults (keys per material, see
// docs/formats.md); an unknown key or a value out of range is an error naming it.
// Errors name the file and key: "asphalt.json: stone_radius_m: expected a number in [...]".
Result<Mesostructure> make_material(const std::string& name, const nlohmann::json& params, int resolution, uint64_t seed,
                                    const std::string& source);
// A material file: {"material": "asphalt-wet", ...parameters}.
Result<Mesostructure> load_material_file(const std::string& path, int resolution, uint64_t seed);
// A user's height map (16-bit PNG or EXR): height = value (0..1 for PNG) * height_scale_m,
// uniform Lambertian albedo, tile_size_m the map's physical side.
Result<Mesostructure> heightfield_from_image(const std::string& path, double height_scale_m, double albedo,
                                             double tile_size_m);

std::vector<std::string> material_names();

}  // namespace roadlux::btf
