// A road surface with a BTF material (btf.glsl): the dry set, the wet set or both blended.
in vec3 v_eye_position;
in vec2 v_uv;
in vec2 v_tangent;
// The sun's weights per set, per triangle (surface_btf.vert).
flat in ivec3 v_sun_index[2];
flat in vec3 v_sun_weight[2];

layout(location = 0) out vec4 out_luminance;  // cd/m2 per linear Rec.709 channel

// The sun's angular radius (the water lobe's source), rad.
const float kSunRadiusRad = 0.004653;

#if defined(ROADLUX_BTF_FACTORED) || defined(ROADLUX_BTF_WET_FACTORED)
// Gamma at 1/factor_scale of the resolution (btf_factor.frag), copied from its layers into a
// buffer, texel (x, y) of layer l at (l h + y) w + x for the layers' size (w, h) = factor_size:
// on llvmpipe 3 buffer loads cost 2 ms less a 1280x1024 frame than 3 texel fetches. Set by the
// road pass (RoadPass::draw_factors); every factored set of the frame shares the buffer, each
// from its first layer.
layout(std430, binding = 4) readonly buffer BtfFactors { vec4 btf_factors[]; };
layout(location = 0) uniform int factor_scale;
layout(location = 1) uniform ivec2 factor_size;
layout(location = 2) uniform int factor_base;      // the dry set's first layer
layout(location = 3) uniform int factor_base_wet;  // the wet set's
layout(location = 4) uniform int factor_water;     // the wet set's water layers (btf_factor.frag out_water)
// The coefficients' halves (BtfMaterial::upload_dense): level l's texel (x, y) of group g at
// coef_level[l] + (g h_l + y) w_l + x, 4 halves a texel. Read as buffer loads at btf_footprint's
// two texels, as every other path reads its texels: a filtered fetch of the texture cost 1-2 ms
// more of a 1280x1024 frame on llvmpipe. The dry set's at binding 5, the wet set's at 10.
#ifdef ROADLUX_BTF_FACTORED
layout(std430, binding = 5) readonly buffer BtfCoef {
  uint coef_level[16];
  uvec2 coef[];
} btf0_coef_buffer;
#endif
#ifdef ROADLUX_BTF_WET_FACTORED
layout(std430, binding = 10) readonly buffer BtfCoefWet {
  uint coef_level[16];
  uvec2 coef[];
} btf1_coef_buffer;
#endif
// set: a constant at every call, so each call reads one buffer.
vec4 factored_coef(int set, ivec3 x, int g) {
  ivec2 n = max(ivec2(btf_dims[set].xy + 0.5) >> x.z, ivec2(1));
  uint at = uint((g * n.y + x.y) * n.x + x.x);
  uvec2 q = uvec2(0u);
#ifdef ROADLUX_BTF_FACTORED
  if (set == 0) q = btf0_coef_buffer.coef[btf0_coef_buffer.coef_level[x.z] + at];
#endif
#ifdef ROADLUX_BTF_WET_FACTORED
  if (set == 1) q = btf1_coef_buffer.coef[btf1_coef_buffer.coef_level[x.z] + at];
#endif
  return vec4(unpackHalf2x16(q.x), unpackHalf2x16(q.y));
}
// The pixel's texel of the factors' pass, x, and the layers' plane, y (a layer's texel at
// layer * y + x): one that pass wrote (RoadPass::draw_factors draws an outline band 0.75 texels
// wide a side), so no search and no test.
ivec2 factor_texel() {
  ivec2 at = min(ivec2(gl_FragCoord.xy) / max(factor_scale, 1), factor_size - 1);
  return ivec2(at.y * factor_size.x + at.x, factor_size.x * factor_size.y);
}
// Gamma of the factors' layer `layer` (3 layers from it, one a channel) at the pixel's texel
// tp (factor_texel) against a texel's 4 coefficients a.
vec3 factor_sum(vec4 a, int layer, ivec2 tp) {
  int i = layer * tp.y + tp.x;
  return vec3(dot(a, btf_factors[i]), dot(a, btf_factors[i + tp.y]), dot(a, btf_factors[i + 2 * tp.y]));
}
#ifdef ROADLUX_BTF_WET_FACTORED
// The wet set's water codes at a texel: the plane after its coefficients' groups
// (BtfMaterial::upload_dense), 4 codes in a uint.
uvec4 factored_water_codes(ivec3 x) {
  ivec2 n = max(ivec2(btf_dims[1].xy + 0.5) >> x.z, ivec2(1));
  int groups = (int(btf_dims[1].w + 0.5) + 3) / 4;
  uint q = btf1_coef_buffer.coef[btf1_coef_buffer.coef_level[x.z] + uint((groups * n.y + x.y) * n.x + x.x)].x;
  return uvec4(q & 255u, (q >> 8u) & 255u, (q >> 16u) & 255u, q >> 24u);
}
#endif
#endif

