// The .btf file: round trips, streaming, and every way a file can be broken.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/half.hpp"

using namespace roadlux::btf;
namespace fs = std::filesystem;

namespace {
fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("roadlux-btf-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

Btf sample(ValueType type, bool zstd) {
  Btf b;
  b.header.width = 7;
  b.header.height = 5;
  b.header.lights = regular_directions(3, 4, 60);
  b.header.views = regular_directions(2, 3, 45);
  b.header.value_type = type;
  b.header.zstd = zstd;
  b.header.texels_per_chunk = 4;  // several chunks, the last one partial
  b.header.provenance_json = R"({"test": true})";
  b.values.resize(b.header.texel_count() * b.header.values_per_texel());
  for (size_t i = 0; i < b.values.size(); ++i) b.values[i] = static_cast<float>(0.001 * (i % 997) + (i % 3) * 0.25);
  return b;
}

void corrupt(const fs::path& p, long offset_from_end, char value) {
  std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(static_cast<std::streamoff>(fs::file_size(p)) - offset_from_end);
  f.put(value);
}
}  // namespace

TEST(HalfTest, EveryFiniteHalfRoundTripsAndRoundingIsToNearestEven) {
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const float f = half_to_float(static_cast<uint16_t>(h));
    if (!std::isfinite(f)) continue;
    EXPECT_EQ(float_to_half(f), h == 0x8000 ? 0x8000 : h) << h;
  }
  EXPECT_EQ(half_to_float(float_to_half(1.0f + 1.0f / 4096)), 1.0f);  // halfway between 1 and 1+2^-10: even
  EXPECT_EQ(half_to_float(float_to_half(65504.0f)), 65504.0f);
  EXPECT_TRUE(std::isinf(half_to_float(float_to_half(70000.0f))));
  EXPECT_EQ(half_to_float(float_to_half(1e-8f)), 0.0f);
}

TEST(BtfFileTest, RoundTripsHalfAndFloatWithAndWithoutZstd) {
  for (auto type : {ValueType::kHalf, ValueType::kFloat})
    for (bool z : {false, true}) {
      const Btf in = sample(type, z);
      const fs::path p = tmp("rt.btf");
      const auto written = write_btf(p.string(), in);
      ASSERT_TRUE(written) << written.message();
      auto out = read_btf(p.string());
      ASSERT_TRUE(out) << out.message();
      EXPECT_EQ(out->header.width, 7);
      EXPECT_EQ(out->header.lights.size(), in.header.lights.size());
      EXPECT_EQ(out->header.views[2].phi_deg, in.header.views[2].phi_deg);
      EXPECT_EQ(out->header.provenance_json, R"({"test":true})");
      ASSERT_EQ(out->values.size(), in.values.size());
      for (size_t i = 0; i < in.values.size(); ++i) {
        // Half keeps 11 significant bits: relative error at most 2^-11.
        const float tol = type == ValueType::kHalf ? std::abs(in.values[i]) * (1.0f / 2048) + 1e-7f : 0.0f;
        ASSERT_NEAR(out->values[i], in.values[i], tol) << i;
      }
      auto r = BtfReader::open(p.string());
      ASSERT_TRUE(r) << r.message();
      EXPECT_EQ((*r)->chunk_count(), 9u);  // 35 texels in chunks of 4
    }
}

TEST(BtfFileTest, BrokenFilesAreNamedAndExplained) {
  const Btf in = sample(ValueType::kHalf, true);
  const fs::path p = tmp("broken.btf");
  // The error of reading p, which must fail.
  auto read_error = [&] {
    auto r = read_btf(p.string());
    EXPECT_FALSE(r);
    return r.message();
  };
  ASSERT_TRUE(write_btf(p.string(), in));
  const auto size = fs::file_size(p);
  // Truncated.
  fs::resize_file(p, size - 40);
  std::string e = read_error();
  EXPECT_NE(e.find(p.string()), std::string::npos);
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  // A flipped byte inside a chunk's payload.
  ASSERT_TRUE(write_btf(p.string(), sample(ValueType::kHalf, false)));
  corrupt(p, 60, 0x5A);
  e = read_error();
  EXPECT_NE(e.find("checksum"), std::string::npos) << e;
  // Wrong version.
  ASSERT_TRUE(write_btf(p.string(), in));
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(8);
    const uint32_t v = 7;
    f.write(reinterpret_cast<const char*>(&v), 4);
  }
  e = read_error();
  EXPECT_NE(e.find("format version 7"), std::string::npos) << e;
  // Not a BTF at all.
  std::ofstream(p) << "hello";
  EXPECT_NE(read_error().find("not a roadlux .btf"), std::string::npos);
}

