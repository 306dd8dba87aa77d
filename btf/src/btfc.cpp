// The .btfc container, the decoders and the error evaluation.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "roadlux/support/read_file.hpp"
#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/half.hpp"
#include "roadlux/support/atomic_file.hpp"

namespace roadlux::btf {

namespace cmf {
int parabolic_cell(const glm::dvec3& w, int R);
std::pair<int, int> gshd_cells(const glm::dvec3& wi, const glm::dvec3& wo, int R);
}  // namespace cmf

namespace {

constexpr char kMagic[8] = {'R', 'L', 'X', 'B', 'T', 'F', 'C', '\n'};
constexpr uint32_t kVersion = 1;

size_t type_size(const std::string& t) { return t == "u8" ? 1 : (t == "u16" || t == "f16") ? 2 : 4; }

template <class T>
const T* data_of(const Compressed& c, const std::string& name, size_t expect_count, std::string* error) {
  const auto* s = c.section(name);
  if (!s) {
    *error = "missing section " + name;
    return nullptr;
  }
  if (s->bytes.size() != expect_count * sizeof(T)) {
    *error = fmt::format("section {} holds {} bytes, expected {}", name, s->bytes.size(), expect_count * sizeof(T));
    return nullptr;
  }
  return reinterpret_cast<const T*>(s->bytes.data());
}

class PcaDecoder final : public Decoder {
 public:
  bool init(const Compressed& c, std::string* error) {
    M_ = c.lights.size() * c.views.size() * 3;
    V_ = c.views.size();
    const auto* b = c.section("basis");
    if (!b || b->shape.size() != 2) {
      *error = "pca: missing basis";
      return false;
    }
    k_ = static_cast<size_t>(b->shape[0]);
    const size_t N = static_cast<size_t>(c.width) * c.height;
    const uint16_t* co = data_of<uint16_t>(c, "coefficients", N * k_, error);
    const uint16_t* ba = data_of<uint16_t>(c, "basis", k_ * M_, error);
    if (!co || !ba) return false;
    coeff_.resize(N * k_), basis_.resize(k_ * M_);
    for (size_t i = 0; i < coeff_.size(); ++i) coeff_[i] = half_to_float(co[i]);
    for (size_t i = 0; i < basis_.size(); ++i) basis_[i] = half_to_float(ba[i]);
    return true;
  }
  void sample(size_t t, size_t l, size_t v, float rgb[3]) const override {
    const size_t m = (l * V_ + v) * 3;
    for (int ch = 0; ch < 3; ++ch) {
      float s = 0;
      for (size_t k = 0; k < k_; ++k) s += coeff_[t * k_ + k] * basis_[k * M_ + m + ch];
      rgb[ch] = std::max(s, 0.0f);
    }
  }

 private:
  size_t M_ = 0, V_ = 0, k_ = 0;
  std::vector<float> coeff_, basis_;
};

class LpcaDecoder final : public Decoder {
 public:
  bool init(const Compressed& c, std::string* error) {
    M_ = c.lights.size() * c.views.size() * 3;
    V_ = c.views.size();
    const auto* b = c.section("basis");
    if (!b || b->shape.size() != 3) {
      *error = "lpca: missing basis";
      return false;
    }
    k_ = static_cast<size_t>(b->shape[0]);
    c_ = static_cast<size_t>(b->shape[1]);
    const size_t N = static_cast<size_t>(c.width) * c.height;
    const uint16_t* cl = data_of<uint16_t>(c, "cluster", N, error);
    const uint16_t* co = data_of<uint16_t>(c, "coefficients", N * c_, error);
    const uint16_t* me = data_of<uint16_t>(c, "means", k_ * M_, error);
    const uint16_t* ba = data_of<uint16_t>(c, "basis", k_ * c_ * M_, error);
    if (!cl || !co || !me || !ba) return false;
    cluster_.assign(cl, cl + N);
    for (uint16_t x : cluster_)
      if (x >= k_) {
        *error = "lpca: a texel names a cluster that does not exist";
        return false;
      }
    coeff_.resize(N * c_), mean_.resize(k_ * M_), basis_.resize(k_ * c_ * M_);
    for (size_t i = 0; i < coeff_.size(); ++i) coeff_[i] = half_to_float(co[i]);
    for (size_t i = 0; i < mean_.size(); ++i) mean_[i] = half_to_float(me[i]);
    for (size_t i = 0; i < basis_.size(); ++i) basis_[i] = half_to_float(ba[i]);
    return true;
  }
  void sample(size_t t, size_t l, size_t v, float rgb[3]) const override {
    const size_t m = (l * V_ + v) * 3, k = cluster_[t];
    for (int ch = 0; ch < 3; ++ch) {
      float s = mean_[k * M_ + m + ch];
      for (size_t j = 0; j < c_; ++j) s += coeff_[t * c_ + j] * basis_[(k * c_ + j) * M_ + m + ch];
      rgb[ch] = std::max(s, 0.0f);
    }
  }