#ifdef ROADLUX_BTF_DRY
#if defined(ROADLUX_BTF_RAW)
// The uncompressed dry BTF (btf_raw_level): layer = light sample, row = view sample * h + y.
layout(binding = 8) uniform sampler2DArray btf0_raw;
layout(binding = 9) uniform sampler2D btf0_rawsky;  // sum_l B w_l per texel and view, same rows
#elif defined(ROADLUX_BTF_PCA)
// PCA over the whole BTF (btf::PcaDecoder): B = max(sum_c a_c(x) e_c(l, v), 0) per sample pair.
layout(binding = 8) uniform sampler2DArray btf0_coef;   // a_c, 4 a layer
// BTF_FACTORED binds units 9 and 10 in its own layout (btf.glsl: layer 3 g + channel, 4
// components a texel).
layout(binding = 9) uniform sampler2DArray btf0_basis;  // e_c at (view, light), layer c
layout(binding = 10) uniform sampler2D btf0_pcasky;     // sum_l e_c(l, v) w_l at (view, c)
#else
layout(binding = 8) uniform usampler2D btf0_index;
layout(binding = 13) uniform usampler2D btf0_sky;
layout(binding = 14) uniform sampler2DArray btf0_skyh;
layout(binding = 24) uniform sampler2D btf0_albedo;
layout(binding = 25) uniform sampler2D btf0_brdf;
#endif
layout(binding = 12) uniform usampler2DArray btf0_lookup;
#endif
#ifdef ROADLUX_BTF_WET_DECODED
layout(binding = 19) uniform usampler2DArray btf1_lookup;
layout(binding = 22) uniform usampler2D btf1_water_coef;
layout(binding = 23) uniform sampler2D btf1_water_basis;
layout(binding = 15) uniform usampler2D btf1_index;
layout(binding = 20) uniform usampler2D btf1_sky;
layout(binding = 21) uniform sampler2DArray btf1_skyh;
layout(binding = 26) uniform sampler2D btf1_albedo;
layout(binding = 27) uniform sampler2D btf1_brdf;
#endif

// Trilinear between mip levels: a pixel's two texels, at levels floor(lambda) and the next
// (lambda = log2 of the footprint in texels; at level 0 and below, the second has weight 0 and
// the first is the file's own texel).
struct BtfFootprint {
  ivec3 xa, xb;  // texel and level
  float f;       // the share of the coarser level
};

// The levels and texels of the pixel's footprint. The derivatives are of the continuous uv
// (v_uv is not wrapped), so tile seams do not spike it.
BtfFootprint btf_footprint(int set, vec2 st) {
  BtfFootprint p;
  vec2 n = btf_dims[set].xy;
  int levels = int(btf_dims[set].z + 0.5);
  float rho = max(length(dFdx(st) * n), length(dFdy(st) * n));
  float lambda = clamp(log2(max(rho, 1e-6)), 0.0, float(levels - 1));
  // btf_tile.w: 2 trilinear (the default), 1 the nearest level, 0 level 0 only (for measuring).
  if (btf_tile.w < 1.5) lambda = btf_tile.w < 0.5 ? 0.0 : floor(lambda + 0.5);
  int la = int(floor(lambda));
  int lb = min(la + 1, levels - 1);
  p.f = lambda - float(la);
  ivec2 na = max(ivec2(n + 0.5) >> la, ivec2(1)), nb = max(ivec2(n + 0.5) >> lb, ivec2(1));
  vec2 w = fract(st);
  if (btf_options.x > 0.5) w = fract(w + btf_tile_offset(ivec2(floor(st)), ivec2(n + 0.5)));
  p.xa = ivec3(clamp(ivec2(floor(w * vec2(na))), ivec2(0), na - 1), la);
  p.xb = ivec3(clamp(ivec2(floor(w * vec2(nb))), ivec2(0), nb - 1), lb);
  return p;
}

