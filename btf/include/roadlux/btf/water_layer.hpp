#pragma once
// The water surface's reflection, kept outside the BTF.
//
// A BTF sampled at 81 directions cannot hold a mirror lobe narrower than its sampling: a smooth
// water film reflects a point light as a Dirac, a 1 deg acquisition light as a peak 10^3-10^4
// times the diffuse light, and a compressed table scaled to that peak loses the rest (wet cmf
// rel_rmse 42-118 before this layer, docs/benchmarks.md). So `btf synth` writes the wet BTF
// without the light that leaves by reflection at the water surface, plus, per texel, what that
// reflection needs and only the geometry knows: the water visibility
//
//   W(x, wo) = share of the texel's footprint, seen from wo, that is open water whose mirror
//              direction r(wo) = (-wo.x, -wo.y, wo.z) is not blocked by the mesostructure,
//
// (so W holds coverage, masking by the stones and the shadowing of the reflected ray; the water
// surface is flat: normal n, height `level_m`). The reflection is then analytic:
//
//   B_total(x, wi, wo) = B_btf(x, wi, wo) + W(x, wo) * B_water(wi, wo)
//   B_water(wi, wo)    = (1 / Omega) * integral over the source's disc of F(wi.h) D(h) G2(wi, wo) / (4 cos theta_o)
//
// with F the unpolarised Fresnel reflectance of water (n = 1.333), D and G2 the GGX (Trowbridge-
// Reitz) distribution and its height-correlated Smith masking-shadowing at roughness alpha, and
// the source a disc of angular radius delta (solid angle Omega = 2 pi (1 - cos delta)). At
// alpha = 0 the integral is F(theta_o) / Omega inside the source's cone and 0 outside: what
// `btf synth` traces, so BTF + layer equals the full synthesis (a unit test holds it at all 6561
// UBO2003 pairs). A renderer sets alpha from the weather (water_alpha) and delta from its lamp.
// The layer is achromatic: water's reflectance is grey.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json_fwd.hpp>

#include "roadlux/btf/sampling.hpp"
#include "roadlux/support/error.hpp"

namespace roadlux::btf {

struct WaterLayerParams {
  double ior = 1.333;                  // water's index of refraction
  double level_m = 0;                  // the flat water surface's height over the reference plane
  double source_half_angle_deg = 1.0;  // the acquisition light's angular radius
};

// The parameters as files store them (`ior` [1, 3], `level_m` [-1000, 1000],
// `source_half_angle_deg` (0, 90]); throws std::runtime_error naming the key (`prefix` + key).
WaterLayerParams water_params_from_json(const nlohmann::json& j, const std::string& prefix = "");

// What `btf synth` measures: W per texel and sampled view direction, in [0, 1].
struct WaterLayer {
  WaterLayerParams params;
  size_t texels = 0, views = 0;
  std::vector<float> visibility;  // [texel][view]
  float at(size_t texel, size_t view) const { return visibility[texel * views + view]; }
  bool empty() const { return texels == 0; }
};

// The lobe's parameters for one evaluation.
struct WaterLobe {
  double ior = 1.333;
  double source_half_angle_rad = 0;  // 0: a point source
  double alpha = 0;                  // GGX roughness of the water surface; 0: a mirror
};

// B_water(wi, wo) in sr^-1 per unit visibility; wi towards the light, wo towards the viewer,
// unit vectors in the surface frame (n = +z). 0 below the horizon. A mirror (alpha below
// kMirrorAlpha) under a point source is a Dirac: 0 everywhere, as a BTF lookup would see it.
inline constexpr double kMirrorAlpha = 1e-4;
double water_lobe(const glm::dvec3& wi, const glm::dvec3& wo, const WaterLobe& lobe);

// The same lobe in closed form, for a shader (one GGX evaluation, no quadrature): the source's
// disc folded into the roughness, alpha_e^2 = alpha^2 + delta^2 / (4 cos theta_o), which
// matches the disc average's peak F / Omega at alpha = 0 (GGX's D(0) = 1 / (pi alpha^2),
// B = F D G2 / (4 cos theta_o), Omega ~ pi delta^2) and keeps its energy. A mirror under a
// point source stays a Dirac (0). Its error against water_lobe is measured by a unit test
// and in docs/formats.md.
double water_lobe_closed_form(const glm::dvec3& wi, const glm::dvec3& wo, const WaterLobe& lobe);

// The water surface's GGX roughness from the weather (docs/formats.md, "The water layer"):
//   alpha^2 = alpha_calm^2 + k_rain * R * d / (d + d_damp)
// R the rain rate (mm/h), d the film depth (mm), alpha_calm = 0.005 (a film at rest: surface
// tension leaves it a near mirror), k_rain = 1e-3 per mm/h (so 10 mm/h on a deep film gives
// alpha = 0.1, ripples of about 6 deg), d_damp = 0.5 mm (ripples on a film thinner than a
// raindrop's crater are damped by the road beneath). An engineering model, continuous and
// monotone in both inputs, not a fit to measurements.
double water_alpha(double rain_mm_per_h, double film_mm);

// The compressed layer: W ~ clamp(mean(v) + sum_r c_r(x) b_r(v), 0, 1), a principal-component
// fit over the texels' view vectors, coefficients quantised to 8 bits per component.
inline constexpr int kMaxWaterRank = 16;
struct CompressedWater {
  WaterLayerParams params;
  size_t texels = 0, views = 0;
  int rank = 0;
  std::vector<float> mean;          // [view]
  std::vector<float> basis;         // [rank][view]
  std::vector<float> coef_range;    // [rank][2]: offset, step of the 8-bit codes
  std::vector<uint8_t> coef;        // [texel][rank]
  size_t bytes() const { return mean.size() * 4 + basis.size() * 4 + coef_range.size() * 4 + coef.size(); }
  float visibility(size_t texel, size_t view) const;
};
Result<CompressedWater> compress_water(const WaterLayer& w, int rank);
// The layer's RMS error against another measurement of the same visibility (say a converged one).
double water_rmse(const CompressedWater& c, const WaterLayer& target);

}  // namespace roadlux::btf
