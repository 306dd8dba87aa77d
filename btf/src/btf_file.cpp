#include "roadlux/support/read_file.hpp"
#include "roadlux/btf/btf_file.hpp"

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>
#include <zstd.h>

#include "roadlux/btf/half.hpp"

namespace roadlux::btf {
namespace {

constexpr char kMagic[8] = {'R', 'L', 'X', 'B', 'T', 'F', '\r', '\n'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kChunkTag = 0x4B4E4843;  // "CHNK"
constexpr uint32_t kEndTag = 0x444E4554;    // "TEND"
constexpr uint32_t kWaterTag = 0x52594C57;  // "WLYR"
constexpr uint32_t kMaxWaterJsonBytes = 1u << 20;
constexpr uint32_t kMaxHeaderBytes = 64u << 20;

struct ChunkHeader {
  uint32_t tag;
  uint32_t codec;  // 0 raw, 1 zstd
  uint64_t first_texel;
  uint32_t texel_count;
  uint32_t stored_bytes;
  uint32_t raw_bytes;
  uint32_t crc;  // of the raw (uncompressed) bytes
};
static_assert(sizeof(ChunkHeader) == 32);

struct Trailer {
  uint32_t tag;
  uint32_t chunk_count;
  uint64_t texel_count;
};

template <class T>
bool put(std::FILE* f, const T& v) {
  return std::fwrite(&v, sizeof v, 1, f) == 1;
}
template <class T>
bool get(std::FILE* f, T* v) {
  return std::fread(v, sizeof *v, 1, f) == 1;
}

const std::array<uint32_t, 256>& crc_table() {
  static const std::array<uint32_t, 256> t = [] {
    std::array<uint32_t, 256> a{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      a[i] = c;
    }
    return a;
  }();
  return t;
}

nlohmann::json header_json(const BtfHeader& h) {
  nlohmann::json lights = nlohmann::json::array(), views = nlohmann::json::array();
  for (const auto& d : h.lights) lights.push_back({d.theta_deg, d.phi_deg});
  for (const auto& d : h.views) views.push_back({d.theta_deg, d.phi_deg});
  return {{"format", "roadlux-btf"},
          {"width", h.width},
          {"height", h.height},
          {"channels", 3},
          {"color_space", "linear-rec709"},
          {"value", "B(x, wi, wo) = Lo(x, wo) / E_perp(wi), sr^-1, per channel"},
          {"value_type", h.value_type == ValueType::kHalf ? "half" : "float"},
          {"layout", "texel-major: [y][x][light][view][channel], little-endian"},
          {"directions", "[theta_deg, phi_deg] in the surface frame (t, b, n), phi from t towards b"},
          {"sampling", h.sampling_name},
          {"lights", lights},
          {"views", views},
          {"tileable", h.tileable},
          {"texels_per_chunk", h.texels_per_chunk},
          {"compression", h.zstd ? "zstd" : "none"},
          {"provenance", nlohmann::json::parse(h.provenance_json.empty() ? "{}" : h.provenance_json)}};
}

}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t crc) {
  const auto& t = crc_table();
  crc = ~crc;
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) crc = t[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

// ---------------------------------------------------------------------------------------------
Result<std::unique_ptr<BtfWriter>> BtfWriter::create(const std::string& path, const BtfHeader& header) {
  if (header.width <= 0 || header.height <= 0 || header.lights.empty() || header.views.empty()) {
    return make_error(path + ": a BTF needs a positive size and at least one light and one view direction");
  }
  // Nothing the reader would refuse (btf_file.hpp's limits).
  if (header.width > kMaxBtfDimension || header.height > kMaxBtfDimension || header.lights.size() > kMaxBtfDirections ||
      header.views.size() > kMaxBtfDirections || header.values_per_texel() > kMaxBtfValuesPerTexel ||
      header.texels_per_chunk <= 0 || header.texels_per_chunk > (1 << 30) ||
      static_cast<uint64_t>(header.texels_per_chunk) * header.values_per_texel() * 4 > kMaxBtfChunkBytes) {
    return make_error(fmt::format("{}: {}x{} texels, {} lights x {} views, {} texels a chunk: beyond what a .btf holds "
                                  "(sides up to {}, up to {} directions each, chunks up to 1 GiB)",
                                  path, header.width, header.height, header.lights.size(), header.views.size(),
                                  header.texels_per_chunk, kMaxBtfDimension, kMaxBtfDirections));
  }
  std::unique_ptr<BtfWriter> w(new BtfWriter());
  w->path_ = path;
  w->out_ = std::make_unique<support::AtomicFile>(path);
  w->tmp_ = w->out_->temp_path().string();
  w->header_ = header;
  if (w->header_.texels_per_chunk <= 0) w->header_.texels_per_chunk = 256;
  w->file_ = std::fopen(w->tmp_.c_str(), "wb");
  if (!w->file_) {
    return make_error(fmt::format("{}: cannot create {}", path, w->tmp_));
  }
  std::string json;
  try {
    json = header_json(w->header_).dump();
  } catch (const nlohmann::json::exception& e) {
    return make_error(fmt::format("{}: provenance is not a JSON object: {}", path, e.what()));
  }
  const uint32_t len = static_cast<uint32_t>(json.size());
  const uint32_t crc = crc32(json.data(), json.size());
  if (std::fwrite(kMagic, 1, 8, w->file_) != 8 || !put(w->file_, kVersion) || !put(w->file_, len) ||
      std::fwrite(json.data(), 1, json.size(), w->file_) != json.size() || !put(w->file_, crc)) {
    return make_error(fmt::format("{}: cannot write the header", w->tmp_));
  }
  return w;
}

BtfWriter::~BtfWriter() {
  if (file_) std::fclose(file_);
}  // out_ removes the temporary unless finish() committed it

Result<void> BtfWriter::write_texels(const float* values, size_t texel_count) {
  const size_t n = header_.values_per_texel();
  for (size_t i = 0; i < texel_count * n; ++i) {
    const float v = values[i];
    if (!std::isfinite(v) || v < 0.0f || (header_.value_type == ValueType::kHalf && v > kHalfMax)) {
      const size_t texel = texels_written_ + pending_.size() / n + i / n, within = i % n;
      return make_error(fmt::format("{}: texel {} (x {}, y {}), light {}, view {}, channel {}: value {} cannot be stored ({})", path_,
                            texel, texel % header_.width, texel / header_.width, within / 3 / header_.views.size(),
                            within / 3 % header_.views.size(), within % 3, v,
                            !std::isfinite(v) ? "not finite" : v < 0 ? "negative" : "beyond half range; use float values"));
    }
  }
  pending_.insert(pending_.end(), values, values + texel_count * n);
  while (pending_.size() >= static_cast<size_t>(header_.texels_per_chunk) * n)
    if (auto f = flush_chunk(); !f) return f;
  return {};
}

Result<void> BtfWriter::flush_chunk() {
  const size_t n = header_.values_per_texel();
  const size_t texels = std::min(pending_.size() / n, static_cast<size_t>(header_.texels_per_chunk));
  if (texels == 0) return {};
  std::vector<unsigned char> raw;
  if (header_.value_type == ValueType::kHalf) {
    raw.resize(texels * n * 2);
    for (size_t i = 0; i < texels * n; ++i) {
      const uint16_t h = float_to_half(pending_[i]);
      std::memcpy(&raw[2 * i], &h, 2);
    }
  } else {
    raw.resize(texels * n * 4);
    std::memcpy(raw.data(), pending_.data(), raw.size());
  }
  ChunkHeader ch{kChunkTag, 0, texels_written_, static_cast<uint32_t>(texels), 0, static_cast<uint32_t>(raw.size()),
                 crc32(raw.data(), raw.size())};
  std::vector<unsigned char> stored;
  const unsigned char* out = raw.data();
  size_t out_size = raw.size();
  if (header_.zstd) {
    stored.resize(ZSTD_compressBound(raw.size()));
    const size_t z = ZSTD_compress(stored.data(), stored.size(), raw.data(), raw.size(), header_.zstd_level);
    if (ZSTD_isError(z)) {
      return make_error(fmt::format("{}: zstd: {}", path_, ZSTD_getErrorName(z)));
    }
    if (z < raw.size()) {
      ch.codec = 1;
      out = stored.data();
      out_size = z;
    }
  }
  ch.stored_bytes = static_cast<uint32_t>(out_size);
  if (!put(file_, ch) || std::fwrite(out, 1, out_size, file_) != out_size) {
    return make_error(fmt::format("{}: write failed (disk full?)", tmp_));
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(texels * n));
  texels_written_ += texels;
  ++chunks_;
  return {};
}

Result<void> BtfWriter::set_water_layer(const WaterLayer& water) {
  if (water.texels != header_.texel_count() || water.views != header_.views.size() ||
      water.visibility.size() != water.texels * water.views)
    return make_error(fmt::format("{}: a water layer of {} texels x {} views does not fit the BTF's {} x {}", path_, water.texels,
                                  water.views, header_.texel_count(), header_.views.size()));
  if (water.texels * water.views * 4 > kMaxWaterLayerBytes)
    return make_error(fmt::format("{}: the water layer would take {:.1f} GB, more than the 1 GiB a .btf holds", path_,
                                  water.texels * water.views * 4 / 1e9));
  for (size_t i = 0; i < water.visibility.size(); ++i) {
    const float v = water.visibility[i];
    if (!(v >= 0.0f && v <= 1.0f))
      return make_error(fmt::format("{}: water visibility of texel {}, view {} is {}: expected [0, 1]", path_, i / water.views,
                                    i % water.views, v));
  }
  if (!(water.params.ior >= 1.0 && water.params.ior <= 3.0) || !std::isfinite(water.params.level_m) ||
      !(water.params.source_half_angle_deg > 0 && water.params.source_half_angle_deg <= 90))
    return make_error(fmt::format("{}: water layer parameters out of range (ior {}, level {} m, source half-angle {} deg)", path_,
                                  water.params.ior, water.params.level_m, water.params.source_half_angle_deg));
  water_ = water;
  return {};
}

Result<void> BtfWriter::finish() {
  while (!pending_.empty())
    if (auto f = flush_chunk(); !f) return f;
  if (texels_written_ != header_.texel_count()) {
    return make_error(fmt::format("{}: {} texels written, the header promises {}", path_, texels_written_, header_.texel_count()));
  }
  if (!water_.empty()) {
    // The water block: tag, JSON (CRC), codec, raw and stored sizes, CRC of the raw floats, data.
    const std::string json = nlohmann::json{{"model", "water-visibility"},
                                            {"value", "W(x, wo) in [0, 1], float32, [y][x][view]"},
                                            {"texels", water_.texels},
                                            {"views", water_.views},
                                            {"ior", water_.params.ior},
                                            {"level_m", water_.params.level_m},
                                            {"source_half_angle_deg", water_.params.source_half_angle_deg}}
                                 .dump();
    const uint64_t raw_bytes = water_.visibility.size() * 4;
    std::vector<unsigned char> stored;
    size_t z = raw_bytes;
    uint32_t codec = 0;  // like the chunks: zstd unless the header says none
    if (header_.zstd) {
      stored.resize(ZSTD_compressBound(raw_bytes));
      z = ZSTD_compress(stored.data(), stored.size(), water_.visibility.data(), raw_bytes, header_.zstd_level);
      if (ZSTD_isError(z)) return make_error(fmt::format("{}: zstd: {}", path_, ZSTD_getErrorName(z)));
      codec = 1;
    } else {
      stored.resize(raw_bytes);
      std::memcpy(stored.data(), water_.visibility.data(), raw_bytes);
    }
    const uint64_t stored_bytes = z;
    if (!put(file_, kWaterTag) || !put(file_, static_cast<uint32_t>(json.size())) ||
        std::fwrite(json.data(), 1, json.size(), file_) != json.size() || !put(file_, crc32(json.data(), json.size())) ||
        !put(file_, codec) || !put(file_, raw_bytes) || !put(file_, stored_bytes) ||
        !put(file_, crc32(water_.visibility.data(), raw_bytes)) || std::fwrite(stored.data(), 1, z, file_) != z) {
      return make_error(fmt::format("{}: cannot write the water layer (disk full?)", tmp_));
    }
  }
  const Trailer t{kEndTag, chunks_, texels_written_};
  const bool written = put(file_, t) && std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!written || !closed) {
    return make_error(fmt::format("{}: cannot finish writing", tmp_));
  }
  if (auto done = out_->commit(); !done) {
    return make_error(done.message());
  }
  finished_ = true;
  return {};
}

// ---------------------------------------------------------------------------------------------
Result<std::unique_ptr<BtfReader>> BtfReader::open(const std::string& path) {
  std::unique_ptr<BtfReader> r(new BtfReader());
  r->path_ = path;
  auto opened = support::open_regular_file(path, ".btf file");
  if (!opened) return opened.error();
  r->file_ = *opened;
  std::error_code ec;
  r->file_bytes_ = std::filesystem::file_size(path, ec);
  char magic[8];
  uint32_t version = 0, len = 0;
  if (std::fread(magic, 1, 8, r->file_) != 8 || std::memcmp(magic, kMagic, 8) != 0) {
    return make_error(path + ": not a roadlux .btf file (bad magic)");
  }
  if (!get(r->file_, &version) || version != kVersion) {
    return make_error(fmt::format("{}: format version {}; this roadlux reads version {}", path, version, kVersion));
  }
  if (!get(r->file_, &len) || len > kMaxHeaderBytes || len + 24ull > r->file_bytes_) {
    return make_error(fmt::format("{}: truncated or corrupted header (length {})", path, len));
  }
  std::string json(len, '\0');
  uint32_t crc = 0;
  if (std::fread(json.data(), 1, len, r->file_) != len || !get(r->file_, &crc)) {
    return make_error(path + ": truncated header");
  }
  if (crc32(json.data(), json.size()) != crc) {
    return make_error(path + ": the header fails its checksum: the file is corrupted");
  }
  try {
    const auto j = nlohmann::json::parse(json);
    BtfHeader& h = r->header_;
    // Integers checked before conversion: a width of 1e10 must not become an int.
    auto dimension = [&](const char* key) {
      const auto& v = j.at(key);
      if (!v.is_number_integer() || v.get<int64_t>() <= 0 || v.get<int64_t>() > kMaxBtfDimension)
        throw std::runtime_error(fmt::format("{} must be a whole number in [1, {}], got {}", key, kMaxBtfDimension, v.dump()));
      return static_cast<int>(v.get<int64_t>());
    };
    h.width = dimension("width");
    h.height = dimension("height");
    h.value_type = j.at("value_type") == "half" ? ValueType::kHalf : ValueType::kFloat;
    h.tileable = j.value("tileable", false);
    h.sampling_name = j.value("sampling", "custom");
    const auto& tpc = j.value("texels_per_chunk", nlohmann::json(256));
    if (!tpc.is_number_integer() || tpc.get<int64_t>() <= 0 || tpc.get<int64_t>() > (int64_t(1) << 30))
      throw std::runtime_error(fmt::format("texels_per_chunk must be a whole number in [1, 2^30], got {}", tpc.dump()));
    h.texels_per_chunk = static_cast<int>(tpc.get<int64_t>());
    h.zstd = j.value("compression", "none") == "zstd";
    h.provenance_json = j.value("provenance", nlohmann::json::object()).dump();
    // Bounded before anything is allocated: the direction lists, then every product of sizes
    // (64-bit, each factor bounded, so none can wrap).
    if (!j.at("lights").is_array() || !j.at("views").is_array() || j.at("lights").size() > kMaxBtfDirections ||
        j.at("views").size() > kMaxBtfDirections)
      throw std::runtime_error(fmt::format("lights and views must be lists of at most {} directions", kMaxBtfDirections));
    for (const auto& d : j.at("lights")) h.lights.push_back({d.at(0), d.at(1)});
    for (const auto& d : j.at("views")) h.views.push_back({d.at(0), d.at(1)});
    if (h.lights.empty() || h.views.empty()) throw std::runtime_error("no light or no view directions");
    if (h.values_per_texel() > kMaxBtfValuesPerTexel)
      throw std::runtime_error(fmt::format("{} lights x {} views is more than {} values a texel", h.lights.size(), h.views.size(),
                                           kMaxBtfValuesPerTexel));
  } catch (const std::exception& e) {
    return make_error(fmt::format("{}: bad header: {}", path, e.what()));
  }
  // Index the chunks, checking that they tile the texels in order and fit in the file.
  uint64_t next_texel = 0;
  for (;;) {
    const long pos = std::ftell(r->file_);
    uint32_t tag = 0;
    if (!get(r->file_, &tag)) {
      return make_error(fmt::format("{}: truncated after {} of {} texels (no end marker)", path, next_texel, r->header_.texel_count()));
    }
    if (tag == kEndTag) {
      uint32_t chunks = 0;
      uint64_t texels = 0;
      if (!get(r->file_, &chunks) || !get(r->file_, &texels) || chunks != r->chunk_offsets_.size() ||
          texels != next_texel || texels != r->header_.texel_count()) {
        return make_error(fmt::format("{}: the end marker does not match the chunks ({} texels of {})", path, next_texel,
                              r->header_.texel_count()));
      }
      break;
    }
    if (tag == kWaterTag) {
      if (next_texel != r->header_.texel_count() || !r->water_.empty()) {
        return make_error(fmt::format("{}: a water layer at byte {} before the last texel or twice", path, pos));
      }
      std::string e;
      if (!r->read_water_block(pos, &e)) return make_error(fmt::format("{}: water layer at byte {}: {}", path, pos, e));
      continue;
    }
    std::fseek(r->file_, pos, SEEK_SET);
    ChunkHeader ch{};
    if (!get(r->file_, &ch) || ch.tag != kChunkTag) {
      return make_error(fmt::format("{}: chunk {} at byte {} is damaged (bad chunk header)", path, r->chunk_offsets_.size(), pos));
    }
    const uint64_t expect_raw = static_cast<uint64_t>(ch.texel_count) * r->header_.values_per_texel() *
                                (r->header_.value_type == ValueType::kHalf ? 2 : 4);
    // A chunk never holds more texels than the header's chunk size or than are left, so a
    // crafted chunk header cannot make read_chunk allocate gigabytes.
    if (ch.texel_count > static_cast<uint64_t>(r->header_.texels_per_chunk) ||
        ch.texel_count > r->header_.texel_count() - std::min<uint64_t>(next_texel, r->header_.texel_count()) ||
        expect_raw > kMaxBtfChunkBytes) {
      return make_error(fmt::format("{}: chunk {} (texels from {}) claims {} texels, more than the header allows", path,
                                    r->chunk_offsets_.size(), ch.first_texel, ch.texel_count));
    }
    if (ch.first_texel != next_texel || ch.texel_count == 0 || ch.raw_bytes != expect_raw ||
        static_cast<uint64_t>(pos) + sizeof ch + ch.stored_bytes > r->file_bytes_) {
      return make_error(fmt::format("{}: chunk {} (texels from {}) is {}", path, r->chunk_offsets_.size(), ch.first_texel,
                            static_cast<uint64_t>(pos) + sizeof ch + ch.stored_bytes > r->file_bytes_
                                ? "cut short: the file is truncated"
                                : "inconsistent with the header"));
    }
    r->chunk_offsets_.push_back(static_cast<uint64_t>(pos));
    r->payload_bytes_ += ch.stored_bytes;
    next_texel += ch.texel_count;
    std::fseek(r->file_, static_cast<long>(ch.stored_bytes), SEEK_CUR);
  }
  return r;
}

// After the tag: JSON, codec, sizes, CRC, data; each size checked before anything is allocated.
bool BtfReader::read_water_block(long pos, std::string* error) {
  uint32_t len = 0, jcrc = 0, codec = 0, crc = 0;
  uint64_t raw_bytes = 0, stored_bytes = 0;
  if (!get(file_, &len) || len > kMaxWaterJsonBytes || pos + 8ull + len > file_bytes_) {
    *error = "truncated or damaged header";
    return false;
  }
  std::string json(len, '\0');
  if (std::fread(json.data(), 1, len, file_) != len || !get(file_, &jcrc) || crc32(json.data(), len) != jcrc) {
    *error = "its header fails its checksum";
    return false;
  }
  WaterLayer w;
  try {
    const auto j = nlohmann::json::parse(json);
    auto whole = [&](const char* key, uint64_t expect) {
      const auto& v = j.at(key);
      if (!v.is_number_unsigned() || v.get<uint64_t>() != expect)
        throw std::runtime_error(fmt::format("{} is {}, the BTF has {}", key, v.dump(), expect));
      return static_cast<size_t>(expect);
    };
    w.texels = whole("texels", header_.texel_count());
    w.views = whole("views", header_.views.size());
    w.params = water_params_from_json(j);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  const uint64_t expect = static_cast<uint64_t>(w.texels) * w.views * 4;  // both bounded: no wrap
  if (!get(file_, &codec) || !get(file_, &raw_bytes) || !get(file_, &stored_bytes) || !get(file_, &crc) || raw_bytes != expect ||
      expect > kMaxWaterLayerBytes || stored_bytes > file_bytes_ || static_cast<uint64_t>(std::ftell(file_)) + stored_bytes > file_bytes_) {
    *error = fmt::format("sizes inconsistent with the BTF or the file (raw {} bytes, expected {}; stored {})", raw_bytes, expect,
                         stored_bytes);
    return false;
  }
  std::vector<unsigned char> stored(stored_bytes);
  if (std::fread(stored.data(), 1, stored.size(), file_) != stored.size()) {
    *error = "cut short";
    return false;
  }
  w.visibility.resize(w.texels * w.views);
  if (codec == 1) {
    const size_t z = ZSTD_decompress(w.visibility.data(), raw_bytes, stored.data(), stored.size());
    if (ZSTD_isError(z) || z != raw_bytes) {
      *error = "does not decompress: the file is corrupted";
      return false;
    }
  } else if (codec == 0 && stored_bytes == raw_bytes) {
    std::memcpy(w.visibility.data(), stored.data(), raw_bytes);
  } else {
    *error = fmt::format("unknown codec {}", codec);
    return false;
  }
  if (crc32(w.visibility.data(), raw_bytes) != crc) {
    *error = "fails its checksum: the file is corrupted";
    return false;
  }
  for (size_t i = 0; i < w.visibility.size(); ++i)
    if (!(w.visibility[i] >= 0.0f && w.visibility[i] <= 1.0f)) {
      *error = fmt::format("texel {}, view {}: visibility {} is outside [0, 1]", i / w.views, i % w.views, w.visibility[i]);
      return false;
    }
  water_ = std::move(w);
  return true;
}

BtfReader::~BtfReader() {
  if (file_) std::fclose(file_);
}

Result<void> BtfReader::read_chunk(size_t i, std::vector<float>* values, size_t* first_texel, size_t* texel_count) {
  if (i >= chunk_offsets_.size()) {
    return make_error(fmt::format("{}: no chunk {}", path_, i));
  }
  std::fseek(file_, static_cast<long>(chunk_offsets_[i]), SEEK_SET);
  ChunkHeader ch{};
  std::vector<unsigned char> stored;
  if (!get(file_, &ch)) {
    return make_error(fmt::format("{}: cannot read chunk {}", path_, i));
  }
  stored.resize(ch.stored_bytes);
  if (std::fread(stored.data(), 1, stored.size(), file_) != stored.size()) {
    return make_error(fmt::format("{}: chunk {} is cut short", path_, i));
  }
  std::vector<unsigned char> raw;
  if (ch.codec == 1) {
    raw.resize(ch.raw_bytes);
    const size_t z = ZSTD_decompress(raw.data(), raw.size(), stored.data(), stored.size());
    if (ZSTD_isError(z) || z != raw.size()) {
      return make_error(fmt::format("{}: chunk {} (texels {}..{}) does not decompress: the file is corrupted", path_, i,
                            ch.first_texel, ch.first_texel + ch.texel_count - 1));
    }
  } else if (ch.codec == 0 && ch.stored_bytes == ch.raw_bytes) {
    raw = std::move(stored);
  } else {
    return make_error(fmt::format("{}: chunk {} has an unknown codec {}", path_, i, ch.codec));
  }
  if (crc32(raw.data(), raw.size()) != ch.crc) {
    return make_error(fmt::format("{}: chunk {} (texels {}..{}) fails its checksum: the file is corrupted", path_, i,
                          ch.first_texel, ch.first_texel + ch.texel_count - 1));
  }
  const size_t n = static_cast<size_t>(ch.texel_count) * header_.values_per_texel();
  values->resize(n);
  if (header_.value_type == ValueType::kHalf) {
    for (size_t k = 0; k < n; ++k) {
      uint16_t h;
      std::memcpy(&h, &raw[2 * k], 2);
      (*values)[k] = half_to_float(h);
    }
  } else {
    std::memcpy(values->data(), raw.data(), n * 4);
  }
  for (size_t k = 0; k < n; ++k)
    if (!std::isfinite((*values)[k])) {
      return make_error(fmt::format("{}: chunk {} holds a non-finite value (texel {})", path_, i, ch.first_texel + k / header_.values_per_texel()));
    }
  *first_texel = ch.first_texel;
  *texel_count = ch.texel_count;
  return {};
}

Result<Btf> read_btf(const std::string& path) {
  auto opened = BtfReader::open(path);
  if (!opened) return opened.error();
  auto& r = *opened;
  Btf b;
  b.header = r->header();
  const uint64_t bytes = static_cast<uint64_t>(b.header.texel_count()) * b.header.values_per_texel() * sizeof(float);
  if (bytes > kMaxBtfInMemoryBytes)
    return make_error(fmt::format("{}: {:.1f} GB as floats, more than the {} GB read_btf holds in memory; the streaming "
                                  "commands (btf compress, btf slice) read it chunk by chunk",
                                  path, bytes / 1e9, kMaxBtfInMemoryBytes >> 30));
  b.values.reserve(b.header.texel_count() * b.header.values_per_texel());
  std::vector<float> chunk;
  for (size_t i = 0; i < r->chunk_count(); ++i) {
    size_t first = 0, count = 0;
    if (auto c = r->read_chunk(i, &chunk, &first, &count); !c) return c.error();
    b.values.insert(b.values.end(), chunk.begin(), chunk.end());
  }
  if (const WaterLayer* w = r->water_layer()) b.water = *w;
  return b;
}

Result<void> write_btf(const std::string& path, const Btf& btf) {
  auto w = BtfWriter::create(path, btf.header);
  if (!w) return w.error();
  if (auto t = (*w)->write_texels(btf.values.data(), btf.header.texel_count()); !t) return t;
  if (!btf.water.empty())
    if (auto s = (*w)->set_water_layer(btf.water); !s) return s;
  return (*w)->finish();
}

}  // namespace roadlux::btf