// A cmf set's pixel: the footprint's two texels, each with its k weighted by its share.
struct BtfPixel {
  ivec3 xa, xb;
  float f;
  BtfTexel a, b;
  BtfView va, vb;
};

BtfPixel btf_pixel(usampler2D index, sampler2D albedo, usampler2DArray lookup, int set, vec2 st, vec3 wo) {
  BtfFootprint fp = btf_footprint(set, st);
  BtfPixel p;
  p.xa = fp.xa, p.xb = fp.xb, p.f = fp.f;
  p.a = btf_texel(index, albedo, set, p.xa);
  p.b = btf_texel(index, albedo, set, p.xb);
  p.a.k *= 1.0 - p.f;
  p.b.k *= p.f;
  p.a.a *= 1.0 - p.f;
  p.b.a *= p.f;
  BtfDirs V = btf_weights(lookup, set, 1, wo);
  p.va = btf_view(set, p.a, V);
  p.vb = btf_view(set, p.b, V);
  return p;
}

vec3 btf_decode_pixel(int set, sampler2D brdf, BtfPixel p, BtfDirs L) {
  vec3 B = btf_decode(set, brdf, p.a, L, p.va);
  if (p.f > 0.0) B += btf_decode(set, brdf, p.b, L, p.vb);
  return B;
}

vec3 btf_sky_pixel(usampler2D sky, sampler2DArray skyh, sampler2D brdf, BtfPixel p) {
  return btf_sky(sky, skyh, brdf, p.a, p.va) + btf_sky(sky, skyh, brdf, p.b, p.vb);
}

