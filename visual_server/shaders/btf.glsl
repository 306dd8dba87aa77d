// The BTF road material (BTF variants): cmf decoded with btf::Decoder's arithmetic
// (btf/src/btfc.cpp CmfDecoder), between the sampled directions with the weights of
// btf::DirectionInterpolator (their candidates from a parabolic map: btf_surface.hpp), lit by the
// sun (B E_perp), the sky (one integral per light cluster, made on the CPU each frame), the
// headlamps (B I / d^2) and, on the wet BTF, the water layer's analytic reflection.
//
// Two texture sets: 0 the dry BTF (units 8..14), 1 the wet one (units 15..23, with its water
// layer). BTF alone draws set 0; BTF_WET set 1; BTF_WET + BTF_BLEND both, mixed by the wet
// weight. A PCA set is drawn factored (BTF_FACTORED dry, BTF_WET_FACTORED wet). Every table
// is an integer or float texture read with texelFetch: no filtering, so the shader sees the
// bytes the CPU decoder multiplies.
#if defined(ROADLUX_BTF) && (!defined(ROADLUX_BTF_WET) || defined(ROADLUX_BTF_BLEND))
#define ROADLUX_BTF_DRY 1
#endif
// The dry set decoded per pixel and per light (every dry path but the factored one).
#if defined(ROADLUX_BTF_DRY) && !defined(ROADLUX_BTF_FACTORED)
#define ROADLUX_BTF_DRY_DECODED 1
#endif
// The wet set decoded per pixel (cmf; a PCA wet set is drawn factored: BTF_WET_FACTORED).
#if defined(ROADLUX_BTF_WET) && !defined(ROADLUX_BTF_WET_FACTORED)
#define ROADLUX_BTF_WET_DECODED 1
#endif
// The set a factors' pass forms (btf_factor.frag, RoadPass::factor_variant): the dry one, or
// the wet one in the wet set's own pass, whose variant has BTF_WET_FACTORED and no dry set.
#if defined(ROADLUX_BTF_WET_FACTORED) && !defined(ROADLUX_BTF_DRY)
#define ROADLUX_FACTOR_SET 1
#else
#define ROADLUX_FACTOR_SET 0
#endif

// The random offset of tile instance t, in tiles (btf_surface.hpp btf_tile_offset: the same
// hash in uint arithmetic, a whole number of texels of an n-texel tile).
vec2 btf_tile_offset(ivec2 t, ivec2 n) {
  uint h = uint(t.x) * 0x8da6b343u ^ uint(t.y) * 0xd8163841u;
  h ^= h >> 13u;
  h *= 0x2c1b3c6du;
  h ^= h >> 12u;
  h *= 0x297a2d39u;
  h ^= h >> 15u;
  uvec2 o = uvec2(h & 0xffffu, h >> 16u) % uvec2(n);
  return vec2(o) / vec2(n);
}

// Sampled directions: the 3 with non-zero weight and their weights.
struct BtfDirs {
  ivec3 index;
  vec3 weight;
};

float btf_angle(vec3 a, vec3 b) { return atan(length(cross(a, b)), dot(a, b)); }

