#pragma once
// Virtual acquisition: ray-trace a periodic mesostructure (Embree) once per light/view pair.
// Orthographic views through each texel of the reference plane z = 0 (registered by
// construction), shadow rays for self-shadowing, visibility for masking, a flat water film
// with Fresnel reflection and refraction, path-traced interreflections (`bounces`), periodic
// wrap so the result tiles. Deterministic for a seed, whatever the thread count.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "roadlux/btf/mesostructure.hpp"
#include "roadlux/btf/sampling.hpp"
#include "roadlux/btf/water_layer.hpp"

namespace roadlux::btf {

struct SynthOptions {
  int size = 64;  // texels per side
  std::vector<Direction> lights, views;
  int spp = 4;       // jittered samples per texel and view
  int bounces = 0;   // interreflection bounces after the first surface hit
  uint64_t seed = 1;
  // Called after each finished row, from the calling thread: rows done, rows in all, seconds.
  std::function<void(int, int, double)> progress;
  // When set and the material has a water surface: the light the acquisition source sends by
  // reflection at the water surface is left out of the BTF, and the water visibility W(x, wo)
  // that the analytic layer needs goes here instead (water_layer.hpp). The same paths are
  // traced with the same random numbers either way, so BTF + layer equals the full BTF.
  WaterLayer* water = nullptr;
};

struct SynthStats {
  uint64_t primary_rays = 0, shadow_rays = 0, bounce_rays = 0;
  double seconds = 0;
  uint64_t rays() const { return primary_rays + shadow_rays + bounce_rays; }
};

// Receives finished texels in row-major order: `count` texels of lights*views*3 floats.
using TexelSink = std::function<Result<void>(const float* values, size_t count)>;

Result<SynthStats> synthesize(const Mesostructure& m, const SynthOptions& options, const TexelSink& sink);

// Embree's own throughput on the same scene, for comparison: `rays` random closest-hit
// queries from above the tile (rtcIntersect1, both cores), rays per second.
// With occlusion = true: any-hit (shadow) queries towards random upper-hemisphere directions
// from points on the surface, the kind most of synth's rays are.
double embree_baseline_rays_per_second(const Mesostructure& m, uint64_t rays, uint64_t seed = 1, bool occlusion = false);

// Unpolarised Fresnel reflectance of a dielectric interface, cos_i measured on the incident side,
// eta = n_transmitted / n_incident. 1 beyond the critical angle.
double fresnel_dielectric(double cos_i, double eta);

}  // namespace roadlux::btf