// The dry set as the frame reads it: DryPixel, dry_pixel, dry_decode (B between the samples for
// light weights L) and dry_sky (the sky's light per pixel), for cmf, raw or pca.
#ifdef ROADLUX_BTF_DRY
#if defined(ROADLUX_BTF_RAW)
struct DryPixel {
  BtfFootprint p;
  BtfDirs V;
};
DryPixel dry_pixel(vec2 st, vec3 wo) { return DryPixel(btf_footprint(0, st), btf_weights(btf0_lookup, 0, 1, wo)); }
int raw_rows(ivec3 x) { return max(int(btf_dims[0].y + 0.5) >> x.z, 1); }
vec3 raw_texel(ivec3 x, BtfDirs L, BtfDirs V) {
  int h = raw_rows(x);
  vec3 acc = vec3(0.0);
  for (int a = 0; a < 3; ++a) {
    if (L.weight[a] <= 0.0) continue;
    for (int b = 0; b < 3; ++b)
      if (V.weight[b] > 0.0) acc += L.weight[a] * V.weight[b] * texelFetch(btf0_raw, ivec3(x.x, V.index[b] * h + x.y, L.index[a]), x.z).rgb;
  }
  return acc;
}
vec3 dry_decode(DryPixel d, BtfDirs L) {
  vec3 B = (1.0 - d.p.f) * raw_texel(d.p.xa, L, d.V);
  if (d.p.f > 0.0) B += d.p.f * raw_texel(d.p.xb, L, d.V);
  return B;
}
vec3 raw_sky(ivec3 x, BtfDirs V) {
  int h = raw_rows(x);
  vec3 acc = vec3(0.0);
  for (int b = 0; b < 3; ++b) acc += V.weight[b] * texelFetch(btf0_rawsky, ivec2(x.x, V.index[b] * h + x.y), x.z).rgb;
  return acc;
}
vec3 dry_sky(DryPixel d) { return ((1.0 - d.p.f) * raw_sky(d.p.xa, d.V) + d.p.f * raw_sky(d.p.xb, d.V)) * sky_E.rgb; }
#elif defined(ROADLUX_BTF_PCA)
struct DryPixel {
  BtfFootprint p;
  BtfDirs V;
  vec4 ca[4], cb[4];  // the two texels' coefficients
};
DryPixel dry_pixel(vec2 st, vec3 wo) {
  DryPixel d;
  d.p = btf_footprint(0, st);
  d.V = btf_weights(btf0_lookup, 0, 1, wo);
  int layers = (int(btf_dims[0].w + 0.5) + 3) / 4;
  for (int i = 0; i < 4; ++i) {
    d.ca[i] = i < layers ? texelFetch(btf0_coef, ivec3(d.p.xa.xy, i), d.p.xa.z) : vec4(0.0);
    d.cb[i] = i < layers && d.p.f > 0.0 ? texelFetch(btf0_coef, ivec3(d.p.xb.xy, i), d.p.xb.z) : vec4(0.0);
  }
  return d;
}
// One sample pair at both texels: each basis fetch serves both, each sum clamped at 0 as the
// CPU decoder clamps it.
vec3 pca_pair(DryPixel d, int l, int v) {
  int k = int(btf_dims[0].w + 0.5);
  vec3 sa = vec3(0.0), sb = vec3(0.0);
  for (int c = 0; c < k; ++c) {
    vec3 e = texelFetch(btf0_basis, ivec3(v, l, c), 0).rgb;
    sa += d.ca[c >> 2][c & 3] * e;
    sb += d.cb[c >> 2][c & 3] * e;
  }
  return (1.0 - d.p.f) * max(sa, vec3(0.0)) + d.p.f * max(sb, vec3(0.0));
}
vec3 dry_decode(DryPixel d, BtfDirs L) {
  vec3 acc = vec3(0.0);
  for (int a = 0; a < 3; ++a) {
    if (L.weight[a] <= 0.0) continue;
    for (int b = 0; b < 3; ++b)
      if (d.V.weight[b] > 0.0) acc += L.weight[a] * d.V.weight[b] * pca_pair(d, L.index[a], d.V.index[b]);
  }
  return acc;
}
// The sky: linear in the coefficients (the per-pair clamp is not applied to the integral).
vec3 dry_sky(DryPixel d) {
  int k = int(btf_dims[0].w + 0.5);
  vec3 acc = vec3(0.0);
  for (int b = 0; b < 3; ++b) {
    if (d.V.weight[b] <= 0.0) continue;
    vec3 s = vec3(0.0);
    for (int c = 0; c < k; ++c)
      s += ((1.0 - d.p.f) * d.ca[c >> 2][c & 3] + d.p.f * d.cb[c >> 2][c & 3]) * texelFetch(btf0_pcasky, ivec2(d.V.index[b], c), 0).rgb;
    acc += d.V.weight[b] * s;
  }
  return acc * sky_E.rgb;
}
#else
#define DryPixel BtfPixel
DryPixel dry_pixel(vec2 st, vec3 wo) { return btf_pixel(btf0_index, btf0_albedo, btf0_lookup, 0, st, wo); }
vec3 dry_decode(DryPixel d, BtfDirs L) { return btf_decode_pixel(0, btf0_brdf, d, L); }
vec3 dry_sky(DryPixel d) { return btf_sky_pixel(btf0_sky, btf0_skyh, btf0_brdf, d); }
#endif
#endif

#if defined(ROADLUX_HEADLAMPS) && defined(ROADLUX_BTF_WET)
// The water layer's reflection of lamp i, B_water W (W the visibility, alpha and ior the lobe's),
// its source the lamp's exit face seen from the pixel (ROADLUX_LAMP_EXIT_RADIUS_M at its distance).
float lamp_water_lobe(int i, vec3 wi, vec3 wo, float W, float alpha, float ior) {
  float lamp_radius = ROADLUX_LAMP_EXIT_RADIUS_M / max(length(lamp_data[4 * i].xyz - v_eye_position), 1e-3);
  return W * water_lobe(wi, wo, alpha, lamp_radius, ior);
}
#endif

