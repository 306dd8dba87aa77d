#pragma once
// The .btf file: a BTF B(x, wi, wo) = Lo(x, wo) / E_perp(wi) in sr^-1, per linear Rec.709
// channel, texel-major (each texel's ABRDF contiguous: [light][view][rgb]), in chunks of whole
// texels, each with a CRC-32 and optionally zstd-compressed. Layout in docs/formats.md.
//
// Written to "<name>.tmp<pid>" and renamed, so a crash never leaves half a file under the final
// name. Read as a stream of chunks: a 256x256x81x81 BTF never has to sit whole in memory.

#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/error.hpp"

#include "roadlux/btf/sampling.hpp"
#include "roadlux/btf/water_layer.hpp"

namespace roadlux::btf {

enum class ValueType { kHalf, kFloat };

// What a reader accepts, checked before allocating (a crafted 1.4 KB file once made a reader
// zero-fill 4.2 GB): dimensions, direction lists, values a texel, one chunk's raw bytes, and
// what read_btf holds in memory at once.
inline constexpr int64_t kMaxBtfDimension = 65536;
inline constexpr size_t kMaxBtfDirections = 4096;
inline constexpr size_t kMaxBtfValuesPerTexel = size_t(1) << 22;  // 1.4 M direction pairs x 3
inline constexpr uint64_t kMaxBtfChunkBytes = uint64_t(1) << 30;
inline constexpr uint64_t kMaxBtfInMemoryBytes = uint64_t(16) << 30;
inline constexpr uint64_t kMaxWaterLayerBytes = uint64_t(1) << 30;  // texels x views x 4

struct BtfHeader {
  int width = 0, height = 0;
  std::vector<Direction> lights, views;
  ValueType value_type = ValueType::kHalf;
  bool tileable = false;
  std::string sampling_name = "custom";  // "ubo2003", "ubo2014", "regular-…"
  std::string provenance_json = "{}";    // free JSON object: how the data was made
  int texels_per_chunk = 256;
  bool zstd = true;
  int zstd_level = 3;

  size_t values_per_texel() const { return lights.size() * views.size() * 3; }
  size_t texel_count() const { return static_cast<size_t>(width) * height; }
  // Index of (light, view, channel) within a texel's values.
  size_t index(size_t light, size_t view, int channel) const { return (light * views.size() + view) * 3 + channel; }
};

// Streaming writer: texels in order, y then x (row-major), values_per_texel() floats each.
class BtfWriter {
 public:
  // Errors name the file and what is wrong.
  static Result<std::unique_ptr<BtfWriter>> create(const std::string& path, const BtfHeader& header);
  ~BtfWriter();  // without finish(): the temporary file is removed, the target is untouched
  // Rejects non-finite or negative values, and values beyond half range in a half file.
  Result<void> write_texels(const float* values, size_t texel_count);
  // The water layer (water_layer.hpp), written after the texels; its size must match the header.
  Result<void> set_water_layer(const WaterLayer& water);
  Result<void> finish();  // writes the trailer, closes, renames into place
  const BtfHeader& header() const { return header_; }

 private:
  BtfWriter() = default;
  Result<void> flush_chunk();
  std::string path_, tmp_;
  std::unique_ptr<support::AtomicFile> out_;  // owns tmp_ until finish() renames it
  BtfHeader header_;
  std::FILE* file_ = nullptr;
  std::vector<float> pending_;
  size_t texels_written_ = 0;
  uint32_t chunks_ = 0;
  WaterLayer water_;
  bool finished_ = false;
};

// Streaming reader.
class BtfReader {
 public:
  static Result<std::unique_ptr<BtfReader>> open(const std::string& path);
  ~BtfReader();
  const BtfHeader& header() const { return header_; }
  size_t chunk_count() const { return chunk_offsets_.size(); }
  // Reads chunk i into `values` (texel_count * values_per_texel floats); returns its first texel.
  Result<void> read_chunk(size_t i, std::vector<float>* values, size_t* first_texel, size_t* texel_count);
  uint64_t file_bytes() const { return file_bytes_; }
  uint64_t stored_payload_bytes() const { return payload_bytes_; }
  // The water layer, when the file has one (read and checked at open: it is small).
  const WaterLayer* water_layer() const { return water_.empty() ? nullptr : &water_; }

 private:
  BtfReader() = default;
  bool read_water_block(long pos, std::string* error);
  WaterLayer water_;
  std::string path_;
  BtfHeader header_;
  std::FILE* file_ = nullptr;
  std::vector<uint64_t> chunk_offsets_;
  uint64_t file_bytes_ = 0, payload_bytes_ = 0;
};

// Convenience for small BTFs and tests: the whole payload in memory.
struct Btf {
  BtfHeader header;
  std::vector<float> values;  // texel-major
  WaterLayer water;           // empty without one
  float at(size_t texel, size_t light, size_t view, int channel) const {
    return values[texel * header.values_per_texel() + header.index(light, view, channel)];
  }
};
Result<Btf> read_btf(const std::string& path);
Result<void> write_btf(const std::string& path, const Btf& btf);

uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

}  // namespace roadlux::btf
