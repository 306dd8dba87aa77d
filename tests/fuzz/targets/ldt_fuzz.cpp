// libFuzzer: the EULUMDAT reader.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "roadlux/headlamps/photometry_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto p = roadlux::headlamps::parse_eulumdat(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.ldt");
  if (p) (void)p->intensity_at_angles(0.0, 0.0);
  return 0;
}
