#include "roadlux/visual_server/variant.hpp"

namespace roadlux::visual_server {

const std::vector<VariantBitInfo>& variant_bits() {
  static const std::vector<VariantBitInfo> kBits = {
      {kSkyAmbient, "SKY_AMBIENT", "ROADLUX_SKY_AMBIENT"},
      {kFog, "FOG", "ROADLUX_FOG"},
      {kHeadlamps, "HEADLAMPS", "ROADLUX_HEADLAMPS"},
      {kHeadlampAirlight, "HEADLAMP_AIRLIGHT", "ROADLUX_HEADLAMP_AIRLIGHT"},
      {kBtf, "BTF", "ROADLUX_BTF"},
      {kBtfWet, "BTF_WET", "ROADLUX_BTF_WET"},
      {kBtfBlend, "BTF_BLEND", "ROADLUX_BTF_BLEND"},
      {kGlare, "GLARE", "ROADLUX_GLARE"},
      {kBtfPca, "BTF_PCA", "ROADLUX_BTF_PCA"},
      {kBtfRaw, "BTF_RAW", "ROADLUX_BTF_RAW"},
      {kPhongTextured, "PHONG_TEXTURED", "ROADLUX_PHONG_TEXTURED"},
      {kBtfFactored, "BTF_FACTORED", "ROADLUX_BTF_FACTORED"},
      {kBtfWetFactored, "BTF_WET_FACTORED", "ROADLUX_BTF_WET_FACTORED"},
  };
  return kBits;
}

Variant filter_variant(Variant v) {
  if (!v.has(kFog) || !v.has(kHeadlamps)) v.bits &= ~uint32_t(kHeadlampAirlight);
  if (!v.has(kBtf)) v.bits &= ~uint32_t(kBtfWet | kBtfBlend | kBtfPca | kBtfRaw | kBtfFactored);
  if (v.has(kBtfPca)) v.bits &= ~uint32_t(kBtfRaw);
  if (!v.has(kBtfPca)) v.bits &= ~uint32_t(kBtfFactored);
  if (v.has(kBtf)) v.bits &= ~uint32_t(kPhongTextured);
  if (!v.has(kBtfWet)) v.bits &= ~uint32_t(kBtfBlend | kBtfWetFactored);
  uint32_t known = 0;
  for (const auto& b : variant_bits()) known |= b.bit;
  v.bits &= known;
  return v;
}

bool is_valid_variant(Variant v) { return filter_variant(v) == v; }

std::string variant_defines(Variant v) {
  std::string d;
  for (const auto& b : variant_bits())
    if (v.has(b.bit)) d += std::string("#define ") + b.define + " 1\n";
  return d;
}

std::vector<std::string> variant_names(Variant v) {
  std::vector<std::string> n;
  for (const auto& b : variant_bits())
    if (v.has(b.bit)) n.emplace_back(b.name);
  return n;
}

}  // namespace roadlux::visual_server