 private:
  size_t M_ = 0, V_ = 0, k_ = 0, c_ = 0;
  std::vector<uint16_t> cluster_;
  std::vector<float> coeff_, mean_, basis_;
};

// The shader's arithmetic: index fetch, three (four) map fetches with nearest filtering, a
// product, the texel scale.
// A cmf file's tables, checked against each other (CmfTables, compress.hpp).
bool cmf_tables_into(const Compressed& c, CmfTables* t, std::string* error) {
  const size_t N = static_cast<size_t>(c.width) * c.height;
  t->texels = N;
  const auto* hm = c.section("h_maps");
  if (!hm || hm->shape.size() != 4) {
    *error = "cmf: missing h_maps";
    return false;
  }
  t->kh = static_cast<size_t>(hm->shape[0]);
  t->R = hm->shape[1];
  t->hd = c.section("d_maps") != nullptr;
  const size_t nfac = t->factors();
  t->lights = c.lights.size(), t->views = c.views.size();
  const auto* us = c.section("u_tables");
  const auto* vs = c.section("v_tables");
  if (!us || !vs || us->shape.empty() || vs->shape.empty()) {
    *error = "cmf: missing u_tables or v_tables";
    return false;
  }
  t->ku = static_cast<size_t>(us->shape[0]), t->kv = static_cast<size_t>(vs->shape[0]);
  const auto* isec = c.section("index");
  if (!isec) {
    *error = "cmf: missing index";
    return false;
  }
  if (isec->type == "u8") {
    const uint8_t* p = data_of<uint8_t>(c, "index", N * nfac, error);
    if (!p) return false;
    t->index.assign(p, p + N * nfac);
  } else {
    const uint16_t* p = data_of<uint16_t>(c, "index", N * nfac, error);
    if (!p) return false;
    t->index.assign(p, p + N * nfac);
  }
  const size_t R = static_cast<size_t>(t->R);
  t->scale = data_of<uint16_t>(c, "scale", N, error);
  t->hmaps = data_of<uint8_t>(c, "h_maps", t->kh * R * R * 3, error);
  t->hsc = data_of<float>(c, "h_scales", t->kh, error);
  t->utab = data_of<uint8_t>(c, "u_tables", t->ku * t->lights * 3, error);
  t->usc = data_of<float>(c, "u_scales", t->ku, error);
  t->vtab = data_of<uint8_t>(c, "v_tables", t->kv * t->views * 3, error);
  t->vsc = data_of<float>(c, "v_scales", t->kv, error);
  if (!t->scale || !t->hmaps || !t->hsc || !t->utab || !t->usc || !t->vtab || !t->vsc) return false;
  if (t->hd) {
    t->kd = static_cast<size_t>(c.section("d_maps")->shape.empty() ? 0 : c.section("d_maps")->shape[0]);
    t->dmaps = data_of<uint8_t>(c, "d_maps", t->kd * R * R * 3, error);
    t->dsc = data_of<float>(c, "d_scales", t->kd, error);
    if (!t->dmaps || !t->dsc) return false;
  }
  for (size_t x = 0; x < N; ++x)
    if (t->index[x * nfac] >= t->kh || t->index[x * nfac + 1] >= t->ku || t->index[x * nfac + 2] >= t->kv ||
        (t->hd && t->index[x * nfac + 3] >= t->kd)) {
      *error = fmt::format("cmf: texel {} names a cluster that does not exist", x);
      return false;
    }
  const auto range = nlohmann::json::parse(c.params_json).at("scale_log_range");
  t->scale_log_lo = range.at(0), t->scale_log_hi = range.at(1);
  // The GSHD cells of each sample pair, exactly as the compressor computed them.
  t->hcell.clear(), t->dcell.clear();
  for (const auto& l : c.lights)
    for (const auto& v : c.views) {
      const auto [hc, dc] = cmf::gshd_cells(l.vector(), v.vector(), t->R);
      t->hcell.push_back(hc), t->dcell.push_back(dc);
    }
  return true;
}

class CmfDecoder final : public Decoder {
 public:
  bool init(const Compressed& c, std::string* error) { return cmf_tables_into(c, &t_, error); }
  void sample(size_t x, size_t l, size_t v, float rgb[3]) const override {
    const size_t nfac = t_.factors();
    const uint16_t* id = &t_.index[x * nfac];
    if (t_.scale[x] == 0) {
      rgb[0] = rgb[1] = rgb[2] = 0;
      return;
    }
    const size_t p = l * t_.views + v, R = static_cast<size_t>(t_.R);
    const uint8_t* H = &t_.hmaps[(static_cast<size_t>(id[0]) * R * R + static_cast<size_t>(t_.hcell[p])) * 3];
    const uint8_t* U = &t_.utab[(static_cast<size_t>(id[1]) * t_.lights + l) * 3];
    const uint8_t* Vv = &t_.vtab[(static_cast<size_t>(id[2]) * t_.views + v) * 3];
    const float k = t_.texel_factor(x);
    for (int ch = 0; ch < 3; ++ch) rgb[ch] = k * H[ch] * U[ch] * Vv[ch];
    if (t_.hd) {
      const uint8_t* D = &t_.dmaps[(static_cast<size_t>(id[3]) * R * R + static_cast<size_t>(t_.dcell[p])) * 3];
      for (int ch = 0; ch < 3; ++ch) rgb[ch] *= t_.dsc[id[3]] * D[ch] / 255.0f;
    }
  }

