// libFuzzer: the .btf streaming reader. The first byte chooses the mode: odd = fix the
// checksums (header CRC, the CRC of every raw chunk, the water layer's) before reading, so that mutations
// get past them to the structure behind; even = the bytes as they are.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fuzz_file.hpp"
#include "roadlux/btf/btf_file.hpp"

namespace {

uint32_t get32(const std::vector<uint8_t>& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
void put32(std::vector<uint8_t>& b, size_t at, uint32_t v) { std::memcpy(b.data() + at, &v, 4); }

// The layout of docs/formats.md: magic 8, version 4, header length 4, header, header CRC 4,
// then chunks of a 32-byte header (tag, codec, u64 first texel, count, stored, raw, crc).
void fix_crcs(std::vector<uint8_t>& b) {
  if (b.size() < 16) return;
  const uint64_t n = get32(b, 12);
  if (16 + n + 4 > b.size()) return;
  put32(b, 16 + n, roadlux::btf::crc32(b.data() + 16, n));
  size_t at = 16 + n + 4;
  while (at + 32 <= b.size() && get32(b, at) == 0x4B4E4843u) {
    const uint32_t codec = get32(b, at + 4), stored = get32(b, at + 20);
    if (at + 32 + uint64_t(stored) > b.size()) return;
    if (codec == 0) put32(b, at + 28, roadlux::btf::crc32(b.data() + at + 32, stored));
    at += 32 + stored;
  }
  // The water layer: tag, JSON length, JSON, its CRC, codec, u64 raw, u64 stored, CRC, data.
  if (at + 8 > b.size() || get32(b, at) != 0x52594C57u) return;
  const uint64_t len = get32(b, at + 4);
  if (at + 8 + len + 28 > b.size()) return;
  put32(b, at + 8 + len, roadlux::btf::crc32(b.data() + at + 8, len));
  const size_t block = at + 8 + len + 4;
  uint64_t stored = 0;
  std::memcpy(&stored, b.data() + block + 12, 8);
  // stored is the fuzzer's u64: compared before it is added, so the sum cannot wrap.
  if (get32(b, block) == 0 && stored <= b.size() - (block + 24))
    put32(b, block + 20, roadlux::btf::crc32(b.data() + block + 24, stored));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static roadlux::fuzz::MemFile file;
  if (size < 1) return 0;
  std::vector<uint8_t> bytes(data + 1, data + size);
  if (data[0] & 1) fix_crcs(bytes);
  auto r = roadlux::btf::BtfReader::open(file.set(bytes.data(), bytes.size()));
  if (!r) return 0;
  const auto& h = (*r)->header();
  std::vector<float> values;
  for (size_t i = 0; i < (*r)->chunk_count(); ++i) {
    // A legitimate chunk may inflate to 1 GiB (the format's limit); the fuzzer skips those
    // rather than spend seconds on them.
    if (uint64_t(h.texels_per_chunk) * h.values_per_texel() * 4 > (64u << 20)) break;
    size_t first = 0, count = 0;
    if (!(*r)->read_chunk(i, &values, &first, &count)) break;
  }
  return 0;
}
