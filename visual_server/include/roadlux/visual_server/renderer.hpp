#pragma once
// The renderer: runs the passes (road, sky and ground, tone map; fog inside the first two) for a FrameInputs into an
// HDR float target in cd/m2 per linear Rec.709 channel; tone mapping only for display and PNG.
// Needs a current GL 4.5 context.

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/visual_server/btf_surface.hpp"
#include "roadlux/visual_server/frame_inputs.hpp"
#include "roadlux/visual_server/variant.hpp"
#include "roadlux/visual_server/vehicle_lamps.hpp"

namespace roadlux::visual_server {

using scenarios::SceneDescription;

struct FrameTiming {
  double cpu_ms = 0;  // submit time, plus the wait when `finish` was asked
};

struct PassTiming {
  std::string name;   // "road", "sky", "tonemap"
  double gpu_ms = 0;  // median over the last frames that ran the pass (timer queries)
  size_t frames = 0;
};

struct ProgramTiming {
  std::string name;  // shader files
  Variant variant;
  double compile_ms = 0;
};

class Renderer {
 public:
  static Result<std::unique_ptr<Renderer>> create(int width, int height, const SceneDescription& scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Uploads the road tiles and compiles ahead every program the scene can reach (with and
  // without fog), so that a state that switches variant never waits for a compile. On error
  // the previous scene stays.
  Result<void> set_scene(const SceneDescription& scene);
  const SceneDescription& scene() const;
  // Uploads the intensity tables of every photometry of the lamps (when their version
  // changed); FrameInputs::lamps[].layer indexes them.
  void set_lamps(const VehicleLamps& lamps);
  // The lamps' tile lists (lamp_tiles.hpp): a lamp is left out of the tiles where its
  // luminance bound is below cd_m2 (kDefaultLampCullCdM2 unless set; 0: every lamp on every
  // pixel). The last frame's (tile, lamp) pairs evaluated, as a fraction of the tiles that can
  // show the road or the ground x lamps.
  void set_lamp_cull_threshold(double cd_m2);
  double lamp_tile_fraction() const;
  double lamp_tile_cpu_ms() const;  // the last frame's lists, CPU time
  // Samples a lamp in the ego beams' airlight march (HEADLAMP_AIRLIGHT), 1...256.
  static constexpr int kDefaultAirlightSamples = 40;
  void set_airlight_samples(int samples);
  int airlight_samples() const;
  // The march's target: width x height texels spanning the frame (1 to the frame's size each
  // way). By default kAirlightRows rows and a quarter as many texels a pixel across (the same
  // angular resolution at every frame size: 40 x 128 at 1280 x 1024). The airlight changes
  // faster up the frame (the beams' cut-off, the horizon) than across it: `roadlux bench fog`
  // measured 40 x 128 with 40 samples at a lower median and p95 error than 80 x 64 (as many
  // texels) with 32, and a GL test checks that it loses less to the upsampling
  // (docs/benchmarks.md).
  static constexpr int kAirlightRows = 128;
  static constexpr int kAirlightColumnsPerRow = 4;  // pixels a texel spans across, over those up
  static std::pair<int, int> default_airlight_target(int width, int height);
  void set_airlight_target(int width, int height);
  std::pair<int, int> airlight_target() const;

  // Draws one frame into the HDR target; with finish = true waits for the GPU.
  Result<FrameTiming> render(const FrameInputs& inputs, bool finish = true);
  // Tests and benchmarks: view and lighting given directly (see frame_inputs()).
  FrameTiming render(const View& view, const Lighting& lighting, bool finish = true);

  // The last frame's glare sources as JSON: per source (largest E_eye first) vehicle and lamp,
  // E_eye (lx), distance, angle from the view axis, visible (its pixel's depth read back), and
  // the CIE 146 veil it adds at the view centre; their sum. Reads the depth buffer back.
  std::string glare_report_json() const;
  // Linear luminance, top row first, width*height*3 floats, cd/m2. (It first blends into the
  // HDR colour what the frame left for the tone map to add: the airlight and the glare veil's
  // far part.)
  std::vector<float> read_linear_rgb();
  // Tone-mapped sRGB, top row first, width*height*4 bytes.
  std::vector<uint8_t> read_display_rgba8();
  // Tone-maps into the default framebuffer (window mode).
  void present(int framebuffer_width, int framebuffer_height);
  // Tone-maps into the offscreen display target without reading it back: the displayed frame's
  // last pass, for benchmarks (its time is the pass timer's "tonemap"). With finish = true waits
  // for the GPU.
  Result<FrameTiming> display(bool finish = true);

  // The variant bits this renderer draws today; FrameInputs may ask for more (HEADLAMPS,
  // GLARE, BTF come with the later passes), which are dropped.
  static Variant implemented_bits();
  Variant last_variant() const;
  std::vector<PassTiming> pass_timings() const;
  void reset_timings();
  // How pass times are taken: timer queries on a GPU; glFinish around each pass on llvmpipe,
  // whose queries do not cover its deferred rasterisation.
  const char* timer_method() const;
  // Benchmarks: with serialized = true every pass is bracketed by glFinish (exact per-pass CPU
  // time on llvmpipe, at the cost of the overlap between passes); false restores the default.
  void set_serialized_pass_timing(bool serialized);
  std::vector<ProgramTiming> program_timings() const;
  // The benchmark references, timed like passes: a flat colour and one full-screen Phong pass.
  enum class Reference { kFlat, kFullscreenShading };
  static constexpr int kDefaultBtfFactorScale = 8;
  Result<FrameTiming> render_reference(Reference which, bool finish = true);
  std::vector<PassTiming> reference_timings() const;

  int width() const;
  int height() const;
  double exposure() const;
  size_t road_vertex_count() const;
  // The BTF surfaces' mip filter (trilinear unless set).
  void set_btf_filter(BtfFilter f);
  // Random offsets of the BTF tile instances (btf_tile_offset; on unless set off).
  void set_btf_random_tiling(bool on);
  // Draw every BTF surface as the textured Phong baseline (PHONG_TEXTURED: its albedo map with
  // the slot's Phong specular) instead of its BTF; off unless set. For measuring.
  void set_btf_textured_phong(bool on);
  // The BTF surfaces' projected coarse mip levels (btf_surface.hpp BtfPyramid; on unless set
  // off: then every level is a cluster triple). For measuring.
  void set_btf_projection(bool on);
  // PCA dry sets: drawn factored (BTF_FACTORED, btf.glsl) with their angular factors formed at
  // 1/scale of the resolution (kDefaultBtfFactorScale unless set; 1 forms them per pixel), or,
  // at 0, decoded per pixel and per sample pair as btf::PcaDecoder does (with its clamp at 0).
  void set_btf_factor_scale(int scale);
  // The BTF sets in GPU memory, one line each ("asphalt: dry PATH (N B in the file, M B on the GPU, ...)").
  std::vector<std::string> materials_uploaded() const;
  size_t tiles_drawn() const;  // road tiles in view in the last frame
  // Road tiles in the frustum whose screen rectangle is below `px` pixels are left out (the
  // ground plane shows there; kDefaultSubpixelTileCullPx = 1 unless set; 0 draws every tile in the
  // frustum); how many the last frame left out.
  void set_subpixel_tile_cull(double px);
  size_t tiles_subpixel() const;

 private:
  Renderer();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace roadlux::visual_server