 private:
  CmfTables t_;
};

}  // namespace

static std::unique_ptr<Decoder> make_decoder(const Compressed& c, std::string* error) {
  try {
    if (c.method == Method::kPca) {
      auto d = std::make_unique<PcaDecoder>();
      if (d->init(c, error)) return d;
    } else if (c.method == Method::kLpca) {
      auto d = std::make_unique<LpcaDecoder>();
      if (d->init(c, error)) return d;
    } else {
      auto d = std::make_unique<CmfDecoder>();
      if (d->init(c, error)) return d;
    }
  } catch (const std::exception& e) {
    *error = std::string("bad parameters: ") + e.what();
  }
  return nullptr;
}

static bool write_btfc_to(const std::string& path, const Compressed& c, std::string* error) {
  nlohmann::json lights = nlohmann::json::array(), views = nlohmann::json::array(), sections = nlohmann::json::array();
  for (const auto& d : c.lights) lights.push_back({d.theta_deg, d.phi_deg});
  for (const auto& d : c.views) views.push_back({d.theta_deg, d.phi_deg});
  uint64_t offset = 0;
  for (const auto& s : c.sections) {
    sections.push_back({{"name", s.name}, {"type", s.type}, {"shape", s.shape}, {"offset", offset}, {"bytes", s.bytes.size()}});
    offset += (s.bytes.size() + 15) / 16 * 16;
  }
  const nlohmann::json j = {{"format", "roadlux-btfc"}, {"method", method_name(c.method)}, {"width", c.width},
                            {"height", c.height}, {"lights", lights}, {"views", views},
                            {"params", nlohmann::json::parse(c.params_json)}, {"sections", sections},
                            {"layout", "sections 16-byte aligned after the header, little-endian"}};
  std::string header = j.dump();
  header.resize((header.size() + 8 + 15) / 16 * 16 - 8, ' ');  // sections start 16-byte aligned
  support::AtomicFile file(path);
  {
    std::ofstream f(file.temp_path(), std::ios::binary | std::ios::trunc);
    const uint32_t v = kVersion, n = static_cast<uint32_t>(header.size());
    f.write(kMagic, 8);
    f.write(reinterpret_cast<const char*>(&v), 4);
    f.write(reinterpret_cast<const char*>(&n), 4);
    f.write(header.data(), static_cast<std::streamsize>(header.size()));
    for (const auto& s : c.sections) {
      f.write(reinterpret_cast<const char*>(s.bytes.data()), static_cast<std::streamsize>(s.bytes.size()));
      const size_t pad = (16 - s.bytes.size() % 16) % 16;
      f.write("\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0", static_cast<std::streamsize>(pad));
    }
    if (!f) {
      *error = "cannot write " + file.temp_path().string();
      return false;
    }
  }
  if (auto done = file.commit(); !done) {
    *error = done.message();
    return false;
  }
  return true;
}

static std::optional<Compressed> read_btfc_from(const std::string& path, std::string* error) {
  if (auto regular = support::regular_file_size(path, ".btfc file"); !regular) {
    *error = regular.message();
    return std::nullopt;
  }
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    *error = path + ": cannot open";
    return std::nullopt;
  }
  char magic[8];
  uint32_t version = 0, n = 0;
  f.read(magic, 8);
  if (!f || std::memcmp(magic, kMagic, 8) != 0) {
    *error = path + ": not a roadlux .btfc file (bad magic)";
    return std::nullopt;
  }
  f.read(reinterpret_cast<char*>(&version), 4);
  f.read(reinterpret_cast<char*>(&n), 4);
  if (!f || version != kVersion || n > (64u << 20)) {
    *error = fmt::format("{}: format version {} (this roadlux reads {}) or a damaged header", path, version, kVersion);
    return std::nullopt;
  }
  std::string header(n, '\0');
  f.read(header.data(), n);
  const uint64_t base = 16 + n;
  const uint64_t size = std::filesystem::file_size(path);
  try {
    const auto j = nlohmann::json::parse(header);
    Compressed c;
    const std::string m = j.at("method");
    c.method = m == "pca" ? Method::kPca : m == "lpca" ? Method::kLpca : Method::kCmf;
    if (m != "pca" && m != "lpca" && m != "cmf") throw std::runtime_error("unknown method " + m);
    // Every number checked before it is converted or multiplied (the limits of .btf).
    auto whole = [&](const nlohmann::json& v, const std::string& what, int64_t lo, int64_t hi) {
      if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi)
        throw std::runtime_error(fmt::format("{} must be a whole number in [{}, {}], got {}", what, lo, hi, v.dump()));
      return v.get<int64_t>();
    };
    c.width = static_cast<int>(whole(j.at("width"), "width", 1, kMaxBtfDimension));
    c.height = static_cast<int>(whole(j.at("height"), "height", 1, kMaxBtfDimension));
    if (!j.at("lights").is_array() || !j.at("views").is_array() || j.at("lights").empty() || j.at("views").empty() ||
        j.at("lights").size() > kMaxBtfDirections || j.at("views").size() > kMaxBtfDirections)
      throw std::runtime_error(fmt::format("lights and views must be lists of 1 to {} directions", kMaxBtfDirections));
    for (const auto& d : j.at("lights")) c.lights.push_back({d.at(0), d.at(1)});
    for (const auto& d : j.at("views")) c.views.push_back({d.at(0), d.at(1)});
    c.params_json = j.at("params").dump();
    for (const auto& s : j.at("sections")) {
      const std::string name = s.at("name");
      const auto& shape = s.at("shape");
      // A shape is 1 to 4 dimensions of at least 1 (the decoders read shape[0] unchecked).
      if (!shape.is_array() || shape.empty() || shape.size() > 4)
        throw std::runtime_error("section " + name + ": the shape must list 1 to 4 dimensions");
      Compressed::Section sec{name, s.at("type"), {}, {}};
      if (sec.type != "u8" && sec.type != "u16" && sec.type != "f16" && sec.type != "f32")
        throw std::runtime_error("section " + name + ": unknown type " + sec.type);
      uint64_t count = 1;
      for (const auto& d : shape) {
        sec.shape.push_back(static_cast<int>(whole(d, "section " + name + " dimension", 1, int64_t(1) << 30)));
        count *= static_cast<uint64_t>(sec.shape.back());
        if (count > (uint64_t(1) << 40)) throw std::runtime_error("section " + name + ": too large");
      }
      const uint64_t off = static_cast<uint64_t>(whole(s.at("offset"), "section " + name + " offset", 0, int64_t(1) << 50));
      const uint64_t bytes = static_cast<uint64_t>(whole(s.at("bytes"), "section " + name + " bytes", 0, int64_t(1) << 50));
      if (count * type_size(sec.type) != bytes) throw std::runtime_error("section " + sec.name + ": shape and size disagree");
      // All three below 2^51: the sum cannot wrap.
      if (base + off + bytes > size) throw std::runtime_error("section " + sec.name + " runs past the end: the file is truncated");
      sec.bytes.resize(bytes);
      f.seekg(static_cast<std::streamoff>(base + off));
      f.read(reinterpret_cast<char*>(sec.bytes.data()), static_cast<std::streamsize>(bytes));
      if (!f) throw std::runtime_error("cannot read section " + sec.name);
      c.sections.push_back(std::move(sec));
    }
    return c;
  } catch (const std::exception& e) {
    *error = fmt::format("{}: {}", path, e.what());
    return std::nullopt;
  }
}

