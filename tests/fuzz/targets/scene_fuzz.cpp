// libFuzzer: a scene file's JSON, and the road mesh of what is accepted (its vertex estimate
// bounds the work; the fuzzer skips meshes above 200 000 vertices to keep its pace).

#include <cstddef>
#include <cstdint>
#include <string>

#include "roadlux/scenarios/road_scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto s = roadlux::scenarios::parse_scene(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  if (!s) return 0;
  if (roadlux::scenarios::estimated_road_vertices(*s) > 200000) return 0;
  const auto mesh = roadlux::scenarios::build_road_mesh(*s);
  (void)mesh;
  (void)roadlux::scenarios::centerline_at(*s, 0.5 * s->road_length_m());
  return 0;
}
