#pragma once
// BTF compression: the seed paper's chained factorisation (cmf, after Suykens et al. 2003),
// PCA over the whole BTF, and local PCA (Muller et al. 2003); the .btfc container; a CPU
// decoder with the arithmetic a shader would use.
//
// cmf, as built here (each choice the paper leaves open is written down where it is made):
//   per texel and channel, A(wi, wo) ~ s * H(h) * U(wi) * V(wo)
//   - H: a rank-1 factor A ~ H(h) D(d) in GSHD coordinates (Kautz & McCool 1999), fitted by
//     alternating least squares on the samples, H on an R x R parabolic map of h (nearest cell);
//   - the residual R = A / H (regularised division: A H / (H^2 + eps^2)), or A / (H D) with
//     `divide_by_hd`, factored by its leading singular pair: U(wi), V(wo);
//   - every factor normalised to a maximum of 1 with the magnitudes in a per-texel scale s;
//   - H, U and V each clustered over all texels with k-means (k-means++ start, empty clusters
//     re-seeded) into k maps, distances measured on factor^(1/3) (`cluster_power`), so that a
//     factor's small values count beside a narrow peak; V refitted per texel against its
//     clustered H and U before its own clustering;
//   - stored: an index map (3 cluster ids a texel, 8 bit, plus s as 16-bit log), H maps as
//     8-bit parabolic maps, U and V as 8-bit tables over the sampled directions with a shared
//     parabolic direction->sample lookup map (what a shader fetches with GL_NEAREST).

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/water_layer.hpp"

#include "roadlux/support/error.hpp"