static std::optional<CompressedWater> water_from(const Compressed& c, std::string* error) {
  CompressedWater w;
  try {
    const auto j = nlohmann::json::parse(c.params_json).at("water");
    const auto& rank = j.at("rank");
    if (!rank.is_number_integer() || rank.get<int64_t>() < 0 || rank.get<int64_t>() > kMaxWaterRank)
      throw std::runtime_error(fmt::format("water.rank: expected 0..{}, got {}", kMaxWaterRank, rank.dump()));
    w.rank = static_cast<int>(rank.get<int64_t>());
    w.params = water_params_from_json(j, "water.");
  } catch (const std::exception& e) {
    *error = fmt::format("water layer: {}", e.what());
    return std::nullopt;
  }
  w.texels = static_cast<size_t>(c.width) * c.height;
  w.views = c.views.size();
  const size_t R = static_cast<size_t>(w.rank), V = w.views, N = w.texels;
  const float* mean = data_of<float>(c, "water_mean", V, error);
  if (!mean) return std::nullopt;
  w.mean.assign(mean, mean + V);
  if (R > 0) {
    const float* basis = data_of<float>(c, "water_basis", R * V, error);
    const float* range = basis ? data_of<float>(c, "water_coef_range", R * 2, error) : nullptr;
    const uint8_t* coef = range ? data_of<uint8_t>(c, "water_coef", N * R, error) : nullptr;
    if (!coef) return std::nullopt;
    w.basis.assign(basis, basis + R * V);
    w.coef_range.assign(range, range + R * 2);
    w.coef.assign(coef, coef + N * R);
  }
  for (float x : w.mean)
    if (!std::isfinite(x)) return *error = "water_mean holds a non-finite value", std::nullopt;
  for (float x : w.basis)
    if (!std::isfinite(x)) return *error = "water_basis holds a non-finite value", std::nullopt;
  for (float x : w.coef_range)
    if (!std::isfinite(x)) return *error = "water_coef_range holds a non-finite value", std::nullopt;
  return w;
}

// B_water at every sampled light-view pair, under the acquisition's source (alpha 0).
static std::vector<double> lobe_table(const std::vector<Direction>& lights, const std::vector<Direction>& views,
                                      const WaterLayerParams& p) {
  std::vector<double> t(lights.size() * views.size());
  const WaterLobe lobe{p.ior, p.source_half_angle_deg * std::numbers::pi / 180.0, 0.0};
  for (size_t l = 0; l < lights.size(); ++l)
    for (size_t v = 0; v < views.size(); ++v) t[l * views.size() + v] = water_lobe(lights[l].vector(), views[v].vector(), lobe);
  return t;
}

// A light and a view direction that are each other's mirror about the surface normal.
static bool is_mirror_pair(const Direction& l, const Direction& v) {
  if (std::abs(l.theta_deg - v.theta_deg) > 1e-6) return false;
  return l.theta_deg < 1e-6 || std::abs(std::remainder(l.phi_deg + 180.0 - v.phi_deg, 360.0)) < 1e-6;
}

