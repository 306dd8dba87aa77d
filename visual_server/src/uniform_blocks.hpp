#pragma once
// C++ mirrors of the uniform blocks described in uniform_blocks.def.

#include <string>

#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/visual_server/btf_surface.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"

namespace roadlux::visual_server::std140 {

struct vec4 {
  float v[4];
};
struct mat4 {
  float m[16];
};

// Counts shared with the shaders (their GLSL #defines come from kShaderCounts).
#define ROADLUX_MATERIAL_COUNT (::roadlux::scenarios::kMaterialCount)
#define ROADLUX_MAX_LAMPS (static_cast<int>(::roadlux::visual_server::kMaxLitLamps))
#define ROADLUX_MAX_GLARE (static_cast<int>(::roadlux::visual_server::kMaxGlareSources))
#define ROADLUX_BTF_MAX_SAMPLES (::roadlux::visual_server::kMaxBtfSamples)

#define ROADLUX_BLOCK_BEGIN(cpp, glsl, binding_index) \
  struct cpp {                                         \
    static constexpr unsigned kBinding = binding_index;
#define ROADLUX_MEMBER(type, name, doc) type name;
#define ROADLUX_ARRAY(type, name, count, doc) type name[count];
#define ROADLUX_BLOCK_END() \
  }                         \
  ;
#include "uniform_blocks.def"
#undef ROADLUX_BLOCK_BEGIN
#undef ROADLUX_MEMBER
#undef ROADLUX_ARRAY
#undef ROADLUX_BLOCK_END

static_assert(sizeof(vec4) == 16 && sizeof(mat4) == 64, "std140 vec4/mat4");
static_assert(sizeof(FrameBlock) % 16 == 0 && sizeof(DrawBlock) == 32 && sizeof(PhongBlock) % 16 == 0 &&
              sizeof(LampBlock) % 16 == 0 && sizeof(GlareBlock) % 16 == 0 && sizeof(BtfBlock) % 16 == 0);

// The GLSL declarations of every block plus the #defines of the counts.
const std::string& glsl_declarations();

}  // namespace roadlux::visual_server::std140