#if defined(ROADLUX_BTF_FACTORED) || defined(ROADLUX_BTF_WET_FACTORED)
// A PCA set drawn factored (btf.glsl BTF_FACTORED, BTF_WET_FACTORED): the coefficients a_c of
// the footprint's two texels (the nearest of two levels, blended; or the filter btf_tile.w asks
// for), as every other path reads its texels, against each source's Gamma from the factors'
// pass (factor_scale: its resolution divisor, set by the road pass) from the set's first layer
// `base`, read at the pixel's texel of that pass. There is no per-pixel fallback: llvmpipe runs
// both sides of a branch under a mask, and a fallback never taken cost every pixel its full
// price (the factored road at 240 ms with one, 55 ms without; docs/benchmarks.md). set: 0 dry,
// 1 wet, a constant at each call. For the wet set, `water` (W, the water layer's visibility, and
// the lobe's alpha and ior) adds the water layer's reflection of each lamp into `lamps_water`,
// with the lamp's E formed here once for both (the sun's is added by the caller).
vec3 factored(int set, int base, mat3 to_surface, BtfFootprint fp, vec3 wo, vec3 water, out float lamps_water) {
  lamps_water = 0.0;
  int groups = (int(btf_dims[set].w + 0.5) + 3) / 4;
  ivec2 tp = factor_texel();
  int sources = 1;
#ifdef ROADLUX_HEADLAMPS
  sources += int(lamp_count.x + 0.5);
#endif
  // Loops with uniform bounds (the group count, the lamps): llvmpipe leaves a loop when no
  // lane is left, so these run as often as the set and the frame need (it runs both sides of a
  // branch, and a constant bound with a guard ran all 4 groups' filtered fetches for every set:
  // 55 ms against 41). No array is indexed by them (a lamp's E kept in one cost 140 ms at
  // night): a lamp's E is formed again for each group, so once where c <= 4.
  vec3 L = vec3(0.0);
  for (int g = 0; g < groups; ++g) {
    vec4 a = mix(factored_coef(set, fp.xa, g), factored_coef(set, fp.xb, g), fp.f);
    for (int s = 0; s < sources; ++s) {
      float E = 1.0;
#ifdef ROADLUX_HEADLAMPS
      if (s > 0) {
        vec3 l;
        E = lamp_E_perp(s - 1, v_eye_position, l);
        vec3 wi = to_surface * l;
        E = wi.z > 0.0 ? E : 0.0;
#ifdef ROADLUX_BTF_WET
        if (set == 1 && g == 0) lamps_water += E * lamp_water_lobe(s - 1, wi, wo, water.x, water.y, water.z);
#endif
      }
#endif
      L += E * factor_sum(a, base + 3 * (groups * s + g), tp);
    }
  }
  // PCA's decoder clamps each sample pair at 0; this sum has no pairs to clamp, and where its
  // components cancel (grazing light and view) it may fall below 0: clamped once, here.
  return max(L, vec3(0.0));
}
#endif

#if defined(ROADLUX_BTF_DRY) && defined(ROADLUX_BTF_FACTORED) && defined(ROADLUX_BTF_WET_FACTORED)
// A blended frame's two factored sets at once: (1 - wet) of the dry set and wet of the wet one,
// as two calls of factored() would give them, but with each lamp's E (the intensity lookup and
// the geometry, most of a lamp's price a pixel) formed once for both sets instead of once a set.
// The groups' loop runs over the larger group count; a set with fewer groups reads its last
// group again there, weighted by 0 (a uniform select: no branch).
vec3 factored_blend(mat3 to_surface, BtfFootprint F0, BtfFootprint F1, vec3 wo, vec3 water, float wet, out float lamps_water) {
  lamps_water = 0.0;
  int groups0 = (int(btf_dims[0].w + 0.5) + 3) / 4, groups1 = (int(btf_dims[1].w + 0.5) + 3) / 4;
  ivec2 tp = factor_texel();
  int lamps = 0;
#ifdef ROADLUX_HEADLAMPS
  lamps = int(lamp_count.x + 0.5);
#endif
  vec3 L0 = vec3(0.0), L1 = vec3(0.0);
  for (int g = 0; g < max(groups0, groups1); ++g) {
    int h0 = min(g, groups0 - 1), h1 = min(g, groups1 - 1);
    vec4 a0 = (g < groups0 ? 1.0 : 0.0) * mix(factored_coef(0, F0.xa, h0), factored_coef(0, F0.xb, h0), F0.f);
    vec4 a1 = (g < groups1 ? 1.0 : 0.0) * mix(factored_coef(1, F1.xa, h1), factored_coef(1, F1.xb, h1), F1.f);
    L0 += factor_sum(a0, factor_base + 3 * h0, tp);
    L1 += factor_sum(a1, factor_base_wet + 3 * h1, tp);
#ifdef ROADLUX_HEADLAMPS
    for (int s = 1; s <= lamps; ++s) {
      vec3 l;
      float E = lamp_E_perp(s - 1, v_eye_position, l);
      vec3 wi = to_surface * l;
      E = wi.z > 0.0 ? E : 0.0;
      if (g == 0) lamps_water += E * lamp_water_lobe(s - 1, wi, wo, water.x, water.y, water.z);
      L0 += E * factor_sum(a0, factor_base + 3 * (groups0 * s + h0), tp);
      L1 += E * factor_sum(a1, factor_base_wet + 3 * (groups1 * s + h1), tp);
    }
#endif
  }
  return (1.0 - wet) * max(L0, vec3(0.0)) + wet * max(L1, vec3(0.0));
}
#endif