static bool evaluate_into(const std::string& btf_path, const Compressed& c, const std::string& reference_path, ErrorReport* rep,
                          std::string* error) {
  auto opened = BtfReader::open(btf_path);
  if (!opened) {
    *error = opened.message();
    return false;
  }
  auto& r = *opened;
  const BtfHeader& h = r->header();
  // The reference: the same material converged (higher spp), same texels, directions, chunks.
  std::unique_ptr<BtfReader> ref;
  if (!reference_path.empty()) {
    auto ro = BtfReader::open(reference_path);
    if (!ro) {
      *error = ro.message();
      return false;
    }
    ref = std::move(*ro);
    const BtfHeader& g = ref->header();
    bool same = g.width == h.width && g.height == h.height && g.lights.size() == h.lights.size() && g.views.size() == h.views.size() &&
                ref->chunk_count() == r->chunk_count();
    for (size_t i = 0; same && i < h.lights.size(); ++i)
      same = g.lights[i].theta_deg == h.lights[i].theta_deg && g.lights[i].phi_deg == h.lights[i].phi_deg;
    for (size_t i = 0; same && i < h.views.size(); ++i)
      same = g.views[i].theta_deg == h.views[i].theta_deg && g.views[i].phi_deg == h.views[i].phi_deg;
    if (!same) {
      *error = fmt::format("reference {} ({}x{}, {}x{} directions, {} chunks) does not match {} ({}x{}, {}x{}, {} chunks): it must be "
                           "the same material synthesised with the same size and sampling",
                           reference_path, g.width, g.height, g.lights.size(), g.views.size(), ref->chunk_count(), btf_path, h.width,
                           h.height, h.lights.size(), h.views.size(), r->chunk_count());
      return false;
    }
  }
  if (h.width != c.width || h.height != c.height || h.lights.size() != c.lights.size() || h.views.size() != c.views.size()) {
    *error = fmt::format("{} ({}x{}, {}x{} directions) is not the BTF this .btfc was made from ({}x{}, {}x{})", btf_path, h.width,
                         h.height, h.lights.size(), h.views.size(), c.width, c.height, c.lights.size(), c.views.size());
    return false;
  }
  auto dec = make_decoder(c, error);
  if (!dec) return false;
  // The water layer: the source's, the reference's, the compressed one. Every figure is of the
  // total B + W B_water; a reference without a layer is a full synthesis, already the total.
  const WaterLayer* sw = r->water_layer();
  const WaterLayer* rw = ref ? ref->water_layer() : nullptr;
  std::optional<CompressedWater> cw;
  if (c.section("water_mean")) {
    cw = water_from(c, error);
    if (!cw) return false;
  }
  if (sw && !cw) {
    *error = fmt::format("{} has a water layer and the .btfc none: compress it again with this roadlux", btf_path);
    return false;
  }
  if (cw && !sw) {
    *error = fmt::format("the .btfc carries a water layer and {} none: it was made from another file", btf_path);
    return false;
  }
  std::vector<double> lobe;
  if (cw) lobe = lobe_table(h.lights, h.views, cw->params);
  const bool split_target = cw && (!ref || rw);  // the target's BTF part alone is known
  std::vector<double> pair_se_btf(split_target ? h.lights.size() * h.views.size() : 0, 0.0),
      pair_ss_btf(pair_se_btf.size(), 0.0);
  double water_se = 0, water_noise_se = 0, water_n = 0;
  // Elevation rings of the sampling.
  std::vector<double> thetas;
  for (const auto& d : h.lights)
    if (std::find(thetas.begin(), thetas.end(), d.theta_deg) == thetas.end()) thetas.push_back(d.theta_deg);
  std::sort(thetas.begin(), thetas.end());
  auto ring = [&](double t) { return static_cast<size_t>(std::find(thetas.begin(), thetas.end(), t) - thetas.begin()); };
  std::vector<double> se_i(thetas.size(), 0), n_i(thetas.size(), 0), se_o(thetas.size(), 0), n_o(thetas.size(), 0);
  double se = 0, se_g = 0, n = 0, n_g = 0, peak = 0, max_abs = 0, max_decoded = 0, target_peak = 0;
  std::vector<float> chunk, ref_chunk;
  const size_t L = h.lights.size(), V = h.views.size();
  // Per light-view pair, against the reference (the source itself without one): squared error,
  // squared signal; and the source's own squared difference from the reference (its noise).
  std::vector<double> pair_se(L * V, 0.0), pair_ss(L * V, 0.0), pair_noise(L * V, 0.0);
  double noise_se = 0, ref_sum = 0, ref_n = 0;
  std::vector<char> mirror(L * V, 0);
  for (size_t l = 0; l < L; ++l)
    for (size_t v = 0; v < V; ++v) mirror[l * V + v] = is_mirror_pair(h.lights[l], h.views[v]) ? 1 : 0;
  // Relative error above a floor: |d - t| / t where the target t is at least 1 % of the
  // target's mean (a dark sample's relative error says nothing). Two passes would be exact;
  // the mean comes from the first chunk's target, which for tiled materials is representative.
  double rel_floor = -1, rel_sum = 0, rel_n = 0;
  for (size_t ci = 0; ci < r->chunk_count(); ++ci) {
    size_t first = 0, count = 0;
    if (auto rc = r->read_chunk(ci, &chunk, &first, &count); !rc) {
      *error = rc.message();
      return false;
    }
    if (ref) {
      size_t rfirst = 0, rcount = 0;
      if (auto rc = ref->read_chunk(ci, &ref_chunk, &rfirst, &rcount); !rc) {
        *error = rc.message();
        return false;
      }
      if (rfirst != first || rcount != count) {
        *error = fmt::format("reference {}: chunk {} holds texels {}+{}, the source {}+{}", reference_path, ci, rfirst, rcount, first, count);
        return false;
      }
    }
    const std::vector<float>& target = ref ? ref_chunk : chunk;
    if (rel_floor < 0) {
      double m = 0;
      for (float x : target) m += x;
      rel_floor = 0.01 * m / std::max<double>(1.0, static_cast<double>(target.size()));
    }
    // The decoded visibility once a texel and view, not once a pair.
    std::vector<float> wdec(cw ? count * V : 0);
    if (cw)
      for (size_t t = 0; t < count; ++t)
        for (size_t v = 0; v < V; ++v) {
          wdec[t * V + v] = cw->visibility(first + t, v);
          const double target_w = rw ? rw->at(first + t, v) : ref ? -1.0 : sw->at(first + t, v);
          if (target_w < 0) continue;
          const double d = wdec[t * V + v] - target_w;
          water_se += d * d, water_n += 1;
          if (rw) water_noise_se += (sw->at(first + t, v) - target_w) * (sw->at(first + t, v) - target_w);
        }
    for (size_t t = 0; t < count; ++t)
      for (size_t l = 0; l < L; ++l)
        for (size_t v = 0; v < V; ++v) {
          float rgb[3];
          dec->sample(first + t, l, v, rgb);
          const float* a0 = &chunk[t * h.values_per_texel() + h.index(l, v, 0)];
          const float* g0 = &target[t * h.values_per_texel() + h.index(l, v, 0)];
          const size_t pi = l * V + v;
          // The totals: BTF + W B_water for the source, the decoded and (with a layer) the target.
          float a[3] = {a0[0], a0[1], a0[2]}, g[3] = {g0[0], g0[1], g0[2]};
          if (cw) {
            const double b = lobe[pi];
            const float wd = static_cast<float>(wdec[t * V + v] * b);
            const float ws = static_cast<float>(sw->at(first + t, v) * b);
            const float wt = rw ? static_cast<float>(rw->at(first + t, v) * b) : ref ? 0.0f : ws;
            if (split_target)
              for (int ch = 0; ch < 3; ++ch) {
                pair_se_btf[pi] += (static_cast<double>(rgb[ch]) - g0[ch]) * (static_cast<double>(rgb[ch]) - g0[ch]);
                pair_ss_btf[pi] += static_cast<double>(g0[ch]) * g0[ch];
              }
            for (int ch = 0; ch < 3; ++ch) rgb[ch] += wd, a[ch] += ws, g[ch] += wt;
          }
          for (int ch = 0; ch < 3; ++ch) {
            const double dg = rgb[ch] - g[ch];
            pair_se[pi] += dg * dg;
            pair_ss[pi] += static_cast<double>(g[ch]) * g[ch];
            target_peak = std::max(target_peak, static_cast<double>(g[ch]));
            if (ref) {
              const double dn = (static_cast<double>(a[ch]) - g[ch]) * (static_cast<double>(a[ch]) - g[ch]);
              noise_se += dn, pair_noise[pi] += dn;
            }
            ref_sum += g[ch], ref_n += 1;
            if (g[ch] >= rel_floor && g[ch] > 0) rel_sum += std::abs(dg) / g[ch], rel_n += 1;
          }
          double s2 = 0;
          for (int ch = 0; ch < 3; ++ch) {
            const double d = rgb[ch] - a[ch];
            s2 += d * d;
            max_abs = std::max(max_abs, std::abs(d));
            peak = std::max(peak, static_cast<double>(a[ch]));
            max_decoded = std::max(max_decoded, static_cast<double>(rgb[ch]));
          }
          se += s2, n += 3;
          const size_t ri = ring(h.lights[l].theta_deg), ro = ring(h.views[v].theta_deg);
          se_i[ri] += s2, n_i[ri] += 3, se_o[ro] += s2, n_o[ro] += 3;
          if (h.lights[l].theta_deg >= 60 || h.views[v].theta_deg >= 60) se_g += s2, n_g += 3;
        }
  }
  rep->rmse = std::sqrt(se / std::max(n, 1.0));
  rep->rmse_grazing = std::sqrt(se_g / std::max(n_g, 1.0));
  rep->peak = peak;
  rep->max_abs = max_abs;
  rep->max_decoded = max_decoded;
  rep->target_peak = target_peak;
  {
    double rel2 = 0, rel_noise2 = 0, pairs = 0, se_m = 0, n_m = 0, se_all = 0, n_all = 0;
    const double per_pair = 3.0 * static_cast<double>(h.texel_count());
    for (size_t pi = 0; pi < L * V; ++pi) {
      se_all += pair_se[pi], n_all += per_pair;
      if (mirror[pi]) se_m += pair_se[pi], n_m += per_pair;
      if (pair_ss[pi] > 0) rel2 += pair_se[pi] / pair_ss[pi], rel_noise2 += pair_noise[pi] / pair_ss[pi], pairs += 1;
    }
    rep->rel_rmse = std::sqrt(rel2 / std::max(pairs, 1.0));
    rep->rmse_mirror = n_m > 0 ? std::sqrt(se_m / n_m) : 0.0;
    rep->mirror_pairs = static_cast<size_t>(std::count(mirror.begin(), mirror.end(), 1));
    rep->rmse_vs_target = std::sqrt(se_all / std::max(n_all, 1.0));
    rep->rel_err_above_floor = rel_sum / std::max(rel_n, 1.0);
    rep->rel_floor = std::max(rel_floor, 0.0);
    rep->noise_floor = ref ? std::sqrt(noise_se / std::max(ref_n, 1.0)) : -1.0;
    rep->rel_noise_floor = ref ? std::sqrt(rel_noise2 / std::max(pairs, 1.0)) : -1.0;
    rep->reference = reference_path;
    rep->water_layer = cw.has_value();
    if (cw) {
      rep->water_bytes = cw->bytes();
      if (water_n > 0) rep->water_rmse = std::sqrt(water_se / water_n);
      if (rw) rep->water_noise = std::sqrt(water_noise_se / std::max(water_n, 1.0));
      if (split_target) {
        double rel = 0, np = 0;
        for (size_t pi = 0; pi < L * V; ++pi)
          if (pair_ss_btf[pi] > 0) rel += pair_se_btf[pi] / pair_ss_btf[pi], np += 1;
        rep->rel_rmse_btf = std::sqrt(rel / std::max(np, 1.0));
      }
    }
  }
  rep->psnr_db = rep->rmse > 0 ? 20 * std::log10(peak / rep->rmse) : std::numeric_limits<double>::infinity();
  rep->thetas = thetas;
  rep->rmse_by_theta_i.clear(), rep->rmse_by_theta_o.clear();
  for (size_t k = 0; k < thetas.size(); ++k) {
    rep->rmse_by_theta_i.push_back(std::sqrt(se_i[k] / std::max(n_i[k], 1.0)));
    rep->rmse_by_theta_o.push_back(std::sqrt(se_o[k] / std::max(n_o[k], 1.0)));
  }
  // Decode time: random samples, as a renderer would ask for them.
  std::mt19937_64 rng(1);
  const size_t N = h.texel_count(), samples = 2'000'000;
  std::vector<std::array<uint32_t, 3>> q(samples);
  for (auto& x : q) x = {static_cast<uint32_t>(rng() % N), static_cast<uint32_t>(rng() % L), static_cast<uint32_t>(rng() % V)};
  float acc = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& x : q) {
    float rgb[3];
    dec->sample(x[0], x[1], x[2], rgb);
    acc += rgb[1];
  }
  rep->decode_ns_per_sample = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / samples +
                              (acc < -1 ? 1 : 0);
  return true;
}