// The weights of the samples near the unit direction d (surface frame, z >= 0), as
// candidate_weights in btf_surface.cpp. lookup: RGBA16UI, 8 candidates a cell in two layers,
// layers 0-1 lights, 2-3 views; the sample directions are the Btf block's btf_dirs. The 4
// nearest are found by their cosines (the same order as their angles) and only those 4 angles
// are computed: on llvmpipe the 8 angles and 8 texture reads of the first version cost 45 ms a
// 1280x1024 frame for each direction interpolated.
BtfDirs btf_weights(usampler2DArray lookup, int set, int row, vec3 d) {
  d.z = max(d.z, 0.0);
  d = normalize(d);
  vec2 p = d.xy / (1.0 + d.z);
  ivec2 cell = clamp(ivec2(floor((p * 0.5 + 0.5) * float(ROADLUX_BTF_LOOKUP_SIDE))), ivec2(0), ivec2(ROADLUX_BTF_LOOKUP_SIDE - 1));
  ivec4 c0 = ivec4(texelFetch(lookup, ivec3(cell, 2 * row), 0)), c1 = ivec4(texelFetch(lookup, ivec3(cell, 2 * row + 1), 0));
  int base = (2 * set + row) * ROADLUX_BTF_MAX_SAMPLES;
  // The 4 largest cosines of the 8 candidates, largest first (a repeat pads a short sampling and
  // never displaces a distinct sample: equal cosines do not move).
  vec4 cs = vec4(-2.0);
  ivec4 id = ivec4(c0.x);
  for (int k = 0; k < 8; ++k) {
    int c = min(k < 4 ? c0[k] : c1[k - 4], ROADLUX_BTF_MAX_SAMPLES - 1);  // a stray texture cannot read past the block
    float x = dot(btf_dirs[base + c].xyz, d);
    bool dup = any(equal(id, ivec4(c))) && cs.x > -2.0;
    if (dup || x <= cs.w) continue;
    bvec4 gt = greaterThan(vec4(x), cs);
    // Shift down from the first place x beats.
    if (gt.x) { cs = vec4(x, cs.xyz); id = ivec4(c, id.xyz); }
    else if (gt.y) { cs = vec4(cs.x, x, cs.yz); id = ivec4(id.x, c, id.yz); }
    else if (gt.z) { cs = vec4(cs.xy, x, cs.z); id = ivec4(id.xy, c, id.z); }
    else { cs.w = x; id.w = c; }
  }
  vec4 a;
  for (int k = 0; k < 4; ++k) a[k] = btf_angle(btf_dirs[base + id[k]].xyz, d);
  BtfDirs r;
  if (a.x < 1e-6 || !(cs.w > -2.0) || a.w <= a.x) {
    r.index = ivec3(id.x);
    r.weight = vec3(1.0, 0.0, 0.0);
    return r;
  }
  vec3 raw = max(vec3(1.0) / a.xyz - vec3(1.0 / a.w), vec3(0.0));
  r.index = id.xyz;
  r.weight = raw / (raw.x + raw.y + raw.z);
  return r;
}

// One set's tables. index: RGBA32UI per texel: H, U, V cluster and, as float bits, the texel's
// factor k = s h_scale u_scale v_scale / 255^3 (formed on the CPU with the CPU decoder's float
// arithmetic, so one fetch gives the texel: four fetches and an exp cost 40 ms a 1280x1024 frame
// on llvmpipe); btf_hpairs (below): H_j at every sample pair; btf_uvtab (below): rows [0, ku)
// the U clusters over the light samples, rows [ku, ku + kv) the V clusters over the view
// samples.
// A texel of a level from first_projected up (btf_proj) is projected instead: a(x) times the
// material's mean ABRDF (btf_surface.hpp BtfPyramid). albedo: RGBA16F a per texel and level;
// brdf: RGBA32F, row 0 the mean ABRDF's sky integral per view sample, row 1 + l its values at
// (view, light l).
struct BtfTexel {
  uvec4 id;
  float k;  // 0: a black texel
  bool proj;
  vec3 a;   // projected: a, times the texel's share
};

// texel: xy the texel, z its mip level.
BtfTexel btf_texel(usampler2D index, sampler2D albedo, int set, ivec3 texel) {
  BtfTexel t;
  t.proj = float(texel.z) >= btf_proj_levels[set];
  if (t.proj) {
    t.id = uvec4(0u);
    t.k = 0.0;
    t.a = texelFetch(albedo, texel.xy, texel.z).rgb;
    return t;
  }
  t.id = texelFetch(index, texel.xy, texel.z);
  t.k = uintBitsToFloat(t.id.w);
  t.a = vec3(0.0);
  return t;
}

// A cmf set's U and V tables (BtfMaterial::upload): rows [0, ku) the U clusters over the light
// samples, rows [ku, ku + kv) the V clusters over the view samples, width entries a row, 3
// bytes an entry from the low one up; a buffer for the reason btf_hpairs is.
layout(std430, binding = 8) readonly buffer BtfUV {
  int width, pad0, pad1, pad2;
  uint e[];
} btf_uvtab[2];
vec3 btf_uv_entry(int set, int row, int x) {
  uint q = btf_uvtab[set].e[row * btf_uvtab[set].width + x];
  return vec3(float(q & 255u), float((q >> 8) & 255u), float((q >> 16) & 255u));
}