#ifdef ROADLUX_PHONG_TEXTURED
// The textured Phong baseline: the BTF's albedo map (btf_albedo_map) on the same tiles, with the
// same random tile offsets, filtered trilinear by the hardware from the continuous uv's
// derivatives (so the offsets' seams do not spike the level), shaded as phong.glsl on the level
// road. Unit 8, in place of the dry set.
layout(binding = 8) uniform sampler2D phong_albedo;

void main() {
  float d = length(v_eye_position);
  vec3 v = towards_viewer(v_eye_position);
  vec2 st = v_uv;
  vec2 w = fract(st);
  if (btf_options.x > 0.5) w = fract(w + btf_tile_offset(ivec2(floor(st)), ivec2(btf_dims[0].xy + 0.5)));
  vec4 m0 = vec4(textureGrad(phong_albedo, w, dFdx(st), dFdy(st)).rgb, btf_options.y);
  const vec3 n = vec3(0.0, 0.0, 1.0);
  vec3 L = phong_shade(m0, btf_options.z, n, v);
#ifdef ROADLUX_HEADLAMPS
  L += phong_lamps(m0, btf_options.z, n, v, v_eye_position, every_lamp());
#endif
  out_luminance = vec4(apply_fog(L, d, -v), 1.0);
}
#else
void main() {
  float d = length(v_eye_position);
  vec3 v = towards_viewer(v_eye_position);
  // The surface frame: t along the road, b to its left, n up (the road is level).
  vec2 tc = normalize(v_tangent);
  mat3 to_surface = transpose(mat3(vec3(tc, 0.0), vec3(-tc.y, tc.x, 0.0), vec3(0.0, 0.0, 1.0)));
  vec3 wo = to_surface * v;
  vec3 wi_sun = to_surface * sun_dir.xyz;
#if defined(ROADLUX_BTF_BLEND)
  float wet = btf_water.w;
#elif defined(ROADLUX_BTF_WET)
  float wet = 1.0;
#else
  float wet = 0.0;
#endif
  vec3 L = vec3(0.0);
#if defined(ROADLUX_BTF_DRY) && defined(ROADLUX_BTF_FACTORED) && !defined(ROADLUX_BTF_WET_FACTORED)
  // The factored dry set: every source at once (it has no per-pixel decode to share).
  float no_water;
  L += (1.0 - wet) * factored(0, factor_base, to_surface, btf_footprint(0, v_uv), wo, vec3(0.0), no_water);
#endif
#ifdef ROADLUX_BTF_DRY_DECODED
  DryPixel P0 = dry_pixel(v_uv, wo);
#endif
#ifdef ROADLUX_BTF_WET
#ifdef ROADLUX_BTF_WET_DECODED
  BtfPixel P1 = btf_pixel(btf1_index, btf1_albedo, btf1_lookup, 1, v_uv, wo);
  float W = btf_water.x > 0.5 ? (1.0 - P1.f) * btf_water_visibility(btf1_water_coef, btf1_water_basis, P1.xa, P1.va.dirs) +
                                    P1.f * btf_water_visibility(btf1_water_coef, btf1_water_basis, P1.xb, P1.va.dirs)
                              : 0.0;
#else
  // The factored wet set, as the dry one; the water layer from its view terms formed in the
  // factors' pass (btf_factor.frag out_water), and its reflection below, per pixel.
  BtfFootprint F1 = btf_footprint(1, v_uv);
  ivec2 tp = factor_texel();
  int wi0 = factor_water * tp.y + tp.x;
  vec4 w0 = btf_factors[wi0], w1 = btf_water.x > 4.5 ? btf_factors[wi0 + tp.y] : vec4(0.0);
  float W = btf_water.x > 0.5 ? (1.0 - F1.f) * btf_water_factored(factored_water_codes(F1.xa), w0, w1) +
                                    F1.f * btf_water_factored(factored_water_codes(F1.xb), w0, w1)
                              : 0.0;
  float lamps_water;
#if defined(ROADLUX_BTF_DRY) && defined(ROADLUX_BTF_FACTORED)
  // Blended: both factored sets, each lamp's E formed once for both.
  L += factored_blend(to_surface, btf_footprint(0, v_uv), F1, wo, vec3(W, btf_water.z, btf_water.y), wet, lamps_water);
#else
  L += wet * factored(1, factor_base_wet, to_surface, F1, wo, vec3(W, btf_water.z, btf_water.y), lamps_water);
#endif
  L += vec3(wet * lamps_water);
#endif
  float alpha = btf_water.z, ior = btf_water.y;
#endif
  // The sun: B E_perp, its weights taken per triangle (the sun's direction in the surface frame
  // turns only with the road: 0.6 deg between vertices on a 400 m arc).
  if (wi_sun.z > 0.0) {
    vec3 B = vec3(0.0);
#ifdef ROADLUX_BTF_DRY_DECODED
    B += (1.0 - wet) * dry_decode(P0, BtfDirs(v_sun_index[0], v_sun_weight[0]));
#endif
#ifdef ROADLUX_BTF_WET_DECODED
    B += wet * btf_decode_pixel(1, btf1_brdf, P1, BtfDirs(v_sun_index[1], v_sun_weight[1]));
#endif
#ifdef ROADLUX_BTF_WET
    B += vec3(wet * W * water_lobe(wi_sun, wo, alpha, kSunRadiusRad, ior));
#endif
    L += B * sun_E.rgb;
  }
#ifdef ROADLUX_SKY_AMBIENT
  // The sky: one integral per light cluster; on water, its mirror image.
#ifdef ROADLUX_BTF_DRY_DECODED
  L += (1.0 - wet) * dry_sky(P0);
#endif
#ifdef ROADLUX_BTF_WET_DECODED
  L += wet * btf_sky_pixel(btf1_sky, btf1_skyh, btf1_brdf, P1);
#endif
#ifdef ROADLUX_BTF_WET
  L += wet * W * water_fresnel(wo.z, ior) * sky_luminance(vec3(0.0, 0.0, wo.z));
#endif
#endif
#if defined(ROADLUX_HEADLAMPS) && (defined(ROADLUX_BTF_DRY_DECODED) || defined(ROADLUX_BTF_WET_DECODED))
  // Every lamp: B I / d^2 (lamp_E_perp, with the lamp leg's extinction in fog), for the sets
  // decoded per pixel and the cmf wet set's water layer (a factored set's lamps, and the
  // factored wet set's water layer under them, are summed in factored()).
  int count = int(lamp_count.x + 0.5);
  for (int i = 0; i < count; ++i) {
    vec3 l;
    float E = lamp_E_perp(i, v_eye_position, l);
    vec3 wi = to_surface * l;
    if (wi.z <= 0.0 || E <= 0.0) continue;
    vec3 B = vec3(0.0);
#ifdef ROADLUX_BTF_DRY_DECODED
    B += (1.0 - wet) * dry_decode(P0, btf_weights(btf0_lookup, 0, 0, wi));
#endif
#ifdef ROADLUX_BTF_WET_DECODED
    B += wet * btf_decode_pixel(1, btf1_brdf, P1, btf_weights(btf1_lookup, 1, 0, wi));
    B += vec3(wet * lamp_water_lobe(i, wi, wo, W, alpha, ior));
#endif
    L += B * E;
  }
#endif
  out_luminance = vec4(apply_fog(L, d, -v), 1.0);
}
#endif
