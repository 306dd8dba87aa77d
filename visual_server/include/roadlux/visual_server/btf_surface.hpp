#pragma once
// What a BTF surface needs on the CPU before the shader (btf.glsl) can decode it: the direction
// candidates its interpolation reads, the quadrature of the sky integral per light cluster, the
// dry/wet blend weight, and the water lobe's parameters. Pure CPU, unit-tested without GL; the
// upload is BtfMaterial's (passes/btf_material.cpp).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "roadlux/btf/compress.hpp"
#include "roadlux/btf/sampling.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"

namespace roadlux::visual_server {

// Direction interpolation in the shader: btf::DirectionInterpolator's modified Shepard weights
// over the 4 nearest samples, with candidates read from a parabolic map instead of a scan over
// every sample. Cell (i, j) of the side x side map covers p = (x, y) / (1 + z) in
// [-1 + 2i/side, -1 + 2(i+1)/side) x ...; it holds the kDirectionCandidates samples nearest its
// centre by angle. The shader takes the 4 of them nearest the query itself and weighs those as
// the CPU does: a sample's own direction gets weight 1, and the result is the CPU's wherever the
// cell's candidates hold the query's true 4 nearest. With 4 candidates a cell that failed in
// 8 to 12 % of random directions (the 4th nearest enters every weight); with 8 it held at all
// of 20000 (btf_surface_test). 128 cells a side: 1.8 to 3.6 deg, against 15 deg
// between UBO2003 samples.
inline constexpr int kDirectionLookupSide = 128;
inline constexpr int kDirectionCandidates = 8;
std::vector<uint16_t> direction_candidates(const std::vector<btf::Direction>& samples, int side = kDirectionLookupSide);
// The cell of a unit direction (z clamped to >= 0), as the shader computes it.
std::array<int, 2> direction_cell(const glm::dvec3& d, int side = kDirectionLookupSide);
// The weights the shader computes from a cell's kDirectionCandidates candidates: the 4 nearest
// the direction; one within 1e-6 rad gets weight 1; else w_i = (1/a_i - 1/a_4)+ normalised over
// the 3 nearest.
btf::DirectionInterpolator::Weights candidate_weights(const std::vector<btf::Direction>& samples, const uint16_t* candidates,
                                                      const glm::dvec3& d);

// The sky's light on a BTF, exact over the sampled lights at one row of a table: L_sky(x, wo) =
// sum_l B(x, wl, wo) L(wl) dw_l with B = k H_j(h(wl, wo)) U_k(wl) V(wo), so
//   L_sky = k V(wo) T_jk(wo),  T_jk(v) = sum_l H_j(h(wl, v)) U_k(wl) w_l,
// one row T_jk for each (H, U) cluster pair a texel of the set uses (the coarse levels reuse
// level 0's triples). Tabulated per unit sky illuminance, once for a material (the sky model's
// shape does not change; its rgb illuminance is the frame block's sky_E): a pixel reads the
// pair's row and 3 view samples of it. (The first version took H and U apart, k V Hbar_j S_k:
// within 4 % on a 16 x 16 asphalt, but on the shipped 128 x 128 one at k = 64 it put 7 times
// the sky's light on the day view's road, where U and H correlate over the sky.)
// w_l: a product quadrature over the samples' elevation rings (band edges half way between
// rings, the last ring reaching the horizon), w_l = integral of L(theta) cos(theta) over the
// ring's band / (azimuths x cos(theta_l)), L the sky model per lux of horizontal illuminance;
// so a Lambertian BTF (B = rho cos(theta) / pi) gives rho E_sky / pi exactly, where the plain
// ring rule (w_l L(theta_l)) is 1.4 % low under this sky's horizon brightening.
std::vector<double> sky_quadrature_weights(const std::vector<btf::Direction>& samples);
// T_jk for every (H, U) pair the set's texels use, in the factors' 8-bit units (the clusters'
// scales stay in the texel's factor k). row[j * ku + k]: the pair's row, kNoSkyRow for a pair no
// texel uses; values: RGBA32F [row][view].
inline constexpr uint32_t kNoSkyRow = 0xffffffffu;
// The most GPU memory a set's sky table may take (load_btf_surface refuses a file beyond it):
// 64 MiB, 51 000 pairs at 81 views; the shipped asphalt at k = 64 uses at most 4 096.
inline constexpr uint64_t kMaxBtfSkyTableBytes = uint64_t{64} << 20;
struct BtfSkyTable {
  std::vector<uint32_t> row;
  std::vector<float> values;
  size_t rows = 0;
};
BtfSkyTable btf_sky_table(const btf::CmfTables& t, const std::vector<btf::Direction>& lights);
// Its size on the GPU (rows x views x 16 B), counted without building it.
uint64_t btf_sky_table_bytes(const btf::CmfTables& t);
// The sky model's luminance at elevation cosine mu (common.glsl sky_luminance), per unit E_sky.
double sky_luminance_per_lux(double mu);

// How wet the road looks (docs/formats.md#btf-surfaces): 0 dry, 1 the wet BTF alone.
//   dry (or unspecified) surface: 0;
//   wet surface with film depth d: w = w_damp + (1 - w_damp) min(1, d / d_full),
// w_damp = 0.25 (a wet road with no standing film is damp: part of the way to the wet BTF's
// darkening). Continuous and monotone in d; d_full is the scene's full_wet_film_mm. The shader
// draws (1 - w) B_dry + w (B_wet + W B_water): both BTFs (BTF_BLEND) only for 0 < w < 1.
inline constexpr double kDampWetWeight = 0.25;
double wet_weight(const Wetness& w, double full_wet_film_mm);

// The water lobe of a lamp seen as a disc: its angular radius at distance d is r / d, with r
// the radius of a headlamp's exit face.
inline constexpr double kLampExitRadiusM = 0.04;

// How the shader reads a set. cmf is the seed paper's material; PCA over the whole BTF (a .btfc
// of btf compress --method pca, at most kMaxBtfPcaComponents components) is drawn factored
// (BTF_FACTORED, BTF_WET_FACTORED: the shipped scene's road), or, dry, per sample pair; the
// uncompressed BTF (a .btf, every sample pair a texel of an RGBA16F array) is a measurement
// path for the dry role (bench btf-render's error against frame time).
enum class BtfSetMethod { kCmf, kPca, kRaw };
const char* btf_set_method_name(BtfSetMethod m);  // "cmf", "pca", "raw"

// One BTF as the renderer holds it on the CPU: the file, its tables (pointing into it), its
// water layer. Not copyable: the tables point into the file's sections.
struct BtfSet {
  std::string path;
  BtfSetMethod method = BtfSetMethod::kCmf;
  btf::Compressed file;   // raw: its size and directions only, no sections
  btf::CmfTables tables;  // cmf only
  std::vector<uint16_t> raw;  // raw: the values as half floats, [texel][light][view][rgb]
  int components = 0;         // pca: the basis's components
  std::optional<btf::CompressedWater> water;
  uint64_t payload_bytes = 0;   // the file's payload (its sections; raw: the values as half floats)
  BtfSet() = default;
  BtfSet(const BtfSet&) = delete;
  BtfSet& operator=(const BtfSet&) = delete;
};
// A surface's dry and wet sets, checked for the renderer: cmf without a D factor (the shader
// multiplies H U V) or pca, a water layer of rank <= 4 on the wet set only, at most
// kMaxBtfSamples samples, the same tile size for both (the scene's tile_m, else the files'
// provenance tile_size_m). The dry set may also be raw (a .btf): a measurement path.
struct BtfSurfaceData {
  std::string slot;  // "asphalt", ...
  std::unique_ptr<BtfSet> dry, wet;
  double tile_along_m = 0, tile_across_m = 0;
  double full_wet_film_mm = 1;
};
inline constexpr int kMaxBtfWaterRank = 4;
// A raw set's texels times its sample pairs: 64 x 64 texels at 81 x 81 pairs (215 MB of RGBA16F
// on the GPU with its mip levels 287 MB); a larger one is refused before it is read.
inline constexpr uint64_t kMaxBtfRawValues = uint64_t{64} * 64 * 81 * 81;
// A pca set's components (its shader sums them at every sample pair: 16 is the sweep's largest).
inline constexpr int kMaxBtfPcaComponents = 16;
// Light and view samples a set may have: the shader holds their directions in a uniform block
// (4 x 160 vec4, 10 KiB of the 16 KiB every GL allows). UBO2003 has 81, UBO2014 151.
inline constexpr int kMaxBtfSamples = 160;
// Texels a set may have (its index texture and mip pyramid: 16 B a texel on the GPU).
inline constexpr uint64_t kMaxBtfTexels = 1024 * 1024;
// The mip pyramid's build holds at most this many floats of block means (64 MiB).
inline constexpr size_t kPyramidFloats = size_t{16} << 20;
// Mip-mapping a cmf BTF (the seed paper's stated limitation: index maps cannot be averaged).
// Level l is the box filter of level l - 1 (2 x 2 texels, the last level 1 x 1: the material's
// BRDF). Each texel of a level keeps the tables of level 0: it is represented by one of its 4
// children's (H, U, V) cluster triples with the factor k refitted, by least squares on a fixed set
// of sample pairs, to the block's true mean; the child chosen is the one whose refitted product
// is nearest that mean. Each pair is weighted by 1 / its mean square over the texels (relative
// error), so the stones' glints do not decide k for every other direction. The true means are carried up the pyramid (each level's mean is the mean
// of its children's), so every level is measured against the box-filtered BTF, not against the
// level below's representation. The water layer's coefficients average exactly (W is linear in
// them before its clamp) and are rounded to their 8-bit codes.
struct BtfPyramid {
  struct Level {
    int width = 0, height = 0;
    std::vector<uint32_t> index;     // RGBA32UI texels as the shader reads them: H, U, V, float bits of k
    std::vector<uint8_t> water;      // RGBA8UI water codes (empty without a layer)
    std::vector<float> albedo;       // RGBA32F: the projection's a per channel (below)
    double rel_error = 0;            // RMS over the level's texels of ||rep - mean|| / ||mean||, pairs weighted as the fit
    double proj_error = 0;           // the same for the projection a B
  };
  std::vector<Level> levels;         // levels[0] is the file's own
  size_t pairs = 0;                  // sample pairs the fit and the errors use
  // The projected representation of a coarse texel: B(x, l, v) ~ a(x) B(l, v), B the material's
  // mean ABRDF (btf_mean_abrdf: the exact box filter of level 0 over every texel, the 1 x 1
  // level) and a per channel the texel's mean over the fit's pairs divided by B's. a is linear
  // in the texel's values, so a coarse texel's a is its children's mean, the mean of a over the
  // whole tile is 1 and no level loses or gains light on average (the refitted triples lose 3 %
  // of it on the day view: bench btf-render --mip). It holds no direction
  // dependence of its own, so it is used from first_projected up: the first level from which
  // every level's proj_error is at most its rel_error (levels.size(): never).
  std::vector<float> brdf;           // RGBA32F [light][view]
  int first_projected = 0;
};
// The mean over a cmf set's texels of its decoded values at every sample pair, in 1/sr,
// RGBA32F [light][view] (rgb; a 0).
std::vector<float> btf_mean_abrdf(const BtfSet& set);
// No visible repetition: each tile instance (integer tile coordinates ix, iy of the surface's uv)
// is shifted by a random whole number of texels, the same every frame (a hash of the tile's
// coordinates), so a texel of instance (ix, iy) at place w in [0, 1)^2 shows the BTF at
// fract(w + offset). Translations only: a rotated or mirrored instance would turn the BTF's
// frame, so the sun's interpolation weights, now formed once a vertex, would have to be formed
// once a pixel (45 ms a 1280x1024 frame on llvmpipe), and the seams it leaves are the same. The
// shader's twin: btf.glsl btf_tile_offset.
glm::dvec2 btf_tile_offset(int ix, int iy, int width, int height);
// The measure of repetition: the normalised autocorrelation of a w x h image's luminance (rgb,
// linear) at a lag of `lag` pixels, the mean of along x and along y; 1 for an image periodic with
// that period, near 0 for one without.
double luminance_autocorrelation(const std::vector<float>& rgb, int w, int h, int lag);

// How a BTF surface picks its mip level: trilinear between the two nearest (the default), the
// nearest level alone, or level 0 always (the seed paper's renderer; for measuring).
enum class BtfFilter { kNone = 0, kNearestLevel = 1, kTrilinear = 2 };
// `pairs`: how many (light, view) sample pairs, spread over all of them, the fits use (fewer for
// a large BTF, so that the build stays within kPyramidFloats; BtfPyramid::pairs says how many).
BtfPyramid build_btf_pyramid(const BtfSet& set, size_t pairs = 729);

// The dense sets' mip levels: box filters of level 0 over 2^level x 2^level texels (the last
// block of a row or column reaching the edge), exact for both (a raw BTF's mean is its box
// filter; PCA is linear in its coefficients, up to the decoder's clamp at 0). Level sizes are
// max(1, n >> level), as GL's. A raw set is square with a power-of-two side.
int btf_dense_levels(const BtfSet& set);
// raw: level `level` as the shader's RGBA16F array: layer = light sample, row = view * h + y (h
// the level's height), column = x.
std::vector<uint16_t> btf_raw_level(const BtfSet& set, int level);
// raw: the sky's light per unit sky illuminance, sum_l B(x, l, v) w_l (sky_quadrature_weights),
// RGBA32F in the layout of one layer of btf_raw_level.
std::vector<float> btf_raw_sky_level(const BtfSet& set, int level);
// pca: the coefficients of level `level`, RGBA32F layers of 4 components each: [layer][y][x][4].
std::vector<float> btf_pca_coef_level(const BtfSet& set, int level);
// pca: the basis as an RGBA32F array, [component][light][view][4]; and the sky's light of each
// component, sum_l basis_c(l, v) w_l, RGBA32F [component][view][4].
std::vector<float> btf_pca_basis(const BtfSet& set);
std::vector<float> btf_pca_sky(const BtfSet& set);
// A dense wet set's water codes at level `level` (RGBA8UI [y][x][4], ranks past the layer's 0):
// each the mean of level 0's codes over the level's block, rounded to the nearest (W is linear
// in the codes, so the level's W is the block's mean W within half a code step).
std::vector<uint8_t> btf_dense_water_level(const BtfSet& set, int level);

// The textured Phong baseline's albedo map of a set: rho(x) = pi B(x, l_n, v_n) per channel,
// l_n and v_n the light and view samples nearest the normal (rho for a Lambertian BTF: B = rho
// cos(theta_i) / pi), RGBA32F [y][x][4], clamped to [0, 1].
std::vector<float> btf_albedo_map(const BtfSet& set);

// Reads and checks the files (paths "roadlux:..." from the shipped resources). Errors name the
// scene key (materials.SLOT.btf.dry) and the file.
Result<BtfSurfaceData> load_btf_surface(const scenarios::BtfSurface& s, const std::string& slot);

}  // namespace roadlux::visual_server