// The V factor's bytes at the 3 view samples (shared by every light of the pixel).
struct BtfView {
  BtfDirs dirs;
  vec3 f[3];
};
BtfView btf_view(int set, BtfTexel t, BtfDirs V) {
  BtfView r;
  r.dirs = V;
  int row = int(btf_dims[set].w + 0.5) + int(t.id.z);
  for (int b = 0; b < 3; ++b) r.f[b] = t.proj ? vec3(0.0) : btf_uv_entry(set, row, V.index[b]);
  return r;
}

// A cmf set's H at every sample pair (BtfMaterial::upload): H_j at (view v, light l) is
// h[(j lights + l) views + v], its 3 bytes from the low one up. A buffer, not a texture: on
// llvmpipe a buffer load costs less than a texel fetch, and a pixel reads 9 a light and level
// (the wet night view 257 -> 191 ms). set: a constant at every call, so one block is read.
layout(std430, binding = 6) readonly buffer BtfHPairs {
  int views, lights, pad0, pad1;
  uint h[];
} btf_hpairs[2];


// B(x, wi, wo) in 1/sr between the samples: sum over the light and view weights of the decoded
// sample pairs, each k H(cell of the pair) U(light) V(view).
vec3 btf_decode(int set, sampler2D brdf, BtfTexel t, BtfDirs L, BtfView V) {
  vec3 acc = vec3(0.0);
  if (t.proj) {
    if (dot(t.a, vec3(1.0)) <= 0.0) return acc;
    for (int a = 0; a < 3; ++a) {
      if (L.weight[a] <= 0.0) continue;
      for (int b = 0; b < 3; ++b)
        if (V.dirs.weight[b] > 0.0) acc += L.weight[a] * V.dirs.weight[b] * texelFetch(brdf, ivec2(V.dirs.index[b], 1 + L.index[a]), 0).rgb;
    }
    return t.a * acc;
  }
  for (int a = 0; a < 3; ++a) {
    if (L.weight[a] <= 0.0) continue;
    vec3 U = btf_uv_entry(set, int(t.id.y), L.index[a]);
    vec3 HV = vec3(0.0);
    for (int b = 0; b < 3; ++b) {
      uint h = btf_hpairs[set].h[(int(t.id.x) * btf_hpairs[set].lights + L.index[a]) * btf_hpairs[set].views + V.dirs.index[b]];
      HV += V.dirs.weight[b] * vec3(float(h & 255u), float((h >> 8) & 255u), float((h >> 16) & 255u)) * V.f[b];
    }
    acc += L.weight[a] * U * HV;
  }
  return t.k * acc;
}

// The sky (btf_surface.hpp btf_sky_table): k sum_b w_b V(view b) T_jk(view b), per unit sky
// illuminance. skyrow: R32UI, the (H, U) pair's row at (U, H); skyt: RGBA32F, T at (view, row %
// 4096, row / 4096).
vec3 btf_sky(usampler2D skyrow, sampler2DArray skyt, sampler2D brdf, BtfTexel t, BtfView V) {
  vec3 acc = vec3(0.0);
  if (t.proj) {
    for (int b = 0; b < 3; ++b) acc += V.dirs.weight[b] * texelFetch(brdf, ivec2(V.dirs.index[b], 0), 0).rgb;
    return t.a * acc * sky_E.rgb;
  }
  if (t.k <= 0.0) return acc;
  uint r = texelFetch(skyrow, ivec2(int(t.id.y), int(t.id.x)), 0).r;
  if (r == 0xffffffffu) return acc;  // no texel uses the pair: never read
  ivec2 at = ivec2(int(r & 4095u), int(r >> 12u));
  for (int b = 0; b < 3; ++b) acc += V.dirs.weight[b] * texelFetch(skyt, ivec3(V.dirs.index[b], at), 0).rgb * V.f[b];
  return t.k * acc * sky_E.rgb;
}

// The water layer (wet set): W(x, wo) between the view samples, each clamp(mean + sum_r c_r b_r, 0, 1)
// as CompressedWater::visibility. coef: RGBA8UI per texel (rank <= 4); basis: R32F, row 0 the
// mean, row 1 + r component r, over the view samples.
float btf_water_visibility(usampler2D coef, sampler2D basis, ivec3 texel, BtfDirs V) {
  int rank = int(btf_water.x + 0.5) - 1;
  uvec4 code = texelFetch(coef, texel.xy, texel.z);
  vec4 c;
  for (int r = 0; r < 4; ++r) c[r] = btf_water_range[r].x + btf_water_range[r].y * float(code[r]);
  float W = 0.0;
  for (int b = 0; b < 3; ++b) {
    if (V.weight[b] <= 0.0) continue;
    float w = texelFetch(basis, ivec2(V.index[b], 0), 0).r;
    for (int r = 0; r < rank; ++r) w += c[r] * texelFetch(basis, ivec2(V.index[b], 1 + r), 0).r;
    W += V.weight[b] * clamp(w, 0.0, 1.0);
  }
  return W;
}

