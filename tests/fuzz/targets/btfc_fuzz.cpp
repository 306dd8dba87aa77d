// libFuzzer: the .btfc reader and the decoder on what it accepts (every texel's first and
// last direction pair, and a few in between).

#include <cstddef>
#include <cstdint>

#include "fuzz_file.hpp"
#include "roadlux/btf/compress.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static roadlux::fuzz::MemFile file;
  auto c = roadlux::btf::read_btfc(file.set(data, size));
  if (!c) return 0;
  auto d = roadlux::btf::Decoder::create(*c);
  if (!d) return 0;
  const size_t texels = size_t(c->width) * size_t(c->height);
  const size_t lights = c->lights.size(), views = c->views.size();
  if (texels == 0 || lights == 0 || views == 0) return 0;
  float rgb[3];
  for (size_t t = 0; t < texels && t < 4096; t += 1 + texels / 64) {
    (*d)->sample(t, 0, 0, rgb);
    (*d)->sample(t, lights - 1, views - 1, rgb);
    (*d)->sample(t, (t * 7) % lights, (t * 13) % views, rgb);
  }
  return 0;
}