TEST(BtfFileTest, NonFiniteNegativeAndOutOfRangeValuesNeverEnterAFile) {
  const fs::path p = tmp("nan.btf");
  fs::remove(p);
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), -1.0f, 1e6f}) {
    Btf b = sample(ValueType::kHalf, true);
    b.values[b.header.values_per_texel() * 9 + 5] = bad;  // texel 9 = (x 2, y 1)
    const auto w = write_btf(p.string(), b);
    EXPECT_FALSE(w);
    EXPECT_NE(w.message().find("texel 9 (x 2, y 1)"), std::string::npos) << w.message();
    EXPECT_FALSE(fs::exists(p)) << "a failed write must not leave the target";
  }
  // Nothing left behind under a temporary name either.
  for (const auto& f : fs::directory_iterator(p.parent_path()))
    EXPECT_EQ(f.path().filename().string().find("nan.btf.tmp"), std::string::npos) << f.path();
}

namespace {

// A .btf from parts, with a valid header checksum, so that the reader gets past it: the
// header JSON, then one chunk header (and no payload) as given.
void write_crafted(const fs::path& p, const std::string& header, uint32_t texel_count, uint32_t raw_bytes, uint32_t stored_bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write("RLXBTF\r\n", 8);
  const uint32_t version = 1, len = static_cast<uint32_t>(header.size()), crc = crc32(header.data(), header.size());
  f.write(reinterpret_cast<const char*>(&version), 4);
  f.write(reinterpret_cast<const char*>(&len), 4);
  f.write(header.data(), static_cast<std::streamsize>(header.size()));
  f.write(reinterpret_cast<const char*>(&crc), 4);
  struct {
    uint32_t tag = 0x4B4E4843, codec = 1;
    uint64_t first = 0;
    uint32_t texels, stored, raw, crc = 0;
  } ch{.texels = texel_count, .stored = stored_bytes, .raw = raw_bytes};
  f.write(reinterpret_cast<const char*>(&ch), sizeof ch);
  const std::string payload(stored_bytes, 'x');
  f.write(payload.data(), static_cast<std::streamsize>(payload.size()));
}

std::string directions(int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += std::string(i ? "," : "") + "[0.1,0.2]";
  return s + "]";
}

}  // namespace

TEST(BtfFileTest, CraftedSizesAreRefusedBeforeAnythingIsAllocated) {
  const fs::path p = tmp("crafted.btf");
  auto error_of = [&] {
    auto r = BtfReader::open(p.string());
    EXPECT_FALSE(r);
    return r ? std::string() : r.message();
  };
  // A width of 1e10 (a float-to-int conversion, undefined behaviour, before).
  write_crafted(p, R"({"width": 1e10, "height": 4, "value_type": "half", "lights": [[0,0]], "views": [[0,0]]})", 1, 6, 0);
  EXPECT_NE(error_of().find("width must be a whole number"), std::string::npos);
  // More directions than any sampling.
  write_crafted(p, R"({"width": 4, "height": 4, "value_type": "half", "lights": )" + directions(5000) + R"(, "views": [[0,0]]})", 1, 6, 0);
  EXPECT_NE(error_of().find("at most 4096 directions"), std::string::npos);
  // The 1.4 KB file of the reliability issue: a chunk claiming 109 000 texels of 81 x 81 pairs
  // with raw bytes consistent with it, 4.29 GB (zero-filled by read_chunk before zstd failed).
  const std::string ubo = R"({"width": 512, "height": 512, "value_type": "half", "compression": "zstd", "lights": )" +
                          directions(81) + R"(, "views": )" + directions(81) + "}";
  write_crafted(p, ubo, 109000, 109000u * 81 * 81 * 3 * 2, 16);
  EXPECT_NE(error_of().find("more than the header allows"), std::string::npos) << error_of();
  // A chunk of more texels than the header's chunk size.
  write_crafted(p, ubo, 257, 257u * 81 * 81 * 3 * 2, 16);
  EXPECT_NE(error_of().find("more than the header allows"), std::string::npos);
}