namespace roadlux::btf {

enum class Method { kCmf, kPca, kLpca };
const char* method_name(Method m);

struct CompressOptions {
  Method method = Method::kCmf;
  int clusters = 256;     // cmf: maps per factor; lpca: clusters
  int components = 8;     // pca, lpca
  int h_resolution = 14;  // cmf: H parabolic map side
  bool divide_by_hd = false;  // cmf: divide by the rank-1 H D, store D too (4 factors)
  bool refine_als = true;     // cmf: refine H, U, V by least squares on the product (false: the plain SVD of A / H)
  // cmf: no decoded value of a texel may exceed this multiple of the texel's peak, whichever
  // V cluster it gets (compress.cpp, pass 2). 4 leaves dry asphalt as it was and ends the wet
  // blow-up (docs/benchmarks.md); 1.1 holds every value within 10 % of the peak.
  double max_overshoot = 4.0;
  // cmf: k-means distances on factor^(1/p); 1 is plain k-means, 2 the Hellinger distance. 3
  // halves the wet BTF's relative error against plain k-means and leaves dry as it was
  // (docs/benchmarks.md).
  double cluster_power = 3.0;
  int kmeans_iterations = 10;
  int lpca_iterations = 4;
  int lpca_sample_texels = 4096;  // texels kept in memory to fit local PCA
  // A source with a water layer: the layer's visibility goes along as its mean over the texels
  // plus this many principal components with 8-bit coefficients (water_layer.hpp; rank against
  // error in docs/benchmarks.md).
  int water_rank = 2;
  bool water_rank_given = false;  // asked for explicitly: a source without a layer is an error
  uint64_t seed = 1;
  std::function<void(const std::string& stage, double done, double total)> progress;
};

// A compressed BTF in memory: named sections (raw little-endian arrays) and a JSON header.
struct Compressed {
  Method method = Method::kCmf;
  int width = 0, height = 0;
  std::vector<Direction> lights, views;
  std::string params_json = "{}";  // method parameters and measured figures
  struct Section {
    std::string name, type;  // type: u8, u16, f16, f32
    std::vector<int> shape;
    std::vector<uint8_t> bytes;
  };
  std::vector<Section> sections;
  const Section* section(const std::string& name) const;
};

Result<Compressed> compress(const std::string& in_path, const CompressOptions& options);

// The water layer a .btfc carries (sections water_mean, water_basis, water_coef_range,
// water_coef; its parameters under "water" in the JSON), checked against the BTF's size;
// nullopt without one.
Result<std::optional<CompressedWater>> water_of(const Compressed& c);

Result<void> write_btfc(const std::string& path, const Compressed& c);
Result<Compressed> read_btfc(const std::string& path);
uint64_t btfc_payload_bytes(const Compressed& c);  // sum of section sizes

// A cmf file's tables as a decoder reads them (the CPU Decoder and the renderer's upload),
// checked against each other: every texel's cluster ids exist, every section has its size.
// The pointers point into the Compressed, which must outlive this.
struct CmfTables {
  size_t texels = 0, kh = 0, ku = 0, kv = 0, kd = 0, lights = 0, views = 0;
  int R = 0;        // H (and D) parabolic map side
  bool hd = false;  // a D factor (divide_by_hd)
  double scale_log_lo = 0, scale_log_hi = 1;
  std::vector<uint16_t> index;  // [texel][factors()]: H, U, V (, D) cluster ids
  const uint16_t* scale = nullptr;  // [texel]: 0 = black, else log scale in (scale_log_lo, scale_log_hi)
  const uint8_t *hmaps = nullptr, *utab = nullptr, *vtab = nullptr, *dmaps = nullptr;  // [cluster][cell or sample][3]
  const float *hsc = nullptr, *usc = nullptr, *vsc = nullptr, *dsc = nullptr;           // [cluster]
  std::vector<int> hcell, dcell;  // [light][view]: the GSHD cells of each sample pair
  size_t factors() const { return hd ? 4 : 3; }
  // s = exp(lo + (s16 - 1) / 65534 (hi - lo)), computed in double and rounded to float.
  float texel_scale(uint16_t s16) const;
  // A texel's whole factor k = s h_scale u_scale v_scale / 255^3 in float (0 for a black texel):
  // a decoded value is k H U V with the three factors' bytes (times D d_scale / 255 with D).
  float texel_factor(size_t texel) const;
};
Result<CmfTables> cmf_tables(const Compressed& c);

// Decoding with the shader's arithmetic. For cmf any directions work (parabolic lookups);
// pca and lpca are defined on the sampled directions, so the nearest sample is used.
class Decoder {
 public:
  static Result<std::unique_ptr<Decoder>> create(const Compressed& c);
  virtual ~Decoder() = default;
  // RGB of texel (x, y) for sample directions (light index, view index).
  virtual void sample(size_t texel, size_t light, size_t view, float rgb[3]) const = 0;
};

// Directions between the samples (a renderer asks for every direction): weights of the
// sampled directions nearest a query, by modified Shepard interpolation over the kNearest
// nearest in angle: w_i = (1/a_i - 1/a_k)+ normalised, a_i the angle to the i-th nearest, a_k
// to the k-th. It gives a sample's own value at its direction (a_1 = 0), and is continuous as a
// direction sweeps (a direction enters or leaves the set with weight 0). Measured against
// nearest-sample lookup on held-out directions (btf eval --held-out; docs/benchmarks.md).
class DirectionInterpolator {
 public:
  static constexpr int kNearest = 4;
  explicit DirectionInterpolator(const std::vector<Direction>& samples);
  struct Weights {
    int count = 0;
    std::array<uint32_t, kNearest - 1> index{};
    std::array<float, kNearest - 1> weight{};
  };
  Weights weights(const glm::dvec3& direction) const;  // unit vector in the (t, b, n) frame
  Weights nearest(const glm::dvec3& direction) const;  // the nearest sample alone
 private:
  std::vector<glm::dvec3> dirs_;
};
// The decoded value of a texel for directions between the samples.
void sample_between(const Decoder& d, const DirectionInterpolator& lights, const DirectionInterpolator& views, size_t texel,
                    const glm::dvec3& wi, const glm::dvec3& wo, float rgb[3], bool nearest_only = false);

// Error of a compressed BTF against its source, by streaming the source.
struct ErrorReport {
  double rmse = 0, psnr_db = 0, max_abs = 0, peak = 0;
  double max_decoded = 0;   // the largest decoded value (against `peak`, the source's, and `target_peak`)
  double target_peak = 0;   // the reference's largest value (the source's without one)
  double rmse_grazing = 0;  // samples with theta_i or theta_o >= 60 deg
  std::vector<double> rmse_by_theta_i, rmse_by_theta_o, thetas;  // per elevation ring
  double decode_ns_per_sample = 0;
  // Against the target: the reference when one is given (the same material converged), else
  // the source. The primary figure is rel_rmse against a reference: relative per light-view
  // pair, so the 1 % of mirror pairs that hold almost all of a wet BTF's energy do not hide the
  // other 99 %, and against a converged BTF, so fitting the input's Monte Carlo noise earns
  // nothing (docs/benchmarks.md).
  double rel_rmse = 0;             // RMS over pairs of ||err|| / ||target|| (texels x channels)
  double rmse_mirror = 0;          // RMSE over the mirror pairs (light and view mirrored)
  size_t mirror_pairs = 0;
  double rmse_vs_target = 0;       // RMSE against the target
  double rel_err_above_floor = 0;  // mean |err| / target where the target >= rel_floor
  double rel_floor = 0;            // 1 % of the target's mean
  double noise_floor = -1;         // RMS(source - reference): the input's own noise; -1 without a reference
  double rel_noise_floor = -1;     // the same per pair, as rel_rmse: what the source itself scores
  std::string reference;
  // With a water layer, every figure above is of the total B + W B_water (what a renderer shows)
  // under the acquisition's source, and these say how the two parts fare alone:
  bool water_layer = false;
  double rel_rmse_btf = -1;    // rel_rmse of the BTF without the layer (-1: the target has no split to compare)
  double water_rmse = -1;      // RMS error of the decoded visibility W against the target's
  double water_noise = -1;     // RMS of the source's W against the reference's (-1 without both)
  uint64_t water_bytes = 0;    // what the layer adds to the .btfc
};
Result<ErrorReport> evaluate(const std::string& btf_path, const Compressed& c, const std::string& reference_path = "");

// Unseen directions: the compressed BTF decoded, through DirectionInterpolator, at the
// directions of another acquisition of the same material and size (say a UBO2014 or regular
// synth), against its values; and the same with nearest-sample lookup, for scale.
struct HeldOutReport {
  std::string file;
  double rmse = 0, rel_rmse = 0;                  // interpolated
  double rmse_nearest = 0, rel_rmse_nearest = 0;  // nearest sample
  size_t lights = 0, views = 0;
};
Result<HeldOutReport> evaluate_held_out(const std::string& held_out_btf, const Compressed& c);

}  // namespace roadlux::btf