// The factored wet set's W at a texel of codes `code` (BTF_WET_FACTORED): clamp(M + sum_r c_r
// B_r, 0, 1) with the view terms w0 = (M, B_1, B_2, B_3), w1 = (B_4, ...) of the factors' pass,
// interpolated between the view samples before the clamp (btf_water_visibility clamps each
// sample's).
float btf_water_factored(uvec4 code, vec4 w0, vec4 w1) {
  vec4 c;
  for (int r = 0; r < 4; ++r) c[r] = btf_water_range[r].x + btf_water_range[r].y * float(code[r]);
  return clamp(w0.x + dot(c, vec4(w0.yzw, w1.x)), 0.0, 1.0);
}

// Unpolarised Fresnel reflectance of a dielectric of relative index eta (btf::fresnel_dielectric).
float water_fresnel(float cos_i, float eta) {
  cos_i = clamp(cos_i, 0.0, 1.0);
  float sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
  if (sin_t2 >= 1.0) return 1.0;
  float cos_t = sqrt(1.0 - sin_t2);
  float rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  float rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

// btf::water_lobe_closed_form: B_water in 1/sr for a source of angular radius delta (rad), GGX
// at alpha_e^2 = alpha^2 + delta^2 / (4 cos theta_o) with height-correlated Smith. 1 - cos^2 is
// formed as x^2 + y^2, so the peak's denominator keeps its digits in float where alpha_e ~ 0.005.
float water_lobe(vec3 wi, vec3 wo, float alpha, float delta, float ior) {
  if (wi.z <= 0.0 || wo.z <= 0.0) return 0.0;
  float a2 = alpha * alpha + delta * delta / (4.0 * wo.z);
  if (a2 < 1e-8) return 0.0;  // a mirror under a point: a Dirac
  vec3 h = normalize(wi + wo);
  float s2h = dot(h.xy, h.xy), c2h = h.z * h.z;
  float den = a2 * c2h + s2h;
  float D = a2 / (kPi * den * den);
  float li = 0.5 * (-1.0 + sqrt(1.0 + a2 * dot(wi.xy, wi.xy) / max(wi.z * wi.z, 1e-12)));
  float lo = 0.5 * (-1.0 + sqrt(1.0 + a2 * dot(wo.xy, wo.xy) / max(wo.z * wo.z, 1e-12)));
  return water_fresnel(dot(wi, h), ior) * D / ((1.0 + li + lo) * 4.0 * wo.z);
}

// The factored PCA road (BTF_FACTORED). PCA is linear in the texel's coefficients, so the road's
// luminance is L(p) = sum_c a_c(x) Gamma_c(p): the texel's a_c (the only high-frequency part,
// sampled by the hardware) against angular factors that do not depend on the texel,
//   sun and sky: Gamma_c = sum_b w_b(wo) [E_sun sum_a w_a(sun) e_c(l_a, v_b) + E_sky S_c(v_b)],
//   lamp s:      Gamma_c = E_s(p) sum_a sum_b w_a(l_s) w_b(wo) e_c(l_a, v_b),
// and those vary only as the directions do (a sample spacing of about 15 deg against 0.04 deg a
// pixel), so btf_factor.frag forms them at a reduced resolution, E_s(p) (the beam's cut-off)
// excepted, which surface_btf.frag forms per pixel. This leaves out PCA's clamp at 0 of each
// sample pair (its sky term never had it). Source 0 is the sun and sky (with their
// illuminance), source 1 + i lamp i (without its E).
//
// Layout: layer 3 g + channel holds components 4g..4g+3 of one colour channel, in the basis
// (RGBA32F at (view, light, layer)), the sky table (at (view, layer)) and Gamma (layer
// 3 (groups s + g) + channel) alike, so one fetch serves 4 components.
