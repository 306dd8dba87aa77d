#include "uniform_blocks.hpp"

#include <fmt/format.h>

#include "roadlux/headlamps/lamp_table.hpp"
#include "roadlux/visual_server/btf_surface.hpp"
#include "roadlux/visual_server/lamp_tiles.hpp"

namespace roadlux::visual_server::std140 {

namespace {

struct ShaderCount {
  const char* name;
  int value;
};
// Every count macro used by uniform_blocks.def, with its value, for the shaders.
const ShaderCount kShaderCounts[] = {{"ROADLUX_MATERIAL_COUNT", ROADLUX_MATERIAL_COUNT},
                                     {"ROADLUX_GROUND_MATERIAL", scenarios::kGround},
                                     {"ROADLUX_ASPHALT_MATERIAL", scenarios::kAsphalt},
                                     {"ROADLUX_MAX_LAMPS", ROADLUX_MAX_LAMPS},
                                     {"ROADLUX_LAMP_TILE_PX", kLampTilePx},
                                     {"ROADLUX_MAX_GLARE", ROADLUX_MAX_GLARE},
                                     {"ROADLUX_BTF_LOOKUP_SIDE", kDirectionLookupSide},
                                     {"ROADLUX_BTF_MAX_SAMPLES", ROADLUX_BTF_MAX_SAMPLES}};

// The intensity tables' grids (headlamps/lamp_table.hpp) for lamps.glsl: first node and
// node count per axis, and the reciprocal of the step.
std::string grid_defines(const char* prefix, const headlamps::AngularGrid& g) {
  return fmt::format(
      "#define {0}_H0 {1:.9g}\n#define {0}_V0 {2:.9g}\n#define {0}_H1 {3:.9g}\n#define {0}_V1 {4:.9g}\n"
      "#define {0}_INV_STEP vec2({5:.9g}, {6:.9g})\n#define {0}_NODES ivec2({7}, {8})\n",
      prefix, g.h0_deg, g.v0_deg, g.h1_deg(), g.v1_deg(), 1.0 / g.step_h_deg, 1.0 / g.step_v_deg, g.nh, g.nv);
}

std::string build() {
  std::string s;
  for (const auto& c : kShaderCounts) s += fmt::format("#define {} {}\n", c.name, c.value);
  s += fmt::format("#define ROADLUX_LAMP_EXIT_RADIUS_M {:.9g}\n", kLampExitRadiusM);
  s += grid_defines("ROADLUX_LAMP_CORE", headlamps::kLampTableCore);
  s += grid_defines("ROADLUX_LAMP_PERIPHERY", headlamps::kLampTablePeriphery);
#define ROADLUX_BLOCK_BEGIN(cpp, glsl, binding_index) \
  s += "layout(std140, binding = " #binding_index ") uniform " #glsl " {\n";
#define ROADLUX_MEMBER(type, name, doc) s += "  " #type " " #name ";  // " doc "\n";
#define ROADLUX_ARRAY(type, name, count, doc) s += "  " #type " " #name "[" #count "];  // " doc "\n";
#define ROADLUX_BLOCK_END() s += "};\n";
#include "uniform_blocks.def"
#undef ROADLUX_BLOCK_BEGIN
#undef ROADLUX_MEMBER
#undef ROADLUX_ARRAY
#undef ROADLUX_BLOCK_END
  return s;
}

}  // namespace

const std::string& glsl_declarations() {
  static const std::string kText = build();
  return kText;
}

}  // namespace roadlux::visual_server::std140