// The module boundary: one Result for each entry point.
Result<std::unique_ptr<Decoder>> Decoder::create(const Compressed& c) {
  std::string e;
  auto d = make_decoder(c, &e);
  if (!d) return make_error(e);
  return d;
}

Result<void> write_btfc(const std::string& path, const Compressed& c) {
  std::string e;
  if (!write_btfc_to(path, c, &e)) return make_error(e);
  return {};
}

Result<Compressed> read_btfc(const std::string& path) {
  std::string e;
  auto c = read_btfc_from(path, &e);
  if (!c) return make_error(e);
  return std::move(*c);
}

float CmfTables::texel_scale(uint16_t s16) const {
  return static_cast<float>(std::exp(scale_log_lo + (s16 - 1) / 65534.0 * (scale_log_hi - scale_log_lo)));
}

float CmfTables::texel_factor(size_t texel) const {
  if (scale[texel] == 0) return 0.0f;
  const uint16_t* id = &index[texel * factors()];
  return texel_scale(scale[texel]) * hsc[id[0]] * usc[id[1]] * vsc[id[2]] / (255.0f * 255.0f * 255.0f);
}

Result<CmfTables> cmf_tables(const Compressed& c) {
  if (c.method != Method::kCmf) return make_error(fmt::format("a {} file has no cmf tables", method_name(c.method)));
  std::string e;
  CmfTables t;
  try {
    if (!cmf_tables_into(c, &t, &e)) return make_error(e);
  } catch (const std::exception& ex) {  // a header without scale_log_range
    return make_error(fmt::format("cmf: {}", ex.what()));
  }
  return t;
}

