#include "uniform_blocks.hpp"

#include <fmt/format.h>

namespace roadlux::visual_server::std140 {

namespace {

struct ShaderCount {
  const char* name;
  int value;
};
// Every count macro used by uniform_blocks.def, with its value, for the shaders.
const ShaderCount kShaderCounts[] = {{"ROADLUX_MATERIAL_COUNT", ROADLUX_MATERIAL_COUNT},
                                     {"ROADLUX_GROUND_MATERIAL", scenarios::kGround},
                                     {"ROADLUX_ASPHALT_MATERIAL", scenarios::kAsphalt}};

std::string build() {
  std::string s;
  for (const auto& c : kShaderCounts) s += fmt::format("#define {} {}\n", c.name, c.value);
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
