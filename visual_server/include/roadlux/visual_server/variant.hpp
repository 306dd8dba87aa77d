#pragma once
// Shader variants (after Filament's variant bits): a small bit set says what a frame needs
// compiled in. One table maps each bit to its name and its #define; a filter drops
// combinations that cannot be used; masks say which bits reach which shader stage, so a
// vertex shader is compiled once for every fragment variant that shares it.

#include <cstdint>
#include <string>
#include <vector>

namespace roadlux::visual_server {

enum VariantBit : uint32_t {
  kSkyAmbient = 1u << 0,        // diffuse sky light on surfaces
  kFog = 1u << 1,               // Koschmieder extinction and airlight (fog.glsl, in road and sky)
  kHeadlamps = 1u << 2,         // projected headlamp beams
  kHeadlampAirlight = 1u << 3,  // headlamp light scattered in fog (needs kFog and kHeadlamps)
  kBtf = 1u << 4,               // BTF road material instead of the Phong baseline
  kBtfWet = 1u << 5,            // the wet BTF and its water layer (needs kBtf)
  kBtfBlend = 1u << 6,          // dry and wet blended by the water film (needs kBtfWet)
  kGlare = 1u << 7,             // CIE 146 veil from visible light sources
  // How the dry BTF set is read, where it is not cmf (measurement paths: bench btf-render):
  kBtfPca = 1u << 8,  // PCA over the whole BTF (needs kBtf)
  kBtfRaw = 1u << 9,  // the uncompressed BTF (needs kBtf; not with kBtfPca)
  // A BTF surface drawn as Phong with its albedo map (btf_albedo_map), trilinear: the textured
  // baseline the BTF's frame time is measured against (bench btf-render). Not with kBtf.
  kPhongTextured = 1u << 10,
  // The PCA dry set drawn factored (needs kBtfPca): L = sum_c a_c(x) Gamma_c, the texel's
  // coefficients sampled by the hardware, the angular factors Gamma_c (texel-independent)
  // formed at a reduced resolution by a pass of their own (btf_factor.frag).
  kBtfFactored = 1u << 11,
  // The PCA wet set drawn factored as the dry one is (needs kBtfWet; a PCA wet set has no other
  // path): its water layer's view terms formed in its factors' pass, the lobes per pixel.
  kBtfWetFactored = 1u << 12,
};

struct Variant {
  uint32_t bits = 0;
  bool has(VariantBit b) const { return (bits & b) != 0; }
  bool operator==(const Variant&) const = default;
  auto operator<=>(const Variant&) const = default;
};

struct VariantBitInfo {
  VariantBit bit;
  const char* name;    // as reported by stats: "SKY_AMBIENT"
  const char* define;  // as seen by the shaders: "ROADLUX_SKY_AMBIENT"
};
// Every bit, in bit order: the one table from bits to names and #defines.
const std::vector<VariantBitInfo>& variant_bits();

// Drops bits whose prerequisites are missing (airlight without fog or lamps, wet or blend
// without a BTF, pca and raw together: raw is dropped): what is left can always be compiled and means what it says.
Variant filter_variant(Variant v);
bool is_valid_variant(Variant v);

// "#define ROADLUX_FOG 1\n..." for the bits of `v`.
std::string variant_defines(Variant v);
// Bit names, in bit order.
std::vector<std::string> variant_names(Variant v);

}  // namespace roadlux::visual_server