Result<std::optional<CompressedWater>> water_of(const Compressed& c) {
  if (!c.section("water_mean")) return std::optional<CompressedWater>{};
  std::string e;
  auto w = water_from(c, &e);
  if (!w) return make_error(e);
  return std::optional<CompressedWater>(std::move(*w));
}

Result<ErrorReport> evaluate(const std::string& btf_path, const Compressed& c, const std::string& reference_path) {
  std::string e;
  ErrorReport r;
  if (!evaluate_into(btf_path, c, reference_path, &r, &e)) return make_error(e);
  return r;
}

}  // namespace roadlux::btf

namespace roadlux::btf {

DirectionInterpolator::DirectionInterpolator(const std::vector<Direction>& samples) {
  dirs_.reserve(samples.size());
  for (const Direction& d : samples) dirs_.push_back(d.vector());
}

DirectionInterpolator::Weights DirectionInterpolator::nearest(const glm::dvec3& q) const {
  Weights w;
  double best = -2;
  for (size_t i = 0; i < dirs_.size(); ++i) {
    const double c = glm::dot(dirs_[i], q);
    if (c > best) best = c, w.index[0] = static_cast<uint32_t>(i);
  }
  w.count = dirs_.empty() ? 0 : 1;
  w.weight[0] = 1.0f;
  return w;
}

DirectionInterpolator::Weights DirectionInterpolator::weights(const glm::dvec3& q) const {
  // The kNearest largest cosines (an insertion list: the sampling has at most 4096 directions).
  std::array<std::pair<double, uint32_t>, kNearest> top;
  top.fill({-3.0, 0});
  for (size_t i = 0; i < dirs_.size(); ++i) {
    const double c = glm::dot(dirs_[i], q);
    if (c <= top[kNearest - 1].first) continue;
    int at = kNearest - 1;
    while (at > 0 && top[at - 1].first < c) {
      top[at] = top[at - 1];
      --at;
    }
    top[at] = {c, static_cast<uint32_t>(i)};
  }
  Weights w;
  const int have = static_cast<int>(std::min<size_t>(dirs_.size(), kNearest));
  if (have == 0) return w;
  const auto angle = [](double c) { return std::acos(std::clamp(c, -1.0, 1.0)); };
  const double a0 = angle(top[0].first);
  if (have < kNearest || a0 < 1e-9) {  // on a sample, or too few samples to interpolate
    w.count = 1;
    w.index[0] = top[0].second;
    w.weight[0] = 1.0f;
    return w;
  }
  const double ak = angle(top[kNearest - 1].first);
  double sum = 0;
  std::array<double, kNearest - 1> raw{};
  for (int i = 0; i < kNearest - 1; ++i) {
    const double ai = std::max(angle(top[i].first), 1e-12);
    raw[i] = ak > ai ? 1.0 / ai - 1.0 / ak : 0.0;
    sum += raw[i];
  }
  if (!(sum > 0)) {  // equidistant: the nearest
    w.count = 1;
    w.index[0] = top[0].second;
    w.weight[0] = 1.0f;
    return w;
  }
  w.count = kNearest - 1;
  for (int i = 0; i < kNearest - 1; ++i) {
    w.index[i] = top[i].second;
    w.weight[i] = static_cast<float>(raw[i] / sum);
  }
  return w;
}

void sample_between(const Decoder& d, const DirectionInterpolator& lights, const DirectionInterpolator& views, size_t texel,
                    const glm::dvec3& wi, const glm::dvec3& wo, float rgb[3], bool nearest_only) {
  const auto wl = nearest_only ? lights.nearest(wi) : lights.weights(wi);
  const auto wv = nearest_only ? views.nearest(wo) : views.weights(wo);
  double acc[3] = {0, 0, 0};
  for (int a = 0; a < wl.count; ++a)
    for (int b = 0; b < wv.count; ++b) {
      float s[3];
      d.sample(texel, wl.index[a], wv.index[b], s);
      const double w = static_cast<double>(wl.weight[a]) * wv.weight[b];
      for (int c = 0; c < 3; ++c) acc[c] += w * s[c];
    }
  for (int c = 0; c < 3; ++c) rgb[c] = static_cast<float>(acc[c]);
}

Result<HeldOutReport> evaluate_held_out(const std::string& held_out_btf, const Compressed& c) {
  auto opened = BtfReader::open(held_out_btf);
  if (!opened) return opened.error();
  auto& r = *opened;
  const BtfHeader& h = r->header();
  if (h.width != c.width || h.height != c.height)
    return make_error(fmt::format("held-out {} is {}x{} texels, the compressed BTF {}x{}: acquire the same size", held_out_btf, h.width,
                                  h.height, c.width, c.height));
  std::string err;
  auto dec = make_decoder(c, &err);
  if (!dec) return make_error(err);
  const DirectionInterpolator li(c.lights), vi(c.views);
  const size_t L = h.lights.size(), V = h.views.size();
  std::vector<glm::dvec3> lq(L), vq(V);
  for (size_t l = 0; l < L; ++l) lq[l] = h.lights[l].vector();
  for (size_t v = 0; v < V; ++v) vq[v] = h.views[v].vector();
  // The water layer: the decoded W interpolated in view like the BTF, times the analytic lobe at
  // the held-out directions; the held-out file's own layer (if it was split) added to its values.
  const WaterLayer* hw = r->water_layer();
  auto cw = water_of(c);
  if (!cw) return cw.error();
  if (hw && !*cw)
    return make_error(fmt::format("held-out {} has a water layer and the .btfc none: compress the source again", held_out_btf));
  std::vector<double> lobe;
  std::vector<DirectionInterpolator::Weights> vw(V), vn(V);
  if (*cw) {
    lobe = lobe_table(h.lights, h.views, hw ? hw->params : (*cw)->params);
    for (size_t v = 0; v < V; ++v) vw[v] = vi.weights(vq[v]), vn[v] = vi.nearest(vq[v]);
  }
  auto water_at = [&](size_t texel, const DirectionInterpolator::Weights& w) {
    double x = 0;
    for (int k = 0; k < w.count; ++k) x += w.weight[k] * (*cw)->visibility(texel, w.index[k]);
    return x;
  };
  std::vector<double> se(L * V, 0.0), se_n(L * V, 0.0), ss(L * V, 0.0);
  std::vector<float> chunk;
  for (size_t ci = 0; ci < r->chunk_count(); ++ci) {
    size_t first = 0, count = 0;
    if (auto rc = r->read_chunk(ci, &chunk, &first, &count); !rc) return rc.error();
    for (size_t t = 0; t < count; ++t)
      for (size_t l = 0; l < L; ++l)
        for (size_t v = 0; v < V; ++v) {
          float a[3], b[3];
          sample_between(*dec, li, vi, first + t, lq[l], vq[v], a, false);
          sample_between(*dec, li, vi, first + t, lq[l], vq[v], b, true);
          const float* g0 = &chunk[t * h.values_per_texel() + h.index(l, v, 0)];
          float g[3] = {g0[0], g0[1], g0[2]};
          if (*cw) {
            const double bw = lobe[l * V + v];
            const float wa = static_cast<float>(water_at(first + t, vw[v]) * bw), wn = static_cast<float>(water_at(first + t, vn[v]) * bw);
            const float wg = hw ? static_cast<float>(hw->at(first + t, v) * bw) : 0.0f;
            for (int ch = 0; ch < 3; ++ch) a[ch] += wa, b[ch] += wn, g[ch] += wg;
          }
          for (int ch = 0; ch < 3; ++ch) {
            se[l * V + v] += (a[ch] - g[ch]) * (a[ch] - g[ch]);
            se_n[l * V + v] += (b[ch] - g[ch]) * (b[ch] - g[ch]);
            ss[l * V + v] += static_cast<double>(g[ch]) * g[ch];
          }
        }
  }
  HeldOutReport rep;
  rep.file = held_out_btf;
  rep.lights = L, rep.views = V;
  double sa = 0, sn = 0, ra = 0, rn = 0, pairs = 0;
  for (size_t p = 0; p < L * V; ++p) {
    sa += se[p], sn += se_n[p];
    if (ss[p] > 0) ra += se[p] / ss[p], rn += se_n[p] / ss[p], pairs += 1;
  }
  const double n = 3.0 * static_cast<double>(h.texel_count()) * static_cast<double>(L * V);
  rep.rmse = std::sqrt(sa / std::max(n, 1.0));
  rep.rmse_nearest = std::sqrt(sn / std::max(n, 1.0));
  rep.rel_rmse = std::sqrt(ra / std::max(pairs, 1.0));
  rep.rel_rmse_nearest = std::sqrt(rn / std::max(pairs, 1.0));
  return rep;
}

}  // namespace roadlux::btf
